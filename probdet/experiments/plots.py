"""Plots of an experiment (matplotlib's Agg canvas, no pyplot state): bars, PR curves, F against
range, each metric against each swept parameter.

Every plot is written atomically as PNG and returned with its caption; a plot that has nothing to
show (no sweep, no range data) is skipped.
"""

from __future__ import annotations

import io
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from probdet.experiments.aggregate import Comparison, Group, pooled_ratios
from probdet.experiments.cells import format_value
from probdet.experiments.config import COUNTS, METRICS, SweepAxis
from probdet.experiments.stats import INTERVAL_NAMES
from probdet.io.atomic import atomic_write_bytes

__all__ = [
    "write_plots",
    "plot_bars",
    "pr_points",
    "plot_pr_curves",
    "plot_f_vs_range",
    "plot_metric_vs_parameter",
    "plot_factor_bins",
]

Figure = tuple[str, Path]


def _figure(width: float, height: float):
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure as MplFigure

    fig = MplFigure(figsize=(width, height), dpi=110, layout="constrained")
    FigureCanvasAgg(fig)
    return fig


def _save(fig, path: Path) -> Path:
    buf = io.BytesIO()
    fig.savefig(buf, format="png", metadata={"Software": None})
    atomic_write_bytes(path, buf.getvalue())
    return path


def _colours(n: int) -> list:
    from matplotlib import colormaps

    cmap = colormaps["tab10" if n <= 10 else "tab20"]
    return [cmap(i % cmap.N) for i in range(n)]


def plot_bars(cmp: Comparison, metric: str, path: Path) -> Figure:
    """Grouped bars: ``metric`` per scenario (groups) and method (bars), 95 % intervals, paper as marks."""
    rows, cols = cmp.rows, cmp.columns
    fig = _figure(max(6.0, 0.35 * len(rows) * len(cols) + 2.0), 3.8)
    ax = fig.subplots()
    w = 0.8 / len(cols)
    colours = _colours(len(cols))
    x = np.arange(len(rows))
    paper_drawn = False
    for j, c in enumerate(cols):
        gs = [cmp.group(r, c) for r in rows]
        mean = np.array([g.stats[metric].mean if g else math.nan for g in gs])
        lo = np.array([g.stats[metric].lo if g else math.nan for g in gs])
        hi = np.array([g.stats[metric].hi if g else math.nan for g in gs])
        err = np.vstack([np.where(np.isfinite(lo), mean - lo, 0), np.where(np.isfinite(hi), hi - mean, 0)])
        xs = x - 0.4 + w * (j + 0.5)
        ax.bar(xs, np.nan_to_num(mean), w * 0.9, yerr=err, capsize=2, color=colours[j], label=c)
        for xi, g in zip(xs, gs, strict=True):
            if g is not None and g.paper is not None and metric in g.paper.values:
                ax.plot(
                    [xi - w * 0.45, xi + w * 0.45],
                    [g.paper.values[metric]] * 2,
                    color="k",
                    lw=2,
                    label=None if paper_drawn else "paper (published)",
                )
                paper_drawn = True
    ax.set_xticks(x, rows, rotation=20 if len(rows) > 4 else 0, ha="right" if len(rows) > 4 else "center")
    ax.set_ylim(0, 1.05)
    ax.set_ylabel(metric)
    ax.legend(fontsize=7, ncols=min(4, len(cols) + 1), loc="upper center", bbox_to_anchor=(0.5, -0.18))
    ax.grid(axis="y", alpha=0.3)
    caption = (
        f"{metric} per scenario and method: mean over seeds with the 95 % "
        f"{INTERVAL_NAMES[cmp.experiment.interval]}; black marks are the paper's published values"
    )
    return caption, _save(fig, path)


