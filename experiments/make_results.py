"""Regenerate docs/results.md from the shipped experiment configs.

Runs (or resumes) every experiment below with ``probdet compare`` and writes one Markdown file
with the tables and the figures copied beside it (``docs/results/<experiment>/*.png``):

    .venv/bin/python experiments/make_results.py                 # all shipped configs
    .venv/bin/python experiments/make_results.py --jobs 8 --scheduler tcp://host:8786
    .venv/bin/python experiments/make_results.py --configs experiments/headline.yaml --output my-results.md

It does what ``probdet compare --markdown docs/results.md CONFIG ...`` does, with the configs in
this order; finished cells in results/ are reused, so a second run only redraws (``--fresh``
recomputes them after a change of the detectors).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from probdet.commands.run import describe, report_failures
from probdet.errors import InputError
from probdet.experiments.compare import compare_experiment, write_results_markdown
from probdet.experiments.config import load_experiment
from probdet.experiments.report import comparison_text, shown_path, write_report
from probdet.experiments.runner import RunOptions

HERE = Path(__file__).resolve().parent
CONFIGS = [
    "headline",
    "paper_table2",
    "paper_conditions",
    "paper_table3",
    "partner",
    "ablations",
    "pr_curves",
    "noise_odometry",
    "noise_odometry_model",
    "noise_pixel",
    "noise_illumination",
    "cameras",
    "generalization",
]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--configs", nargs="+", type=Path, help="experiment files (default: the shipped ones)")
    p.add_argument("--output", type=Path, default=HERE.parent / "docs" / "results.md", help="Markdown to write")
    p.add_argument("--results", type=Path, default=Path("results"), help="results folder (default: results)")
    p.add_argument("--jobs", "-j", type=int, help="local processes (default: all cores)")
    p.add_argument("--scheduler", help="Dask scheduler address, or 'local'")
    p.add_argument("--fresh", action="store_true", help="recompute every cell (the simulated sequences are kept)")
    p.add_argument(
        "--resimulate", action="store_true", help="also simulate every sequence again (after a change of the simulator)"
    )
    args = p.parse_args(argv)
    configs = args.configs or [HERE / f"{name}.yaml" for name in CONFIGS]
    try:
        experiments = [load_experiment(c) for c in configs]  # all validated before anything runs
        opts = RunOptions(
            results_dir=args.results,
            jobs=args.jobs,
            scheduler=args.scheduler,
            fresh=args.fresh,
            resimulate=args.resimulate,
            progress=sys.stderr.isatty(),
        )
        done = []
        for exp in experiments:
            c = compare_experiment(exp, opts)
            write_report(c.run, figures=c.figures)
            print(comparison_text(c.comparison), end="\n\n")
            print(describe(c.run), flush=True)
            report_failures(c.run)
            done.append(c)
    except InputError as exc:
        print(f"make_results: error: {exc}", file=sys.stderr)
        return 2
    command = "python experiments/make_results.py" + (
        "" if args.configs is None else " --configs " + " ".join(shown_path(c) for c in configs)
    )
    path = write_results_markdown(args.output, done, command=command)
    print(f"wrote {shown_path(path)}")
    return 1 if any(c.run.failed for c in done) else 0


if __name__ == "__main__":
    sys.exit(main())
