"""``compare``: run what is missing, then the tables, the plots, the overlay strip and the reports."""

from __future__ import annotations

import shutil
from collections.abc import Sequence
from contextlib import ExitStack
from dataclasses import dataclass
from pathlib import Path

from probdet.experiments.aggregate import Comparison, aggregate
from probdet.experiments.config import Experiment
from probdet.experiments.report import Figure, markdown_section
from probdet.experiments.results import RunResult
from probdet.experiments.runner import RunOptions, run_experiment
from probdet.io.atomic import atomic_write_text
from probdet.io.outputs import staged_dir

__all__ = ["Compared", "compare_experiment", "markdown_assets", "write_results_markdown"]


@dataclass(frozen=True, slots=True)
class Compared:
    """An experiment after ``compare``: its run, its comparison and its figures."""

    run: RunResult
    comparison: Comparison
    figures: tuple[Figure, ...]


def compare_experiment(
    exp: Experiment,
    options: RunOptions | None = None,
    *,
    plots: bool = True,
    overlay: bool = True,
    run_missing: bool = True,
) -> Compared:
    """Run the missing cells of ``exp``, then write ``plots/``; the figures are for ``write_report``.

    Parameters
    ----------
    run_missing : bool
        False: run nothing, tabulate the cells already done (the others show as pending).
    plots : bool
        Write the plots (bars, PR curves, F against range, metric against each swept parameter).
    overlay : bool
        Also draw the Fig. 7-style overlay strip (runs each shown method once more on one sequence).
    """
    from probdet.experiments.plots import write_plots
    from probdet.experiments.strip import overlay_strip

    options = options or RunOptions()
    if run_missing:
        run = run_experiment(exp, options)
    else:
        from probdet.experiments.runner import experiment_dir, load_outcomes

        out = experiment_dir(exp, options.results_dir)
        outcomes = tuple(load_outcomes(exp, out))
        run = RunResult(
            experiment=exp,
            out_dir=out,
            outcomes=outcomes,
            computed=0,
            reused=sum(o.status == "ok" for o in outcomes),
            simulated=0,
            wall_s=0.0,
        )
    cmp = aggregate(exp, run.outcomes)
    figures: list[Figure] = []
    if any(o.status == "ok" for o in run.outcomes):
        plot_dir = run.out_dir / "plots"
        if plots:
            figures += write_plots(cmp, plot_dir)
        if overlay and run_missing:  # the strip runs the methods once more
            strip = overlay_strip(exp, run.out_dir, plot_dir / "overlay_strip.png")
            if strip is not None:
                figures.append(strip)
    return Compared(run=run, comparison=cmp, figures=tuple(figures))


def markdown_assets(path: str | Path) -> Path:
    """The folder of a results page's figures: ``<folder of path>/<stem of path>``."""
    path = Path(path)
    return path.parent / path.stem


def write_results_markdown(
    path: Path,
    compared: Sequence[Compared],
    *,
    title: str = "Measured results",
    command: str | None = None,
    force: bool = False,
) -> Path:
    """One Markdown file of several experiments (``docs/results.md``), figures copied beside it.

    The figures go to ``<folder of path>/<stem of path>/<experiment>/`` and are linked relatively,
    so the file and its pictures can be committed together (``results/`` is not). That folder is
    staged and committed as one output of ``probdet compare`` (:func:`probdet.io.outputs.staged_dir`):
    the figures it wrote before are replaced, other files in it are kept (``force``: the folder
    need not be one compare wrote).
    """
    path = Path(path)
    assets = markdown_assets(path)
    lines = [f"# {title}", ""]
    if command:
        lines += [
            f"Regenerate with `{command}`. Every number below is measured by that command on the "
            "built-in simulated suite; nothing is typed in by hand.",
            "",
        ]
    lines += [
        "Entries are the mean over seeds with the 95 % interval in brackets; `paper` gives the value "
        "the paper published for that scenario and method, where there is one.",
        "",
    ]
    with ExitStack() as stack:
        work = None
        if assets.exists() or any(c.figures for c in compared):
            work = stack.enter_context(staged_dir(assets, owner="compare", force=force))
            work.mkdir()
        for c in compared:
            figs = []
            for caption, fig_path in c.figures:
                name = Path(c.run.experiment.name) / Path(fig_path).name
                assert work is not None
                (work / name).parent.mkdir(parents=True, exist_ok=True)
                shutil.copyfile(fig_path, work / name)
                figs.append((caption, assets / name))
            lines.append(markdown_section(c.comparison, figures=figs, relative_to=path.parent, level=2))
    atomic_write_text(path, "\n".join(lines))
    return path
