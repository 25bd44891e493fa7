"""``report.md`` of an experiment, and the Markdown section that ``docs/results.md`` is made of."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from probdet import __version__
from probdet.experiments.aggregate import Comparison, aggregate
from probdet.experiments.factor_bins import factor_markdown
from probdet.experiments.result_tables import metric_table, pooled_table, render, table_caption
from probdet.experiments.results import RunResult
from probdet.io.atomic import atomic_write_text

__all__ = ["Figure", "markdown_section", "write_report", "comparison_text", "shown_path"]

Figure = tuple[str, Path]  # (caption, path of the image)


def shown_path(path: str | Path) -> str:
    """``path`` as a reader should see it: relative to the working folder when inside it."""
    p = Path(path)
    if p.is_absolute():
        try:
            return p.relative_to(Path.cwd()).as_posix()
        except ValueError:
            return p.as_posix()
    return p.as_posix()


def comparison_text(cmp: Comparison) -> str:
    """The tables as aligned plain text (what ``probdet compare`` prints)."""
    exp = cmp.experiment
    parts = [
        f"{exp.name}: {exp.task}, {len(exp.scenarios)} scenario(s) x {len(cmp.columns)} method "
        f"variant(s) x {len(exp.seeds)} seed(s)"
    ]
    for m in exp.metrics:
        if m in cmp.groups[next(iter(cmp.groups))].stats:
            parts += ["", table_caption(cmp, m), render(metric_table(cmp, m), markdown=False)]
    factors = factor_markdown(cmp)
    if factors:  # randomised scenes: the pooled table and F against each factor
        parts += ["", "Pooled over seeds:", render(pooled_table(cmp), markdown=False), factors.rstrip("\n")]
    return "\n".join(parts)


def markdown_section(
    cmp: Comparison,
    *,
    figures: Sequence[Figure] = (),
    relative_to: Path | None = None,
    level: int = 2,
    summary: dict[str, Any] | None = None,
) -> str:
    """Markdown of one experiment: description, one table per metric, the pooled table, failures, figures.

    Figure paths are written relative to ``relative_to`` (the folder of the Markdown file).
    """
    exp = cmp.experiment
    h = "#" * level
    lines = [f"{h} {exp.name}", ""]
    if exp.description:
        lines += [exp.description, ""]
    methods = ", ".join(f"`{m.label}`" + (f" ({m.method})" if m.label != m.method else "") for m in exp.methods)
    scen = ", ".join(f"`{s.label}`" for s in exp.scenarios)
    lines += [
        f"Task: {exp.task}. Scenarios: {scen}. Methods: {methods}. Seeds: {', '.join(map(str, exp.seeds))}"
        + (f". Sequences cut to {exp.duration_s:g} s" if exp.duration_s else "")
        + "."
    ]
    if exp.sweep:
        lines += ["Sweep: " + "; ".join(f"`{a.path}` in {list(a.values)}" for a in exp.sweep) + "."]
    if exp.source:
        lines += ["", f"Reproduce: `probdet compare {shown_path(exp.source)}`"]
    if summary is not None:
        rev = summary.get("package", {}).get("revision")
        lines += [
            "",
            f"probdet {__version__}"
            + (f" (revision {rev[:12]}{'+dirty' if rev.endswith('+dirty') else ''})" if rev else "")
            + f", config hash `{summary['config_hash'][:12]}`.",
        ]
    for m in exp.metrics:
        if m in next(iter(cmp.groups.values())).stats:
            lines += ["", f"{table_caption(cmp, m)}.", "", render(metric_table(cmp, m), markdown=True)]
    lines += [
        "",
        "Pooled over seeds (ratios of the summed counts, as the paper reports one sequence):",
        "",
        render(pooled_table(cmp), markdown=True),
    ]
    factors = factor_markdown(cmp)
    if factors:
        lines += [factors.rstrip("\n")]
    failed = [o for g in cmp.groups.values() for o in g.outcomes if o.status == "failed"]
    pending = [o for g in cmp.groups.values() for o in g.outcomes if o.status == "pending"]
    if failed or pending:
        lines += ["", f"{len(failed)} cell(s) failed, {len(pending)} not run yet:", ""]
        lines += [f"- `{o.cell.cell_id}`: {o.error}" for o in failed[:50]]
        if len(failed) > 50:
            lines += [f"- ... and {len(failed) - 50} more (cells.csv lists them all)"]
    for caption, path in figures:
        rel = Path(path)
        if relative_to is not None:
            rel = Path(_relpath(Path(path), relative_to))
        lines += ["", f"![{caption}]({rel.as_posix()})", "", f"*{caption}*"]
    return "\n".join(lines) + "\n"


def _relpath(path: Path, start: Path) -> str:
    import os

    return os.path.relpath(path.resolve(), start.resolve())


def write_report(result: RunResult, *, figures: Sequence[Figure] = ()) -> Path:
    """Write ``report.md`` in the experiment's results folder; returns its path."""
    import json

    out: Path = result.out_dir
    cmp = aggregate(result.experiment, result.outcomes)
    try:
        summary = json.loads((out / "summary.json").read_text(encoding="utf-8"))
    except (OSError, ValueError):
        summary = None
    text = markdown_section(cmp, figures=figures, relative_to=out, level=1, summary=summary)
    text += (
        "\nFiles: `cells.csv` (one row per cell), `summary.json` (config hash, version, resolved config), "
        "`cells/<cell>/` (detections or partners, result.json).\n"
    )
    path = out / "report.md"
    atomic_write_text(path, text)
    return path
