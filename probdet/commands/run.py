"""``probdet run``: run every cell of an experiment config, resuming where an earlier run stopped."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from probdet.errors import InputError
from probdet.experiments.config import Experiment, load_experiment
from probdet.experiments.report import write_report
from probdet.experiments.results import RunResult
from probdet.experiments.runner import RunOptions, check_resimulate, experiment_dir, run_experiment
from probdet.io.outputs import Output, claim_workspace, input_paths, mark_workspace

NAME = "run"
HELP = "run an experiment config: every (scenario, method, seed, sweep point) cell, into results/"
DESCRIPTION = """Run an experiment file (format: probdet-experiment/1, see experiments/README.md):
every (scenario, method, seed, sweep point) cell. Each simulated sequence is made once and shared
by all methods. Writes results/<experiment>/: cells.csv (one row per cell), summary.json (config
hash, package version, resolved config, seeds), report.md, and per cell its detections.csv or
partners.csv and result.json.

Finished cells are never recomputed (a cell is done when its result.json exists and its config
has not changed), so an interrupted run resumes; failed cells are reported with their error, do
not stop the others, and are retried by the next run. The code is not part of that check: after
changing a detector, --fresh recomputes every cell (keeping the simulated sequences), and
--resimulate also simulates the sequences again (after changing the simulator).

Cells run in --jobs local processes (default: all cores), or on Dask with --scheduler ADDRESS or
--scheduler local (pip install 'probdet[distributed]'; on a cluster the results folder must be
on a file system every worker sees). The numbers are the same whichever way they run.

An experiment's name is its folder: two configs of one name are refused, in one invocation and
in one results folder (DIR/<name>/.probdet-output records the config file that owns the name and
its hash; a copy of the same config is the same experiment; --force hands the name to another).

example:
  probdet run experiments/headline.yaml --jobs 2
  probdet run experiments/pr_curves.yaml --scheduler tcp://10.0.0.5:8786
