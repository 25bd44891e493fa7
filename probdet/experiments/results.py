"""What a run of an experiment gives: the outcome of each cell and of the whole run."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

from probdet.experiments.cells import Cell
from probdet.experiments.config import Experiment
from probdet.experiments.provenance import code_hash

__all__ = ["CellOutcome", "RunResult"]


@dataclass(frozen=True, slots=True)
class CellOutcome:
    """What became of one cell."""

    cell: Cell
    status: Literal["ok", "failed", "pending"]
    result: dict[str, Any] | None  # result.json's mapping when ok
    error: str | None = None
    reused: bool = False  # finished by an earlier run
    bad_input: bool = False  # failed on bad input (an InputError: a user's file, a config value), not a defect


@dataclass(frozen=True, slots=True)
class RunResult:
    """The outcome of :func:`run_experiment`."""

    experiment: Experiment
    out_dir: Path
    outcomes: tuple[CellOutcome, ...]
    computed: int  # cells run now
    reused: int  # cells an earlier run had finished
    simulated: int  # sequences simulated now
    wall_s: float
    cpu_s: float = 0.0  # CPU time of the simulations and cells run now [s], summed over workers
    recomputed: tuple[tuple[str, str], ...] = ()  # (cell id, why): finished cells whose outputs failed the check

    @property
    def failed(self) -> list[CellOutcome]:
        """The cells that failed."""
        return [o for o in self.outcomes if o.status == "failed"]

    @property
    def stale(self) -> list[CellOutcome]:
        """Finished cells whose result was made by other probdet code than this run's."""
        current = code_hash()
        return [o for o in self.outcomes if o.status == "ok" and (o.result or {}).get("code_hash") != current]
