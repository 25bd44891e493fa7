"""Interaction partner detection: the paper's friendliness space map and our evidence grid.

``cells`` is the polar map geometry, ``model`` the events and parameters,
``friendliness`` the paper's eqs. 1-5 and ``evidence`` our decaying evidence grid. Both
methods take an :class:`~probdet.partner.model.Events` log and return a
:class:`~probdet.partner.model.PartnerTrack` (one choice per step).
"""

from probdet.partner.cells import Cells
from probdet.partner.evidence import run_evidence
from probdet.partner.friendliness import run_paper
from probdet.partner.model import FUNCTIONS, Events, PartnerTrack, SensorModel

__all__ = [
    "Cells",
    "Events",
    "FUNCTIONS",
    "PartnerTrack",
    "SensorModel",
    "run_paper",
    "run_evidence",
    "METHODS",
    "run_method",
]

METHODS = ("paper", "evidence")


def run_method(
    method: str,
    events: Events,
    cells: Cells,
    model: SensorModel,
    steps_t,
    *,
    explain: bool = False,
    maps: bool = False,
) -> PartnerTrack:
    """Run partner method ``method`` (one of :data:`METHODS`) over ``events`` at ``steps_t`` [s]."""
    from probdet.errors import InputError

    if method == "paper":
        return run_paper(events, cells, model, steps_t, explain=explain, maps=maps)
    if method == "evidence":
        return run_evidence(events, cells, model, steps_t, explain=explain, maps=maps)
    raise InputError(f"unknown partner method {method!r}; valid: {', '.join(METHODS)}")
