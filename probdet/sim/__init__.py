"""The simulator: omnidirectional sequences with odometry and ground truth, and interaction logs.

:func:`all_scenarios` is the one name lookup the command line uses: the sequence scenarios of
:mod:`probdet.sim.scenarios` merged with the interaction scenarios of ``probdet.sim.interaction_generator``
(``INTERACTION_SCENARIOS``) when that module is present. Every entry is a callable
``(seed: int, output: Path) -> Path`` that writes one directory (a sequence or an interaction
log, FORMATS.md) and returns it. Sequence scenarios are :class:`~probdet.sim.scenarios.Scenario`
objects that also expose ``build(seed)`` (the :class:`~probdet.sim.simulation.Simulation`, for previews).
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from pathlib import Path

__all__ = ["all_scenarios", "ScenarioFn"]

ScenarioFn = Callable[[int, Path], Path]


def all_scenarios() -> dict[str, ScenarioFn]:
    """Every named scenario, sequence and interaction, sorted by name.

    Examples
    --------
    >>> names = all_scenarios()
    >>> "table2_pass_robot" in names and "static_drive" in names
    True
    """
    from probdet.sim.scenarios import SCENARIOS

    merged: dict[str, ScenarioFn] = dict(SCENARIOS)
    try:
        interaction = importlib.import_module("probdet.sim.interaction_generator")
    except ModuleNotFoundError as exc:
        if exc.name != "probdet.sim.interaction_generator":
            raise
        interaction = None
    if interaction is not None:
        extra = getattr(interaction, "INTERACTION_SCENARIOS", {})
        clash = sorted(set(extra) & set(merged))
        if clash:
            raise RuntimeError(f"scenario names defined twice: {', '.join(clash)}")
        merged.update(extra)
    return dict(sorted(merged.items()))
