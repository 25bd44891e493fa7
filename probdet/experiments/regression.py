"""The regression suite (``format: probdet-regression/1``): groups of cells whose scores are pinned by a baseline.

A suite is a list of *groups*; each group is an ordinary experiment mapping (the keys of
``probdet-experiment/1`` without ``format``, see experiments/README.md) with a required ``name``
and an optional ``short: true`` that puts it in the short form the test suite runs. Groups may
differ in seeds and sequence length, which one experiment cannot. Each group runs with the
experiment runner into ``RESULTS/<group>/`` (resumable, cached, the same numbers on any backend)
and yields one :class:`CellRecord` per cell, which :mod:`probdet.experiments.baseline` compares
with the stored baseline.

Examples
--------
>>> from pathlib import Path
>>> suite = parse_suite({"format": "probdet-regression/1", "groups": [
...     {"name": "tiny", "short": True, "scenarios": ["p2"], "methods": ["paper"], "duration_s": 0.5}]},
...     source=Path("suite.yaml"))
>>> [(g.name, g.short, g.experiment.duration_s) for g in suite.groups]
[('tiny', True, 0.5)]
"""

from __future__ import annotations

import hashlib
import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from probdet.errors import InputError, check_format
from probdet.experiments.config import Experiment, parse_experiment
from probdet.experiments.results import CellOutcome, RunResult
from probdet.experiments.runner import RunOptions, load_outcomes, run_experiment
from probdet.io.yamlio import load_yaml

__all__ = [
    "FORMAT",
    "Group",
    "Suite",
    "CellRecord",
    "load_suite",
    "parse_suite",
    "run_suite",
    "suite_records",
    "records_of",
]

FORMAT = "probdet-regression/1"
_TOP = ("format", "description", "baseline", "groups")


@dataclass(frozen=True, slots=True)
class Group:
    """One group of the suite: an experiment, and whether the short form runs it."""

    name: str  # the experiment's name: RESULTS/<name>/
    short: bool  # part of the short form (``--short``)
    experiment: Experiment


@dataclass(frozen=True, slots=True)
class Suite:
    """A validated regression suite."""

    source: Path  # the suite file
    description: str
    baseline: Path  # the stored baseline (absolute; default: ``<suite stem>_baseline.json`` beside it)
    groups: tuple[Group, ...]

    def selected(self, *, short: bool) -> tuple[Group, ...]:
        """The groups a run covers: all of them, or those of the short form."""
        return tuple(g for g in self.groups if g.short or not short)

    def digest(self) -> str:
        """SHA-256 (hex) of every group's resolved config: the suite's config hash."""
        text = json.dumps({g.name: [g.short, g.experiment.digest()] for g in self.groups}, sort_keys=True)
        return hashlib.sha256(text.encode("utf-8")).hexdigest()


@dataclass(frozen=True, slots=True)
class CellRecord:
    """The scores of one cell of a group, as the baseline stores them.

    ``counts`` are paper eq. 15's ``N_A``, ``N_O``, ``N_C`` (None unless the cell finished);
    ``row`` and ``column`` are the comparison table's scenario row and method column, the cells
    of one (group, row, column) being pooled over seeds.
    """

    group: str
    cell: str  # cell id (directory under cells/)
    row: str  # scenario label with its sim sweep point
    column: str  # method label with its sweep point
    seed: int | None
    digest: str  # what the cell's result depends on (data, method, parameters, scoring)
    status: str  # "ok", "failed" or "pending"
    counts: dict[str, int] | None
    frames: int | None
    error: str | None = None

    def to_mapping(self) -> dict[str, Any]:
        """The baseline's entry of this cell (counts and R, P, F; NaN scores as null)."""
        out: dict[str, Any] = {
            "scenario": self.row,
            "method": self.column,
            "seed": self.seed,
            "digest": self.digest,
            "frames": self.frames,
        }
        out.update(self.counts or {})
        if self.counts is not None:
            out.update(
                {k: (None if math.isnan(v) else round(v, 6)) for k, v in zip("RPF", _prf(self.counts), strict=True)}
            )
        return out


def _prf(counts: dict[str, int]) -> tuple[float, float, float]:
    from probdet.metrics.detection import prf

    return prf(counts["N_A"], counts["N_O"], counts["N_C"])