"""

INPUTS = ("configs",)
OUTPUTS = (Output("results", "root", "results folder"),)
WORKSPACE_OWNER = "run"  # compare writes the same experiment folders


def add_execution_arguments(p: argparse.ArgumentParser) -> None:
    """Options shared by ``run`` and ``compare``."""
    p.add_argument("configs", nargs="+", metavar="CONFIG", help="experiment file(s) (YAML)")
    p.add_argument(
        "--results",
        type=Path,
        default=Path("results"),
        metavar="DIR",
        help="results folder (default: results); the experiment writes DIR/<name>/",
    )
    p.add_argument(
        "--jobs",
        "-j",
        type=int,
        metavar="N",
        help="parallel local processes, or local Dask workers (default: all cores)",
    )
    p.add_argument(
        "--scheduler", metavar="ADDRESS", help="run on Dask: a scheduler address, or 'local' for a local cluster"
    )
    p.add_argument(
        "--fresh",
        action="store_true",
        help="recompute every cell (after changing a detector); simulated sequences are kept",
    )
    p.add_argument(
        "--resimulate", action="store_true", help="also simulate every sequence again (after changing the simulator)"
    )
    p.add_argument(
        "--progress",
        choices=["auto", "on", "off"],
        default="auto",
        help="progress bar on stderr (auto: when stderr is a terminal)",
    )
    p.add_argument(
        "--force",
        action="store_true",
        help="hand an experiment name over to this config when DIR/<name> holds another config's results",
    )


def load_experiments(args: argparse.Namespace) -> list[Experiment]:
    """Load and validate every config, claim each experiment's folder, before anything runs.

    An experiment name is a folder of the results: two different config files of one name are
    refused (naming both), and so is a results folder that another config file's run wrote (its
    marker names that file and its config hash; a copy of the same config is the same experiment)
    unless --force. The same config given twice runs once.
    """
    experiments: list[Experiment] = []
    seen: dict[str, Experiment] = {}
    for c in args.configs:
        exp = load_experiment(c)
        first = seen.get(exp.name)
        if first is None:
            seen[exp.name] = exp
            experiments.append(exp)
        elif Path(str(first.source)).resolve() != Path(str(exp.source)).resolve() and first.digest() != exp.digest():
            raise InputError(
                f"has the experiment name {exp.name!r}, as {first.source} does: each experiment "
                "writes results/<name>/, so the names must differ",
                source=c,
            )
    inputs = input_paths(args, INPUTS)
    for exp in experiments:
        claim_workspace(
            experiment_dir(exp, args.results),
            owner=WORKSPACE_OWNER,
            source=str(exp.source),
            digest=exp.digest(),
            inputs=inputs,
            force=args.force,
            legacy=is_unmarked_workspace,
        )
    if args.resimulate:  # every experiment's cached data checked before the first one removes any
        check_resimulate(experiments, args.results)
    for exp in experiments:
        mark_workspace(
            experiment_dir(exp, args.results), owner=WORKSPACE_OWNER, source=str(exp.source), digest=exp.digest()
        )
    return experiments


def is_unmarked_workspace(folder: Path) -> bool:
    """Whether ``folder`` is an experiment workspace written before workspaces had a marker.

    Both files must be probdet's: ``summary.json`` of format ``probdet-experiment-summary/1`` naming
    this folder's experiment, and ``cells.csv`` with the cell table's header. A folder that merely
    holds a file named ``summary.json`` is not one.
    """
    try:
        summary = json.loads((folder / "summary.json").read_text(encoding="utf-8"))
        with open(folder / "cells.csv", encoding="utf-8") as fh:
            header = fh.readline().rstrip("\r\n")
    except (OSError, ValueError):
        return False
    return (
        isinstance(summary, dict)
        and summary.get("format") == "probdet-experiment-summary/1"
        and summary.get("experiment") == folder.name
        and isinstance(summary.get("config_hash"), str)
        and header.startswith("cell,scenario,method,method_name,seed,")
    )


def options_from(args: argparse.Namespace) -> RunOptions:
    """RunOptions from the parsed shared options."""
    show = args.progress == "on" or (args.progress == "auto" and sys.stderr.isatty())
    return RunOptions(
        results_dir=args.results,
        jobs=args.jobs,
        scheduler=args.scheduler,
        fresh=args.fresh,
        resimulate=args.resimulate,
        progress=show,
    )


def describe(result: RunResult) -> str:
    """One line: cells run, reused, recomputed for bad outputs, failed, the time, and where the report is."""
    failed = len(result.failed)
    redo = ""
    if result.recomputed:
        cell, why = result.recomputed[0]
        more = f" and {len(result.recomputed) - 1} more" if len(result.recomputed) > 1 else ""
        redo = (
            f", {len(result.recomputed)} finished cell(s) recomputed because their outputs failed the check "
            f"({cell}: {why}{more})"
        )
    return (
        f"{result.experiment.name}: {len(result.outcomes)} cells ({result.computed} run now, "
        f"{result.reused} reused{redo}, {failed} failed; {result.simulated} sequences simulated) in "
        f"{result.wall_s:.0f} s ({result.cpu_s:.0f} CPU-s in the workers) -> {result.out_dir / 'report.md'}"
    )


def report_failures(result: RunResult, limit: int = 10) -> None:
    """Print the failed cells and their errors, and a warning about stale cells, to stderr."""
    stale = result.stale
    if stale:
        print(
            f"  note: {len(stale)} cell(s) were computed by other probdet code than the installed one "
            "(reused, or the code changed during the run); --fresh recomputes them",
            file=sys.stderr,
        )
    for o in result.failed[:limit]:
        print(f"  failed {o.cell.cell_id}: {o.error}", file=sys.stderr)
    if len(result.failed) > limit:
        print(f"  ... {len(result.failed) - limit} more failed (see cells.csv)", file=sys.stderr)


def add_arguments(p: argparse.ArgumentParser) -> None:
    add_execution_arguments(p)


def run(args: argparse.Namespace) -> int:
    experiments = load_experiments(args)  # all validated, their folders claimed, before anything runs
    opts = options_from(args)
    status = 0
    for exp in experiments:
        result = run_experiment(exp, opts)
        write_report(result)
        print(describe(result))
        report_failures(result)
        status = worse_status(status, run_status(result))
    return status


def worse_status(a: int, b: int) -> int:
    """The exit status of two experiments together: a defect (1) over bad input (2) over success (0)."""
    return 1 if 1 in (a, b) else max(a, b)


def run_status(result: RunResult) -> int:
    """The exit status of one experiment: 0 when every cell is ok; 1 when a cell failed on a defect (an error
    other than bad input: one to report), also when others failed on bad input; 2 when the only failures are
    bad input (a file of the user's, a sequence that cannot be read: each cell's line names it)."""
    failed = result.failed
    if any(not o.bad_input for o in failed):
        return 1
    return 2 if failed else 0
