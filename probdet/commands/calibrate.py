"""``probdet calibrate``: fit a camera to floor cross-point correspondences (paper eq. 11 and ours)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from probdet.calibration import METHODS, PARAMETER_NAMES, calibrate
from probdet.errors import InputError
from probdet.io.camera_file import load_camera, save_camera, wide_mirror_note
from probdet.io.marks import yaml_mark
from probdet.io.outputs import Output, marked_yaml, target
from probdet.io.tables import Column, read_csv_table

NAME = "calibrate"
HELP = "calibrate a camera from floor cross-points (Nelder-Mead on eq. 11, or GTSAM LM)"
DESCRIPTION = """Fit a camera to floor cross-point correspondences.

POINTS.csv has the header X,Y,u,v: each cross-point's position on the floor in the robot
frame (X forward, Y left) [m] and its pixel (u column, v row) in the camera image. The fit
changes the parameters floor points determine, beta = b/c, h = c - Z, f, cx and cy; c stays
at the initial camera's (data-sheet) value, as do the annulus, mount and image size.

  --method nelder-mead   the paper's: downhill simplex on F_v, eq. 11 (sum of absolute errors)
  --method gtsam         ours: Levenberg-Marquardt on squared errors, marginal covariances

Floor points barely separate beta from h and f (docs/camera.md, "Identifiability"): when b
and c come from the mirror's data sheet, hold beta there with --fix beta, or give its
tolerance with --beta-sigma (gtsam).

It prints the RMS reprojection error over the 2n pixel coordinates and each parameter with
its standard deviation; --output writes the fitted camera file.

example:
  probdet calibrate models/calibration/sample_points.csv --initial models/cameras/default.yaml \\
      --method gtsam --fix beta --output calibrated.yaml
"""

INPUTS = ("points", "initial")
OUTPUTS = (Output("output", "file", "camera file", marked_yaml("probdet-camera/")),)
POINT_COLUMNS = (Column("X"), Column("Y"), Column("u"), Column("v"))
_POORLY_DETERMINED = 0.05  # relative std of beta above which the command suggests --fix beta


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("points", metavar="POINTS.csv", help="correspondences, header X,Y,u,v")
    p.add_argument(
        "--initial",
        required=True,
        metavar="CAMERA.yaml",
        help="starting camera file; its c, annulus, mount and image size are kept",
    )
    p.add_argument("--method", choices=METHODS, default="gtsam", help="estimator (default: %(default)s)")
    p.add_argument(
        "--fix",
        nargs="+",
        choices=PARAMETER_NAMES,
        default=[],
        metavar="NAME",
        help=f"hold parameters at the initial camera's values ({', '.join(PARAMETER_NAMES)})",
    )
    p.add_argument(
        "--beta-sigma",
        type=float,
        default=None,
        metavar="S",
        help="gtsam: prior standard deviation of beta = b/c around the initial camera's",
    )
    p.add_argument(
        "--pixel-sigma",
        type=float,
        default=None,
        metavar="PX",
        help="known per-axis pixel noise for the covariance (default: from the residuals)",
    )
    p.add_argument("--output", metavar="CAMERA.yaml", help="write the fitted camera file here")


def run(args: argparse.Namespace) -> int:
    initial = load_camera(args.initial)
    cols = read_csv_table(args.points, POINT_COLUMNS)
    pts = np.column_stack([cols["X"], cols["Y"]])
    uv = np.column_stack([cols["u"], cols["v"]])
    width, height = initial.width or np.inf, initial.height or np.inf  # pixel centres 0 .. W-1 (FORMATS.md)
    outside = ~((uv[:, 0] >= -0.5) & (uv[:, 0] <= width - 0.5) & (uv[:, 1] >= -0.5) & (uv[:, 1] <= height - 0.5))
    if outside.any():  # also a NaN pixel
        i = int(np.flatnonzero(outside)[0])
        raise InputError(
            f"pixel ({uv[i, 0]:g}, {uv[i, 1]:g}) is outside the image of {args.initial} "
            f"({initial.width}x{initial.height} px)",
            source=args.points,
            where=f"row {i + 2}",
        )
    try:
        result = calibrate(
            pts,
            uv,
            initial,
            method=args.method,
            pixel_sigma=args.pixel_sigma,
            fixed=tuple(args.fix),
            beta_sigma=args.beta_sigma,
        )
    except InputError as exc:
        raise exc.with_source(args.points) from None
    print(f"calibrated {args.points} from {args.initial}")
    print(result.summary())
    if "beta" not in result.fixed and args.beta_sigma is None:
        rel = result.std.beta / result.params.beta
        if rel > _POORLY_DETERMINED:
            print(
                f"note: beta = b/c is poorly determined by these points (+-{100 * rel:.0f}%); the "
                "floor mapping is still fitted, but if b and c come from the data sheet, "
                "--fix beta (or --beta-sigma) gives well-determined h and f",
                file=sys.stderr,
            )
    if args.output:
        if (note := wide_mirror_note(result.camera)) is not None:
            print(note, file=sys.stderr)
        save_camera(
            result.camera,
            target(args, "output"),
            comment=yaml_mark(NAME) + f"\ncalibrated by probdet calibrate --method {result.method} from "
            f"{Path(args.points).name}: {result.n_points} points, RMS "
            f"{result.rms_px:.3f} px, condition number of J^T J {result.condition:.3g}",
        )
        print(f"wrote {args.output}")
    return 0