def _column_counts(cmp: Comparison, column: str) -> dict[str, int]:
    keys = COUNTS[cmp.experiment.task]
    total = dict.fromkeys(keys, 0)
    for r in cmp.rows:
        g = cmp.group(r, column)
        if g is not None:
            for k in keys:
                total[k] += g.counts[k]
    return total


def pr_points(cmp: Comparison) -> dict[str, list[tuple[object, float, float]]]:
    """Per method label: ``(swept value, R, P)`` of each variant, pooled over scenarios and seeds.

    The value is the method's one swept parameter (None for a method that is not swept or swept
    along several axes). R and P are ratios of the summed N_C, N_A, N_O of all its cells.
    """
    exp = cmp.experiment
    out: dict[str, list[tuple[object, float, float]]] = {}
    for m in exp.methods:
        mine = [a for a in exp.sweep if a.target == m.label]
        pts = []
        for c in cmp.columns:
            v = cmp.variant(c)
            if v.label != m.label:
                continue
            ratios = pooled_ratios("detection", _column_counts(cmp, c))
            value = dict(v.point).get(mine[0].path) if len(mine) == 1 else None
            pts.append((value, ratios["R"], ratios["P"]))
        out[m.label] = pts
    return out


def plot_pr_curves(cmp: Comparison, path: Path) -> Figure | None:
    """Precision against recall, pooled over scenarios and seeds, one curve per swept method.

    A method swept along one parameter (a threshold: ``probabilistic.confidence``,
    ``paper.epsilon_m``) gives a curve through its sweep values (:func:`pr_points`); the other
    methods are single points. Dotted lines are iso-F contours. Returns None without a method sweep.
    """
    exp = cmp.experiment
    if exp.task != "detection" or not any(a.target != "sim" for a in exp.sweep):
        return None
    fig = _figure(5.6, 4.6)
    ax = fig.subplots()
    r = np.linspace(0.01, 1, 200)
    for f in (0.2, 0.4, 0.6, 0.8):
        ok = 2 * r > f
        p = np.where(ok, f * r / np.where(ok, 2 * r - f, 1.0), np.nan)
        ok &= (p > 0) & (p <= 1)
        ax.plot(r[ok], p[ok], ":", color="0.7", lw=0.8)
        ax.annotate(f"F={f}", (r[ok][-1], p[ok][-1]), fontsize=6, color="0.5")
    colours = _colours(len(exp.methods))
    for k, (label, pts) in enumerate(pr_points(cmp).items()):
        swept = [a for a in exp.sweep if a.target == label]
        R = np.array([p[1] for p in pts])
        P = np.array([p[2] for p in pts])
        if len(swept) == 1:
            ax.plot(R, P, "-o", ms=4, color=colours[k], label=f"{label} ({swept[0].path.split('.', 1)[1]})")
            for value, ri, pi in pts:
                if math.isfinite(ri) and math.isfinite(pi):
                    ax.annotate(format_value(value), (ri, pi), fontsize=6, xytext=(3, 3), textcoords="offset points")
        else:
            ax.plot(R, P, "s", ms=6, color=colours[k], label=label)
    ax.set_xlim(0, 1.02)
    ax.set_ylim(0, 1.02)
    ax.set_xlabel("recall R")
    ax.set_ylabel("precision P")
    ax.legend(fontsize=7, loc="lower left")
    ax.grid(alpha=0.3)
    return (
        "Precision against recall over the swept thresholds, pooled over scenarios and seeds "
        "(sums of N_C, N_A, N_O); dotted lines are iso-F contours",
        _save(fig, path),
    )


