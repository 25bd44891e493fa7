"""``probdet compare``: run what is missing, print the side-by-side table, write plots and reports."""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path

from probdet.commands.run import (
    INPUTS,
    add_execution_arguments,
    describe,
    load_experiments,
    options_from,
    report_failures,
    run_status,
    worse_status,
)
from probdet.errors import InputError
from probdet.experiments.compare import compare_experiment, markdown_assets, write_results_markdown
from probdet.experiments.report import comparison_text, shown_path, write_report
from probdet.io.outputs import Output, check_dir, contains_line, input_paths, target

NAME = "compare"
HELP = "compare methods on an experiment: table of R/P/F (or E1/E2) over seeds, plots, report"
DESCRIPTION = """Run the missing cells of each experiment (as probdet run does), then print the
side-by-side table: methods as columns, scenarios as rows, R, P, F (E1, E2 for partner
experiments) as the mean over seeds with its 95 % interval (Student t, or the percentile
bootstrap with 'interval: bootstrap'), and the paper's published number where there is one.

Writes results/<experiment>/plots/: bars of F per scenario and method, PR curves (when a method's
threshold is swept, e.g. probabilistic.confidence and paper.epsilon_m on the same axes), F against
the moving object's range, F against each swept parameter, and a Fig. 7-style overlay strip of
one scenario; report.md links them.

--no-run tabulates the cells already done and runs nothing (to look at a sweep while it runs).
--markdown FILE writes one Markdown file of all the given experiments with the figures copied
into FILE's folder (how docs/results.md is made).

examples:
  probdet compare experiments/headline.yaml
  probdet compare --markdown docs/results.md experiments/paper_table2.yaml experiments/paper_table3.yaml
"""

OUTPUTS = (
    Output("results", "root", "results folder"),
    Output("markdown", "file", "results page", contains_line("Regenerate with `probdet compare")),
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_execution_arguments(p)
    p.add_argument(
        "--markdown",
        type=Path,
        metavar="FILE",
        help="also write one Markdown file of all the experiments (figures beside it)",
    )
    p.add_argument(
        "--no-run",
        action="store_true",
        help="run nothing: tabulate the cells already done (e.g. while a cluster works)",
    )
    p.add_argument("--no-plots", action="store_true", help="tables and report only")
    p.add_argument("--no-overlay", action="store_true", help="skip the overlay strip")


def run(args: argparse.Namespace) -> int:
    if args.no_run and (args.fresh or args.resimulate):  # "recompute every cell" and "run nothing"
        flag = "--fresh" if args.fresh else "--resimulate"
        raise InputError(
            f"runs nothing: it cannot go with {flag}, which recomputes every cell", where="option '--no-run'"
        )
    markdown = target(args, "markdown")
    if markdown is not None and markdown.suffix.lower() not in (".md", ".markdown"):  # figures go in FILE's stem
        raise InputError(
            "a results page must be a .md file (its figures go in a folder of its stem)", source=args.markdown
        )
    if markdown is not None:  # the figures' folder beside FILE, checked before anything runs
        check_dir(
            markdown_assets(markdown), owner=NAME, inputs=input_paths(args, INPUTS), force=args.force, names=("*/*",)
        )
    experiments = load_experiments(args)  # all validated, their folders claimed, before anything runs
    opts = options_from(args)
    status = 0
    done = []
    for exp in experiments:
        c = compare_experiment(
            exp,
            opts,
            plots=not args.no_plots,
            overlay=not (args.no_overlay or args.no_plots),
            run_missing=not args.no_run,
        )
        wrote = not args.no_run or any(o.status == "ok" for o in c.run.outcomes)
        if wrote:
            write_report(c.run, figures=c.figures)
        done.append(c)
        print(comparison_text(c.comparison))
        print()
        line = describe(c.run)
        print(line if wrote else line.rsplit(" -> ", 1)[0] + " (no cell done yet: no report written)")
        report_failures(c.run)
        status = worse_status(status, run_status(c.run))
        sys.stdout.flush()
    if args.markdown is not None:
        command = "probdet compare --markdown " + " ".join(
            shlex.quote(shown_path(x)) for x in (args.markdown, *args.configs)
        )
        path = write_results_markdown(markdown, done, command=command, force=args.force)
        print(f"wrote {args.markdown if path == markdown else path}")
    return status
