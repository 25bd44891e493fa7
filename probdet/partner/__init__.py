"""Interaction partner detection: the paper's friendliness space map and our evidence grid.

``cells`` is the polar map geometry, ``model`` the events and choices, ``params`` the sensor
functions and both methods' parameters, ``friendliness`` the paper's eqs. 1-5, ``grid`` our
decaying evidence grid and ``evidence`` the partner method on it. Both methods take an
:class:`~probdet.partner.model.Events` log and return a
:class:`~probdet.partner.model.PartnerTrack` (one choice per step).
"""

from __future__ import annotations

import numpy as np

from probdet.errors import InputError
from probdet.partner.evidence import run_evidence
from probdet.partner.friendliness import run_paper
from probdet.partner.map_cells import Cells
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
    steps_t: np.ndarray,
    *,
    explain: bool = False,
    maps: bool = False,
) -> PartnerTrack:
    """Run partner method ``method`` (one of :data:`METHODS`) over ``events`` at ``steps_t`` [s].

    Examples
    --------
    >>> track = run_method("evidence", Events.empty(), Cells.default(), SensorModel(), np.arange(3.0))
    >>> track.band.tolist()
    [-1, -1, -1]
    """
    if method == "paper":
        return run_paper(events, cells, model, steps_t, explain=explain, maps=maps)
    if method == "evidence":
        return run_evidence(events, cells, model, steps_t, explain=explain, maps=maps)
    raise InputError(f"unknown partner method {method!r}; valid: {', '.join(METHODS)}")