def _range_columns(cmp: Comparison) -> list[str]:
    """Every column, or with many variants each method at the middle of its sweep."""
    if len(cmp.columns) <= 8:
        return list(cmp.columns)
    pick = []
    for m in cmp.experiment.methods:
        mine = [c for c in cmp.columns if cmp.variant(c).label == m.label]
        if mine:
            pick.append(mine[len(mine) // 2])
    return pick


def plot_f_vs_range(cmp: Comparison, path: Path) -> Figure | None:
    """F (eq. 15) of the frames where the moving object is at a given range, pooled over cells."""
    if cmp.experiment.task != "detection":
        return None
    cols = _range_columns(cmp)
    fig = _figure(6.0, 4.0)
    ax = fig.subplots()
    drawn = False
    from probdet.metrics.detection import prf

    for colour, c in zip(_colours(len(cols)), cols, strict=True):
        edges, sums = None, None
        for r in cmp.rows:
            g = cmp.group(r, c)
            for o in g.outcomes if g else ():
                rb = (o.result or {}).get("range_bins")
                if o.status != "ok" or not rb:
                    continue
                arr = np.array([rb["N_A"], rb["N_O"], rb["N_C"]], dtype=np.int64)
                edges = np.asarray(rb["edges_m"])
                sums = arr if sums is None else sums + arr
        if sums is None:
            continue
        F = np.array([prf(int(a), int(b), int(n))[2] if a > 0 else math.nan for a, b, n in sums.T])
        centres = 0.5 * (edges[:-1] + edges[1:])
        ax.plot(centres, F, "-o", ms=3, color=colour, label=c)
        drawn = True
    if not drawn:
        return None
    ax.set_xlabel("range of the moving object from the mirror axis [m]")
    ax.set_ylabel("F")
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    return (
        "F against the moving object's range: eq. 15 over the frames where it is in each "
        f"{cmp.experiment.scoring.range_bin_m:g} m bin, pooled over scenarios and seeds",
        _save(fig, path),
    )


def _series_key(g: Group, axis: SweepAxis) -> tuple[str, tuple]:
    """Which line of the plot against ``axis`` a group belongs to, and its x value."""
    point = dict((*g.sim_point, *g.variant.point))
    rest = tuple((k, v) for k, v in (*g.sim_point, *g.variant.point) if k != axis.path)
    return (g.variant.label, rest), point.get(axis.path)


def plot_metric_vs_parameter(cmp: Comparison, axis: SweepAxis, metric: str, path: Path) -> Figure:
    """``metric`` against the values of ``axis``: one panel per scenario, mean and 95 % interval.

    Methods the axis does not change are drawn as dashed horizontal lines (their one value).
    """
    scenarios = [s.label for s in cmp.experiment.scenarios]
    ncols = min(3, len(scenarios))
    nrows = -(-len(scenarios) // ncols)
    fig = _figure(3.6 * ncols + 1.2, 2.8 * nrows + 0.6)
    panels = np.atleast_1d(fig.subplots(nrows, ncols, squeeze=False, sharey=True)).ravel()
    numeric = all(isinstance(v, int | float) and not isinstance(v, bool) for v in axis.values)
    order = {format_value(v): i for i, v in enumerate(axis.values)}
    labels = [m.label for m in cmp.experiment.methods]
    colours = dict(zip(labels, _colours(len(labels)), strict=True))
    for ax, sc in zip(panels, scenarios, strict=False):
        lines: dict[tuple, list[tuple[object, Group]]] = {}
        for g in cmp.groups.values():
            if g.scenario != sc:
                continue
            key, xv = _series_key(g, axis)
            lines.setdefault(key, []).append((xv, g))
        for (label, rest), pts in lines.items():
            tag = label + (" " + ", ".join(f"{k.split('.', 1)[1]}={format_value(v)}" for k, v in rest) if rest else "")
            if all(xv is None for xv, _ in pts):
                m = pts[0][1].stats[metric].mean
                if math.isfinite(m):
                    ax.axhline(m, ls="--", lw=1, color=colours[label], label=tag)
                continue
            pts = sorted(pts, key=lambda p: p[0] if numeric else order[format_value(p[0])])
            xs = [p[0] if numeric else order[format_value(p[0])] for p in pts]
            iv = [p[1].stats[metric] for p in pts]
            mean = np.array([i.mean for i in iv])
            err = np.vstack(
                [
                    [i.mean - i.lo if math.isfinite(i.lo) else 0 for i in iv],
                    [i.hi - i.mean if math.isfinite(i.hi) else 0 for i in iv],
                ]
            )
            ax.errorbar(xs, mean, yerr=err, fmt="-o", ms=3, capsize=2, color=colours[label], label=tag)
        ax.set_title(sc, fontsize=9)
        ax.set_xlabel(axis.path)
        if not numeric:
            ax.set_xticks(range(len(axis.values)), [format_value(v) for v in axis.values])
        ax.set_ylim(0, 1.02)
        ax.grid(alpha=0.3)
    for ax in panels[len(scenarios) :]:
        ax.set_visible(False)
    panels[0].set_ylabel(metric)
    panels[0].legend(fontsize=6)
    return (
        f"{metric} against {axis.path}: mean over seeds with the 95 % {INTERVAL_NAMES[cmp.experiment.interval]}"
        "; dashed lines are methods the parameter does not change",
        _save(fig, path),
    )


def plot_factor_bins(cmp: Comparison, path: Path) -> Figure | None:
    """One panel per factor: F per bin for each method column (bars); None without factors."""
    from probdet.experiments.factor_bins import factor_bins

    bins = factor_bins(cmp)
    if not bins:
        return None
    n = len(bins)
    cols = 4
    fig = _figure(3.2 * cols, 2.6 * math.ceil(n / cols))
    axes = np.atleast_1d(fig.subplots(math.ceil(n / cols), cols)).ravel()
    colours = _colours(len(cmp.columns))
    for ax, (name, rows) in zip(axes, bins.items(), strict=False):
        x = np.arange(len(rows))
        w = 0.8 / max(len(cmp.columns), 1)
        for j, (col, colour) in enumerate(zip(cmp.columns, colours, strict=True)):
            F = [b.metrics(col)["F"] for b in rows]
            ax.bar(x + (j - (len(cmp.columns) - 1) / 2) * w, np.nan_to_num(F, nan=0.0), w, color=colour, label=col)
        ax.set_xticks(x, [f"{b.label}\n({b.n_sequences})" for b in rows], fontsize=6)
        ax.set_title(name, fontsize=8)
        ax.set_ylim(0, 1.02)
        ax.axhline(0.8, color="grey", lw=0.6, ls=":")
        ax.grid(alpha=0.3, axis="y")
    for ax in axes[n:]:
        ax.set_visible(False)
    axes[0].set_ylabel("F")
    axes[0].legend(fontsize=6)
    return (
        "F against each factor of the randomised scenes, pooled counts per bin (number of sequences in "
        "brackets); the dotted line is F = 0.8",
        _save(fig, path),
    )


def write_plots(cmp: Comparison, plot_dir: Path) -> list[Figure]:
    """Every plot that applies to the experiment, into ``plot_dir``; returns (caption, path) pairs."""
    exp = cmp.experiment
    figs: list[Figure] = []
    main = METRICS[exp.task]
    for m in ("F",) if exp.task == "detection" else main:
        figs.append(plot_bars(cmp, m, plot_dir / f"bars_{m}.png"))
    for maker, name in (
        (plot_pr_curves, "pr_curves.png"),
        (plot_f_vs_range, "f_vs_range.png"),
        (plot_factor_bins, "F_vs_factors.png"),
    ):
        fig = maker(cmp, plot_dir / name)
        if fig is not None:
            figs.append(fig)
    for axis in exp.sweep:
        for m in ("F",) if exp.task == "detection" else main:
            safe = axis.path.replace(".", "_")
            figs.append(plot_metric_vs_parameter(cmp, axis, m, plot_dir / f"{m}_vs_{safe}.png"))
    return figs


def figure_paths(figs: Sequence[Figure]) -> list[Path]:
    """The paths of ``figs``."""
    return [p for _, p in figs]
