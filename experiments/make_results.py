"""Regenerate docs/results.md from the shipped experiment configs.

Runs (or resumes) every experiment below with ``probdet compare`` and writes one Markdown file
with the tables and the figures copied beside it (``docs/results/<experiment>/*.png``):

    .venv/bin/python experiments/make_results.py                 # all shipped configs
    .venv/bin/python experiments/make_results.py --jobs 8 --scheduler tcp://host:8786
    .venv/bin/python experiments/make_results.py --configs experiments/headline.yaml --output /tmp/r.md

It is the same as ``probdet compare --markdown docs/results.md CONFIG ...`` with the configs in
this order; finished cells in results/ are reused, so a second run only redraws.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from probdet.cli import main as probdet

HERE = Path(__file__).resolve().parent
CONFIGS = ["headline", "paper_table2", "paper_table3", "partner", "ablations", "pr_curves", "noise_odometry",
           "noise_odometry_model", "noise_pixel", "noise_illumination"]


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--configs", nargs="+", type=Path, help="experiment files (default: the shipped ones)")
    p.add_argument("--output", type=Path, default=HERE.parent / "docs" / "results.md", help="Markdown to write")
    p.add_argument("--results", type=Path, default=Path("results"), help="results folder (default: results)")
    p.add_argument("--jobs", "-j", type=int, help="local processes (default: all cores)")
    p.add_argument("--scheduler", help="Dask scheduler address, or 'local'")
    args = p.parse_args(argv)
    configs = args.configs or [HERE / f"{name}.yaml" for name in CONFIGS]
    cmd = ["compare", "--markdown", str(args.output), "--results", str(args.results), *map(str, configs)]
    if args.jobs:
        cmd += ["--jobs", str(args.jobs)]
    if args.scheduler:
        cmd += ["--scheduler", args.scheduler]
    return probdet(cmd)


if __name__ == "__main__":
    sys.exit(main())
