"""Cells of an experiment: every (scenario, sim point, method, method point, seed) to run.

Sweep axes on ``sim`` multiply the data (every method runs on every changed sequence); axes on a
method label multiply only that method's runs, so ``probabilistic.confidence`` and
``paper.epsilon_m`` in one grid give each method its own curve, and the other methods run once.
A cell's :attr:`Cell.digest` hashes everything its result depends on, the method's parameters as resolved
(its defaults with the config's overrides applied, not the overrides alone: a change of a default is a change
of the cell); a stored result is reused only while the digest matches.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import re
from dataclasses import dataclass
from typing import Any

from probdet.experiments.config import Experiment, SweepAxis
from probdet.experiments.methods import resolved_params, with_value
from probdet.experiments.simdata import SimChange, parse_sim_change

__all__ = ["DataSpec", "Variant", "Cell", "expand_cells", "format_value", "variants", "data_specs"]

_UNSAFE = re.compile(r"[^A-Za-z0-9_.=+-]")


def format_value(v: Any) -> str:
    """Text of a sweep value in ids, columns and tables (round-trip exact for floats).

    Examples
    --------
    >>> format_value(0.99), format_value(3), format_value(True), format_value(1e-05)
    ('0.99', '3', 'true', '1e-05')
    """
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        return repr(v)
    return str(v)


def _digest(obj: Any) -> str:
    text = json.dumps(obj, sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _point_text(point: tuple[tuple[str, Any], ...], *, strip_target: bool) -> str:
    parts = []
    for path, v in point:
        name = path.split(".", 1)[1] if strip_target else path
        parts.append(f"{name}={format_value(v)}")
    return ", ".join(parts)


@dataclass(frozen=True, slots=True)
class DataSpec:
    """One sequence or interaction log: simulated (name, seed, changes) or a directory on disk."""

    scenario: str  # scenario label
    kind: str  # "sequence" or "interaction"
    name: str | None  # built-in scenario name
    path: str | None  # directory on disk
    seed: int | None  # None for a directory
    duration_s: float | None
    sim: SimChange
    sim_point: tuple[tuple[str, Any], ...]  # the sim.* sweep values of this data

    def spec(self) -> dict[str, Any]:
        """What the data depends on (hashed into the cache key and the cell digests)."""
        if self.path is not None:
            return {"kind": self.kind, "path": self.path}
        return {
            "kind": self.kind,
            "scenario": self.name,
            "seed": self.seed,
            "duration_s": self.duration_s,
            "sim": self.sim.to_mapping(),
        }

    @property
    def key(self) -> str:
        """Directory name of the simulated data in the cache (``sequences/``)."""
        base = f"{self.name}-s{self.seed}"
        if self.duration_s is None and self.sim.is_empty():
            return base
        return f"{base}-{_digest(self.spec())[:10]}"

    @property
    def row(self) -> str:
        """The comparison-table row: the scenario label, with the sim sweep point if any."""
        return self.scenario + (f" · {_point_text(self.sim_point, strip_target=True)}" if self.sim_point else "")


@dataclass(frozen=True, slots=True)
class Variant:
    """A method at one point of its sweep axes."""

    label: str
    method: str
    params: dict[str, Any]  # the method's overrides with the sweep point applied (read-only)
    point: tuple[tuple[str, Any], ...]  # (axis path, value) of the method's sweep axes

    @property
    def column(self) -> str:
        """The comparison-table column: the label, with the sweep point if any."""
        return self.label + (f" {_point_text(self.point, strip_target=True)}" if self.point else "")


@dataclass(frozen=True, slots=True)
class Cell:
    """One run: a method variant on one sequence (or interaction log)."""

    index: int
    cell_id: str  # directory name under cells/
    data: DataSpec
    variant: Variant
    digest: str  # hash of everything the result depends on


def _points(axes: list[SweepAxis]) -> list[tuple[tuple[str, Any], ...]]:
    if not axes:
        return [()]
    return [
        tuple(zip((a.path for a in axes), combo, strict=True)) for combo in itertools.product(*(a.values for a in axes))
    ]


def variants(exp: Experiment) -> list[Variant]:
    """Every method variant (method x its sweep points), in config order."""
    out = []
    for m in exp.methods:
        axes = [a for a in exp.sweep if a.target == m.label]
        for point in _points(axes):
            params = m.params
            for path, v in point:
                params = with_value(params, tuple(path.split(".")[1:]), v)
            out.append(Variant(label=m.label, method=m.method, params=params, point=point))
    return out


def data_specs(exp: Experiment) -> list[DataSpec]:
    """Every distinct sequence (or log) the experiment needs, in scenario, sim point, seed order."""
    sim_axes = [a for a in exp.sweep if a.target == "sim"]
    out = []
    for sc in exp.scenarios:
        for point in _points(sim_axes):
            change = sc.sim
            if point:
                mapping = sc.sim.to_mapping()
                for path, v in point:
                    mapping = with_value(mapping, tuple(path.split(".")[1:]), v)
                change = parse_sim_change(mapping)
            for seed in exp.seeds if sc.name is not None else (None,):
                out.append(
                    DataSpec(
                        scenario=sc.label,
                        kind=sc.kind,
                        name=sc.name,
                        path=sc.path,
                        seed=seed,
                        duration_s=exp.duration_s if sc.kind == "sequence" else None,
                        sim=change,
                        sim_point=point,
                    )
                )
    return out


def expand_cells(exp: Experiment) -> list[Cell]:
    """All cells in table order: scenario, sim point, method variant, seed."""
    vs = variants(exp)
    specs = data_specs(exp)
    scoring = (
        {
            "max_range_m": exp.scoring.max_range_m,
            "match_deg": exp.scoring.match_deg,
            "range_bin_m": exp.scoring.range_bin_m,
        }
        if exp.task == "detection"
        else None
    )
    groups: dict[tuple[str, tuple], list[DataSpec]] = {}
    for ds in specs:
        groups.setdefault((ds.scenario, ds.sim_point), []).append(ds)
    cells: list[Cell] = []
    seen: set[str] = set()
    resolved = [resolved_params(exp.task, v.method, v.params) for v in vs]  # with the method's defaults
    for (_, _), group in groups.items():
        for v, v_resolved in zip(vs, resolved, strict=True):
            for ds in group:
                parts = [ds.scenario]
                if ds.sim_point:
                    parts.append(_point_text(ds.sim_point, strip_target=True).replace(", ", "+"))
                parts.append(v.label)
                if v.point:
                    parts.append(_point_text(v.point, strip_target=True).replace(", ", "+"))
                if ds.seed is not None:
                    parts.append(f"s{ds.seed}")
                cid = _UNSAFE.sub("_", "--".join(parts))
                if cid in seen:  # only if sanitising made two ids equal
                    cid = f"{cid}--{len(cells)}"
                seen.add(cid)
                digest = _digest(
                    {
                        "task": exp.task,
                        "data": ds.spec(),
                        "method": v.method,
                        "params": v.params,
                        "resolved": v_resolved,
                        "scoring": scoring,
                    }
                )
                cells.append(Cell(index=len(cells), cell_id=cid, data=ds, variant=v, digest=digest))
    return cells
