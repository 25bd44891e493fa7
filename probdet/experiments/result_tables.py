"""The side-by-side tables: methods as columns, scenarios as rows, one table per metric.

An entry reads ``0.82 [0.71, 0.93]``: the mean over seeds and its 95 percent interval (the
experiment's ``interval``: Student t or percentile bootstrap), then ``paper 0.85`` where the
paper published a number for that scenario and method. ``n/a`` marks a metric that is undefined
in every seed (no detections: no precision), ``failed`` a group with no finished cell.
"""

from __future__ import annotations

import math

from probdet.experiments.aggregate import Comparison, Group
from probdet.experiments.config import METRICS
from probdet.experiments.stats import INTERVAL_NAMES

__all__ = ["entry", "metric_table", "pooled_table", "table_caption", "render"]


def _f(v: float) -> str:
    return "n/a" if v is None or (isinstance(v, float) and math.isnan(v)) else f"{v:.2f}"


def entry(g: Group | None, metric: str, *, with_paper: bool = True) -> str:
    """The text of one table entry (see the module docstring)."""
    if g is None:
        return ""
    if g.n_ok == 0:
        return "failed" if g.n_failed else "pending"
    iv = g.stats[metric]
    text = _f(iv.mean)
    if iv.n >= 2 and math.isfinite(iv.lo):
        text += f" [{_f(iv.lo)}, {_f(iv.hi)}]"
    missing = len(g.outcomes) - g.n_ok
    if missing:
        text += f" ({missing} of {len(g.outcomes)} cells missing)"
    elif 0 < iv.n < g.n_ok:
        text += f" (n={iv.n})"  # undefined in the other seeds (nothing to detect, or no detection)
    if with_paper and g.paper is not None and metric in g.paper.values:
        text += f" · paper {g.paper.values[metric]:.2f}"
    return text


def pooled_entry(g: Group | None, metric: str) -> str:
    """``0.94 (17/18)``: the ratio of the summed counts and, for R and P and E1, E2, the counts."""
    if g is None or g.n_ok == 0:
        return "" if g is None else ("failed" if g.n_failed else "pending")
    v = g.pooled[metric]
    frac = {
        "R": ("N_C", "N_A"),
        "P": ("N_C", "N_O"),
        "E1": ("T_rob", "T_lab"),
        "E2": ("T_exist", "T_out"),
        "E1_cell": ("T_rob_cell", "T_lab"),
        "E2_cell": ("T_exist_cell", "T_out"),
    }
    if metric in frac:
        a, b = frac[metric]
        return f"{_f(v)} ({g.counts[a]}/{g.counts[b]})"
    return _f(v)


def table_caption(cmp: Comparison, metric: str) -> str:
    """One line saying what the entries of ``metric``'s table are."""
    exp = cmp.experiment
    n = len(exp.seeds)
    return f"{metric}: mean over {n} seed{'s' if n != 1 else ''} and 95 % {INTERVAL_NAMES[exp.interval]}" + (
        "; 'paper' is the published value" if any(g.paper for g in cmp.groups.values()) else ""
    )


def metric_table(cmp: Comparison, metric: str) -> list[list[str]]:
    """Header row and one row per scenario of ``metric``'s table."""
    out = [["scenario", *cmp.columns]]
    for r in cmp.rows:
        out.append([r, *(entry(cmp.group(r, c), metric) for c in cmp.columns)])
    return out


def pooled_table(cmp: Comparison) -> list[list[str]]:
    """Pooled over seeds (summed counts), one row per (scenario, method): the paper's own format."""
    metrics = METRICS[cmp.experiment.task]
    out = [["scenario", "method", *metrics]]
    for r in cmp.rows:
        for c in cmp.columns:
            g = cmp.group(r, c)
            if g is not None:
                out.append([r, c, *(pooled_entry(g, m) for m in metrics)])
    return out


def render(table: list[list[str]], *, markdown: bool) -> str:
    """A table as aligned plain text or as a Markdown pipe table."""
    if markdown:
        head, *body = table
        lines = ["| " + " | ".join(head) + " |", "|" + "|".join("---" for _ in head) + "|"]
        lines += ["| " + " | ".join(row) + " |" for row in body]
        return "\n".join(lines)
    widths = [max(len(row[i]) for row in table) for i in range(len(table[0]))]
    lines = ["  ".join(cell.ljust(w) for cell, w in zip(row, widths, strict=True)).rstrip() for row in table]
    lines.insert(1, "  ".join("-" * w for w in widths))
    return "\n".join(lines)
