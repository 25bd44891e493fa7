"""The validated experiment (``format: probdet-experiment/1``) as frozen dataclasses, and its metrics.

:class:`Experiment` holds scenarios x methods x seeds x sweep points;
:func:`probdet.experiments.config.load_experiment` reads it from YAML and refuses what does not
validate. :meth:`Experiment.to_mapping` is the resolved config and :meth:`Experiment.digest` its
hash, as ``summary.json`` records them.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field
from typing import Any, Literal

from probdet.errors import InputError
from probdet.experiments.simdata import SimChange

__all__ = [
    "FORMAT",
    "ScenarioSpec",
    "MethodSpec",
    "SweepAxis",
    "Scoring",
    "OverlaySpec",
    "Experiment",
    "METRICS",
    "COUNTS",
]

FORMAT = "probdet-experiment/1"
# partner: person-level E1, E2 (FORMATS.md's primary score), and the cell-level scores beside them
METRICS = {"detection": ("R", "P", "F"), "partner": ("E1", "E2", "E1_cell", "E2_cell")}
COUNTS = {
    "detection": ("N_A", "N_O", "N_C"),
    "partner": ("T_lab", "T_rob", "T_out", "T_exist", "T_rob_cell", "T_exist_cell"),
}


@dataclass(frozen=True, slots=True)
class ScenarioSpec:
    """One row of the comparison: a built-in scenario simulated per seed, or a directory on disk."""

    label: str  # the row's name, unique in the experiment
    kind: Literal["sequence", "interaction"]
    name: str | None = None  # built-in scenario name (simulated for every seed)
    path: str | None = None  # sequence or interaction directory (absolute; the seeds do not apply)
    sim: SimChange = field(default_factory=SimChange)  # changes to the simulated data

    def to_mapping(self) -> dict[str, Any]:
        """Plain mapping for the resolved config."""
        out: dict[str, Any] = {"label": self.label, "kind": self.kind}
        out.update({"scenario": self.name} if self.name is not None else {"path": self.path})
        if not self.sim.is_empty():
            out["sim"] = self.sim.to_mapping()
        return out


@dataclass(frozen=True, slots=True)
class MethodSpec:
    """A method and its parameter overrides under a label (the same method may appear twice)."""

    label: str  # the column's name, unique in the experiment
    method: str  # registered method name
    params: dict[str, Any] = field(default_factory=dict)  # nested overrides (read-only)

    def to_mapping(self) -> dict[str, Any]:
        """Plain mapping for the resolved config."""
        return {"label": self.label, "method": self.method, "params": self.params}


@dataclass(frozen=True, slots=True)
class SweepAxis:
    """One swept parameter: ``target.key...`` (a method label or ``sim``) and its values."""

    path: str
    values: tuple[Any, ...]

    @property
    def target(self) -> str:
        """The method label the axis changes, or ``sim`` for the simulated data."""
        return self.path.split(".", 1)[0]

    @property
    def keys(self) -> tuple[str, ...]:
        """The parameter path inside the target."""
        return tuple(self.path.split(".")[1:])


@dataclass(frozen=True, slots=True)
class Scoring:
    """How detections are scored (FORMATS.md, eq. 15) and binned by range for plots."""

    max_range_m: float = 5.0  # evaluation range [m]
    match_deg: float = 10.0  # bearing match window [deg]
    range_bin_m: float = 0.5  # width of the range bins of F-against-range [m]

    def __post_init__(self) -> None:
        if not self.max_range_m > 0:
            raise InputError(f"must be > 0 m, got {self.max_range_m}", where="key 'scoring.max_range_m'")
        if not 0 < self.match_deg <= 180:
            raise InputError(f"must be in (0, 180] deg, got {self.match_deg}", where="key 'scoring.match_deg'")
        if not 0 < self.range_bin_m <= self.max_range_m:
            raise InputError(
                f"must be in (0, max_range_m] m, got {self.range_bin_m}", where="key 'scoring.range_bin_m'"
            )


@dataclass(frozen=True, slots=True)
class OverlaySpec:
    """The Fig. 7-style overlay strip of ``probdet compare``: which scenario, seed, methods, frames."""

    scenario: str | None = None  # scenario label; None: the first simulated sequence scenario
    seed: int | None = None  # None: the first seed
    methods: tuple[str, ...] = ()  # method labels; empty: all (at most four)
    frames: int = 6  # frames in the strip

    def __post_init__(self) -> None:
        if not 1 <= self.frames <= 12:
            raise InputError(f"must be in 1 .. 12, got {self.frames}", where="key 'report.overlay.frames'")


@dataclass(frozen=True, slots=True)
class Experiment:
    """A validated experiment: scenarios x methods x seeds x sweep points."""

    name: str  # results/<name>/
    task: Literal["detection", "partner"]
    scenarios: tuple[ScenarioSpec, ...]
    methods: tuple[MethodSpec, ...]
    seeds: tuple[int, ...]
    metrics: tuple[str, ...]
    sweep: tuple[SweepAxis, ...] = ()
    duration_s: float | None = None  # cut simulated sequences to this length [s]
    scoring: Scoring = field(default_factory=Scoring)
    interval: Literal["t", "bootstrap"] = "t"  # the 95 % interval over seeds
    overlay: OverlaySpec = field(default_factory=OverlaySpec)
    description: str = ""
    source: str | None = None  # the file it was read from

    def to_mapping(self) -> dict[str, Any]:
        """The resolved config: every field explicit (what ``summary.json`` records)."""
        return {
            "format": FORMAT,
            "name": self.name,
            "description": self.description,
            "task": self.task,
            "scenarios": [s.to_mapping() for s in self.scenarios],
            "methods": [m.to_mapping() for m in self.methods],
            "seeds": list(self.seeds),
            "metrics": list(self.metrics),
            "sweep": {"grid": {a.path: list(a.values) for a in self.sweep}} if self.sweep else None,
            "duration_s": self.duration_s,
            "scoring": {
                "max_range_m": self.scoring.max_range_m,
                "match_deg": self.scoring.match_deg,
                "range_bin_m": self.scoring.range_bin_m,
            }
            if self.task == "detection"
            else None,
            "interval": self.interval,
            "report": {
                "overlay": {
                    "scenario": self.overlay.scenario,
                    "seed": self.overlay.seed,
                    "methods": list(self.overlay.methods),
                    "frames": self.overlay.frames,
                }
            },
        }

    def digest(self) -> str:
        """SHA-256 of the resolved config (hex): the config hash in ``summary.json``."""
        text = json.dumps(self.to_mapping(), sort_keys=True, separators=(",", ":"), default=str)
        return hashlib.sha256(text.encode("utf-8")).hexdigest()

    def method(self, label: str) -> MethodSpec:
        """The method with ``label``."""
        return next(m for m in self.methods if m.label == label)

    def scenario(self, label: str) -> ScenarioSpec:
        """The scenario with ``label``."""
        return next(s for s in self.scenarios if s.label == label)
