"""``probdet evaluate``: R, P, F of a detections file against a sequence's ground truth (eq. 15)."""

from __future__ import annotations

import argparse
import json

from probdet.errors import InputError
from probdet.metrics.detection_files import evaluate_files

NAME = "evaluate"
HELP = "score detections.csv against groundtruth.csv: N_A, N_O, N_C, R, P, F (eq. 15)"
DESCRIPTION = """Score a detections file against the sequence's ground truth exactly as FORMATS.md
defines it: moving objects inside the floor ring are visible, those within --max-range are
projected; detections match visible objects of the same frame within 10 degrees of bearing,
one to one, greedily by smallest error; matches to visible objects beyond the range are ignored.

example:
  probdet evaluate seq det.csv --json
"""


INPUTS = ("sequence", "detections")
OUTPUTS = ()  # prints only


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("sequence", help="sequence directory with groundtruth.csv")
    p.add_argument("detections", help="detections.csv")
    p.add_argument("--max-range", type=float, default=5.0, help="evaluation range [m] (default 5)")
    p.add_argument("--match-deg", type=float, default=10.0, help="bearing match window [deg]")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def run(args: argparse.Namespace) -> int:
    if not args.max_range > 0:  # also refuses nan
        raise InputError(f"must be > 0 m, got {args.max_range}", where="option '--max-range'")
    if not 0 < args.match_deg <= 180:
        raise InputError(f"must be in (0, 180] deg, got {args.match_deg}", where="option '--match-deg'")
    s = evaluate_files(args.sequence, args.detections, max_range_m=args.max_range, match_deg=args.match_deg)
    if args.json:
        print(json.dumps(s.as_dict()))
    else:
        d = s.as_dict()
        fmt = lambda v: "nan" if v is None else f"{v:.3f}"  # noqa: E731
        print(f"N_A={s.N_A} N_O={s.N_O} N_C={s.N_C}  R={fmt(d['R'])} P={fmt(d['P'])} F={fmt(d['F'])}")
    return 0
