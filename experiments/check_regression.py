"""Run the regression suite and check its scores against the stored baseline (exit 1 on a regression).

    python experiments/check_regression.py                       # the whole suite, then the check
    python experiments/check_regression.py --short               # the short form the test suite runs
    python experiments/check_regression.py --no-run              # check what results/ holds, run nothing
    python experiments/check_regression.py --update              # re-record the baseline (deliberately)

The suite (default experiments/regression.yaml, format probdet-regression/1) is a list of groups,
each an experiment; group G runs into RESULTS/regression/G/ with the experiment runner, so an
interrupted run resumes and finished cells are reused (--fresh recomputes them after a change of
the detectors, --resimulate also remakes the sequences after a change of the simulator). The
check prints baseline against now per (group, scenario, method), pooled over seeds, and every
finding; it exits 0 when nothing fails, 1 on a regression or a missing, new or redefined cell,
2 on bad input. --update writes the baseline (the suite's `baseline:` file, or --baseline)
atomically from this run, keeping its tolerances; with --short only the short groups are
re-recorded. experiments/README.md says when and how to update it.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from probdet import __version__
from probdet.commands.run import describe, report_failures
from probdet.errors import InputError
from probdet.experiments.baseline import (
    FORMAT,
    Tolerances,
    baseline_document,
    check_records,
    format_check,
    read_baseline,
    write_baseline,
)
from probdet.experiments.provenance import code_hash, code_revision
from probdet.experiments.regression import load_suite, records_of, run_suite, suite_records
from probdet.experiments.report import write_report
from probdet.experiments.runner import RunOptions
from probdet.io.outputs import check_file, check_root, claim_workspace, contains_line, mark_workspace

HERE = Path(__file__).resolve().parent
OWNER = "run"  # the groups' folders are experiment workspaces, as probdet run writes them


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument(
        "suite",
        nargs="?",
        type=Path,
        default=HERE / "regression.yaml",
        help="regression suite (default: experiments/regression.yaml)",
    )
    p.add_argument("--baseline", type=Path, help="baseline file (default: the suite's 'baseline:')")
    p.add_argument(
        "--results",
        type=Path,
        default=Path("results"),
        help="results folder (default: results); group G writes DIR/<suite name>/G/",
    )
    p.add_argument("--short", action="store_true", help="only the groups of the short form (short: true)")
    p.add_argument("--no-run", action="store_true", help="check the results on disk, run nothing")
    p.add_argument("--update", action="store_true", help="re-record the baseline from this run (keeps its tolerances)")
    p.add_argument("--jobs", "-j", type=int, help="local processes (default: all cores)")
    p.add_argument("--fresh", action="store_true", help="recompute every cell (the simulated sequences are kept)")
    p.add_argument("--resimulate", action="store_true", help="also simulate every sequence again")
    p.add_argument("--progress", choices=["auto", "on", "off"], default="auto", help="progress bar on stderr")
    return p


def run(args: argparse.Namespace) -> int:
    """Run, check or update; the exit status (0 passed or updated, 1 a regression)."""
    suite = load_suite(args.suite)
    baseline_path = args.baseline or suite.baseline
    previous = None
    if args.update:
        check_file(
            baseline_path,
            inputs=[args.suite.resolve()],
            what="regression baseline",
            signature=contains_line(f'"format": "{FORMAT}"'),
        )
        if baseline_path.exists():
            previous = read_baseline(baseline_path)
    else:
        previous = read_baseline(baseline_path)
    groups = suite.selected(short=args.short)
    root = args.results / suite.source.stem
    inputs = [args.suite.resolve(), baseline_path.resolve()]
    check_root(root, inputs=inputs)
    if not args.no_run:
        for g in groups:
            claim_workspace(
                root / g.name,
                owner=OWNER,
                source=suite.source,
                digest=g.experiment.digest(),
                inputs=inputs,
                legacy="summary.json",
            )
        for g in groups:
            mark_workspace(root / g.name, owner=OWNER, source=suite.source, digest=g.experiment.digest())
        show = args.progress == "on" or (args.progress == "auto" and sys.stderr.isatty())
        opts = RunOptions(results_dir=root, jobs=args.jobs, fresh=args.fresh, resimulate=args.resimulate, progress=show)
        records = []
        for g, result in zip(groups, run_suite(suite, opts, short=args.short), strict=True):
            write_report(result)
            print(describe(result), file=sys.stderr)
            report_failures(result)
            records += records_of(g.name, result.outcomes)
    else:
        records = suite_records(suite, root, short=args.short)
    names = [g.name for g in groups]
    check = None if previous is None else check_records(previous, records, groups=names, stale_groups=not args.short)
    if check is not None:
        print(format_check(check), end="")
    if not args.update:
        return 1 if check.failed else 0
    tolerances = previous["tolerances"] if previous is not None else Tolerances()
    provenance = {"revision": code_revision(), "version": __version__, "source_hash": code_hash()}
    doc = baseline_document(
        suite, records, groups=names, tolerances=tolerances, previous=previous, provenance=provenance
    )
    write_baseline(baseline_path, doc)
    n = sum(len(doc["groups"][g]["cells"]) for g in names)
    print(f"wrote {baseline_path}: {n} cells of {len(names)} group(s) recorded at revision {provenance['revision']}")
    return 0


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    try:
        return run(args)
    except InputError as exc:
        print(f"check_regression: error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"check_regression: error: {exc.filename or ''}: {exc.strerror or exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
