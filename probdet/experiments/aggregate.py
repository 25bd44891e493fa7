"""From cells to the comparison: one group per (row, column), statistics over seeds, pooled counts.

Rows are scenarios (with their ``sim.*`` sweep point), columns method variants (with their sweep
point). Each group's metric is summarised two ways: the mean and 95 percent interval of the
per-seed values, and the pooled ratio of the summed counts (``sum N_C / sum N_A``...), which is
how the paper reports its one sequence per method.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from probdet.experiments.cells import Variant
from probdet.experiments.config import COUNTS, METRICS, Experiment
from probdet.experiments.paper_numbers import Published, published
from probdet.experiments.results import CellOutcome
from probdet.experiments.stats import Interval, mean_interval

__all__ = ["Group", "Comparison", "aggregate", "pooled_ratios"]


@dataclass(frozen=True, slots=True)
class Group:
    """The cells of one (row, column) and their summaries."""

    row: str
    column: str
    scenario: str  # scenario label
    sim_point: tuple
    variant: Variant
    outcomes: tuple[CellOutcome, ...]
    stats: dict[str, Interval]  # metric -> mean and interval over the ok cells (seeds)
    counts: dict[str, int]  # summed counts over the ok cells
    pooled: dict[str, float]  # metric -> ratio of the summed counts
    paper: Published | None  # the paper's published numbers for this scenario and method

    @property
    def n_ok(self) -> int:
        """Cells with a result."""
        return sum(o.status == "ok" for o in self.outcomes)

    @property
    def n_failed(self) -> int:
        """Cells that failed."""
        return sum(o.status == "failed" for o in self.outcomes)


@dataclass(frozen=True, slots=True)
class Comparison:
    """All groups of an experiment, with the row and column order of the tables."""

    experiment: Experiment
    rows: tuple[str, ...]
    columns: tuple[str, ...]
    groups: dict[tuple[str, str], Group]

    def group(self, row: str, column: str) -> Group | None:
        """The group at (row, column), if any."""
        return self.groups.get((row, column))

    def variant(self, column: str) -> Variant:
        """The method variant of ``column``."""
        return next(g.variant for g in self.groups.values() if g.column == column)


def pooled_ratios(task: str, counts: dict[str, int]) -> dict[str, float]:
    """Ratios of summed counts: R, P, F (eq. 15) or E1, E2 (eqs. 13, 14); NaN where undefined.

    Examples
    --------
    >>> {k: round(v, 2) for k, v in pooled_ratios("detection", {"N_A": 18, "N_O": 22, "N_C": 17}).items()}
    {'R': 0.94, 'P': 0.77, 'F': 0.85}
    """
    if task == "detection":
        from probdet.metrics.detection import prf

        R, P, F = prf(counts.get("N_A", 0), counts.get("N_O", 0), counts.get("N_C", 0))
        return {"R": R, "P": P, "F": F}
    lab, out = counts.get("T_lab", 0), counts.get("T_out", 0)
    return {
        "E1": counts.get("T_rob", 0) / lab if lab else math.nan,
        "E2": counts.get("T_exist", 0) / out if out else math.nan,
        "E1_cell": counts.get("T_rob_cell", 0) / lab if lab else math.nan,
        "E2_cell": counts.get("T_exist_cell", 0) / out if out else math.nan,
    }


def aggregate(exp: Experiment, outcomes: Sequence[CellOutcome]) -> Comparison:
    """Group ``outcomes`` by (row, column) and summarise each group over its seeds.

    The bootstrap (``interval: bootstrap``) draws from one generator seeded with 0 per group, so
    a report is reproducible.
    """
    members: dict[tuple[str, str], list[CellOutcome]] = {}
    rows: list[str] = []
    columns: list[str] = []
    for o in outcomes:
        r, c = o.cell.data.row, o.cell.variant.column
        if r not in rows:
            rows.append(r)
        if c not in columns:
            columns.append(c)
        members.setdefault((r, c), []).append(o)
    groups = {}
    for (r, c), os_ in members.items():
        ok = [o for o in os_ if o.status == "ok" and o.result is not None]
        stats = {}
        for m in METRICS[exp.task]:
            vals = np.array([_value(o.result["metrics"].get(m)) for o in ok], dtype=float)
            stats[m] = mean_interval(vals, method=exp.interval, rng=np.random.default_rng(0))
        counts = {k: int(sum(o.result["counts"].get(k, 0) for o in ok)) for k in COUNTS[exp.task]}
        first = os_[0].cell
        sc = exp.scenario(first.data.scenario)
        paper = None
        if sc.sim.is_empty() and not first.data.sim_point and not first.variant.point:  # the paper's setting
            paper = published(exp.task, sc.name, first.variant.method)
        groups[(r, c)] = Group(
            row=r,
            column=c,
            scenario=sc.label,
            sim_point=first.data.sim_point,
            variant=first.variant,
            outcomes=tuple(os_),
            stats=stats,
            counts=counts,
            pooled=pooled_ratios(exp.task, counts) if ok else {m: math.nan for m in stats},
            paper=paper,
        )
    return Comparison(experiment=exp, rows=tuple(rows), columns=tuple(columns), groups=groups)


def _value(v: object) -> float:
    return math.nan if v is None else float(v)