def load_suite(path: str | Path) -> Suite:
    """Read and validate a suite file; errors name the file, the key path and the reason."""
    path = Path(path)
    data = load_yaml(path)
    try:
        return parse_suite(data, source=path)
    except InputError as exc:
        raise exc.with_source(path) from None


def parse_suite(data: Any, *, source: Path) -> Suite:
    """Validate a loaded suite mapping; each group is checked as an experiment (relative paths from the file)."""
    from probdet.experiments.config import FORMAT as EXPERIMENT

    if not isinstance(data, dict):
        raise InputError(f"must be a mapping, got {type(data).__name__}")
    for k in data:
        if k not in _TOP:
            raise InputError(f"unknown key; valid keys are {', '.join(_TOP)}", where=f"key '{k}'")
    if "format" not in data:
        raise InputError("missing (required)", where="key 'format'")
    check_format(data["format"], FORMAT)
    description = data.get("description", "")
    if not isinstance(description, str):
        raise InputError(f"must be a string, got {description!r}", where="key 'description'")
    base_dir = source.resolve().parent
    baseline = data.get("baseline", f"{source.stem}_baseline.json")
    if not isinstance(baseline, str) or not baseline:
        raise InputError(f"must be a file name, got {baseline!r}", where="key 'baseline'")
    raw = data.get("groups")
    if not isinstance(raw, list) or not raw:
        raise InputError(f"must be a non-empty list of experiment mappings, got {raw!r}", where="key 'groups'")
    groups: list[Group] = []
    for i, item in enumerate(raw):
        where = f"groups[{i}]"
        if not isinstance(item, dict):
            raise InputError(f"must be a mapping, got {item!r}", where=f"key '{where}'")
        if "name" not in item:
            raise InputError("missing (required: the group's results folder)", where=f"key '{where}.name'")
        if "format" in item:
            raise InputError("a group takes no 'format' (the suite's applies)", where=f"key '{where}.format'")
        short = item.get("short", False)
        if not isinstance(short, bool):
            raise InputError(f"must be true or false, got {short!r}", where=f"key '{where}.short'")
        mapping = {k: v for k, v in item.items() if k != "short"}
        try:
            exp = parse_experiment({"format": EXPERIMENT, **mapping}, base_dir=base_dir, source=str(source))
        except InputError as exc:  # "key 'methods[0]'" -> "key 'groups[1].methods[0]'"
            inner = (exc.where or "").removeprefix("key '")
            raise InputError(exc.problem, where=f"key '{where}.{inner}" if inner else f"key '{where}'") from None
        if exp.task != "detection":
            raise InputError("the regression suite scores detection (N_A, N_O, N_C)", where=f"key '{where}.task'")
        if any(g.name == exp.name for g in groups):
            raise InputError(f"group name {exp.name!r} is used twice", where=f"key '{where}.name'")
        groups.append(Group(name=exp.name, short=short, experiment=exp))
    if not any(g.short for g in groups):
        raise InputError("no group has 'short: true': the short form would run nothing", where="key 'groups'")
    return Suite(source=source, description=description.strip(), baseline=(base_dir / baseline), groups=tuple(groups))


def records_of(group: str, outcomes: Sequence[CellOutcome]) -> list[CellRecord]:
    """One :class:`CellRecord` per cell outcome of ``group``."""
    out = []
    for o in outcomes:
        c = o.cell
        res = o.result or {}
        counts = {k: int(v) for k, v in res.get("counts", {}).items()} if o.status == "ok" else None
        frames = res.get("frames") if o.status == "ok" else None
        out.append(
            CellRecord(
                group=group,
                cell=c.cell_id,
                row=c.data.row,
                column=c.variant.column,
                seed=c.data.seed,
                digest=c.digest,
                status=o.status,
                counts=counts,
                frames=frames,
                error=o.error,
            )
        )
    return out


def run_suite(suite: Suite, options: RunOptions, *, short: bool = False) -> list[RunResult]:
    """Run (or resume) the selected groups, each into ``options.results_dir / <group>``."""
    return [run_experiment(g.experiment, options) for g in suite.selected(short=short)]


def suite_records(suite: Suite, results_dir: str | Path, *, short: bool = False) -> list[CellRecord]:
    """The records of the selected groups as they are on disk (nothing is run; unfinished cells are pending)."""
    out: list[CellRecord] = []
    for g in suite.selected(short=short):
        out += records_of(g.name, load_outcomes(g.experiment, Path(results_dir) / g.name))
    return out
