"""``probdet simulate``: render a named scenario into a sequence (or interaction) directory."""

from __future__ import annotations

import argparse
import functools
import math
from pathlib import Path

import cv2
import numpy as np

from probdet.errors import InputError
from probdet.io.atomic import atomic_write_bytes
from probdet.io.marks import mark_image
from probdet.io.outputs import IMAGE, Output, staged_dir, target
from probdet.sim import all_scenarios

NAME = "simulate"
HELP = "render a built-in scenario: frames, odometry and ground truth (or an interaction log)"
MAX_SHEET_FRAMES = 64  # frames a --preview contact sheet can hold
DESCRIPTION = """Render a named, seeded scenario of the built-in suite.

Sequence scenarios write a sequence directory (FORMATS.md probdet-sequence/1: frames,
odometry.csv, groundtruth.csv); interaction scenarios write an interaction directory. The same
name and seed give byte-identical files. 'calibration' renders the paper's floor cross-stripes
(Fig. 3a) and writes image.png, points.csv (X,Y,u,v) and the true camera.yaml.

examples:
  probdet simulate --list
  probdet simulate table2_pass_robot --seed 0 --output runs/sim/table2_s0
  probdet simulate p3 --seed 2 --preview p3.png
  probdet simulate calibration --seed 0 --output runs/sim/calibration
"""

CALIBRATION = "calibration"
INPUTS: tuple[str, ...] = ()
WRITES = (
    "sequence.yaml",
    "odometry.csv",
    "groundtruth.csv",
    "frames/*",
    "scenario.yaml",
    "interaction.yaml",
    "events.csv",
    "people.csv",
    "labels.csv",
    "image.png",
    "points.csv",
    "camera.yaml",
)
OUTPUTS = (Output("output", "dir", "scenario directory", names=WRITES), Output("preview", "file", "PNG image", IMAGE))


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("name", nargs="?", help="scenario name (see --list)")
    p.add_argument("--list", action="store_true", help="list the scenarios and exit")
    p.add_argument("--seed", type=int, default=0, help="random seed (default 0)")
    p.add_argument("--output", type=Path, help="directory to write (a new one, or one probdet simulate wrote)")
    p.add_argument(
        "--force",
        action="store_true",
        help="write into a non-empty directory probdet simulate did not write (its files only)",
    )
    p.add_argument(
        "--preview",
        type=Path,
        metavar="OUT.png",
        help="write a contact sheet of a few frames instead of the whole sequence",
    )
    p.add_argument("--frames", type=int, default=8, help="frames on the contact sheet (default 8)")
    p.add_argument("--scale", type=float, default=1.0, help="scale of the contact sheet's tiles (default 1)")
    p.add_argument(
        "--duration", type=float, metavar="S", help="cut a sequence scenario short: only its first S seconds"
    )


def _describe(fn: object) -> str:
    desc = getattr(fn, "description", None)
    while desc is None and isinstance(fn, functools.partial):
        fn = fn.func
        desc = getattr(fn, "description", None)
    if desc is None:
        doc = (getattr(fn, "__doc__", None) or "").strip().splitlines()
        desc = doc[0] if doc else ""
    return str(desc)


def run(args: argparse.Namespace) -> int:
    scenarios = all_scenarios()
    if args.list:
        width = max(len(n) for n in [*scenarios, CALIBRATION])
        for name, fn in scenarios.items():
            print(f"{name:<{width}}  {_describe(fn)}")
        print(f"{CALIBRATION:<{width}}  floor cross-stripes (paper Fig. 3a) with true cross-point pixels")
        return 0
    if args.name is None:
        raise InputError("give a scenario name, or --list to see them")
    if args.seed < 0:
        raise InputError(f"must be >= 0, got {args.seed}", where="option '--seed'")
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        raise InputError(f"must be a finite time > 0 s, got {args.duration}", where="option '--duration'")
    if args.preview is not None and not 1 <= args.frames <= MAX_SHEET_FRAMES:
        raise InputError(f"must be in 1 .. {MAX_SHEET_FRAMES}, got {args.frames}", where="option '--frames'")
    output, preview = target(args, "output"), target(args, "preview")
    if args.name == CALIBRATION:
        from probdet.sim.calibration import write_calibration_scene

        for given, option in ((args.preview, "--preview"), (args.duration, "--duration")):
            if given is not None:
                raise InputError(f"{CALIBRATION} is one still scene: it takes no {option}", where=f"option '{option}'")

        if args.output is None:
            raise InputError("needs --output DIR", where="option '--output'")
        with staged_dir(output, owner=NAME, force=args.force) as work:
            write_calibration_scene(args.seed, work)
        print(f"wrote {args.output}")
        return 0
    if args.name not in scenarios:
        raise InputError(f"unknown scenario {args.name!r}; known: {', '.join([*scenarios, CALIBRATION])}")
    fn = scenarios[args.name]
    if args.preview is not None:
        build = getattr(fn, "build", None)
        if build is None:
            raise InputError(f"{args.name} is not an image sequence: nothing to preview", where="option '--preview'")
        from probdet.sim.simulation import preview_sheet

        if not 0.1 <= args.scale <= 4.0:  # also nan
            raise InputError(f"must be in [0.1, 4], got {args.scale}", where="option '--scale'")
        sheet = preview_sheet(build(args.seed), n_frames=args.frames, scale=args.scale)
        ok, enc = cv2.imencode(".png", sheet, [cv2.IMWRITE_PNG_COMPRESSION, 9])
        if not ok:
            raise RuntimeError("PNG encoding failed")
        atomic_write_bytes(preview, mark_image(np.asarray(enc).tobytes()))
        print(f"wrote {args.preview}")
        if args.output is None:
            return 0
    if args.output is None:
        raise InputError("needs --output DIR (or --preview OUT.png)", where="option '--output'")
    if args.duration is not None and getattr(fn, "build", None) is None:
        raise InputError(f"{args.name} does not take --duration", where="option '--duration'")
    with staged_dir(output, owner=NAME, force=args.force) as work:
        if args.duration is not None:
            fn(args.seed, work, duration_s=args.duration)
        else:
            fn(args.seed, work)
    print(f"wrote {args.output}")
    return 0
