"""``probdet camera``: a camera file's derived constants and its floor resolution table."""

from __future__ import annotations

import argparse

import numpy as np

from probdet.errors import InputError
from probdet.io.camera_file import load_camera, save_camera, save_unified
from probdet.io.marks import yaml_mark
from probdet.io.outputs import Output, marked_yaml, target

NAME = "camera"
HELP = "show a camera model: derived constants, floor ring, resolution against range"
DESCRIPTION = """Show a camera model file (FORMATS.md probdet-camera/1).

Prints beta = b/c, the focus height h = c - Z, the equivalent unified-model xi and gamma,
the floor ring the usable annulus sees, and a table of radial and tangential floor
resolution (metres per pixel) against range: the paper's Section 4.3.2 problem, quantified.

CAMERA may also be a unified-model file (probdet-unified/1). --export-unified writes the
camera as one, for OpenCV omnidir, GTSAM Cal3Unified or Kalibr (xi, fx = fy = gamma, cx, cy,
plus the c, Z and annulus needed to come back); --output writes it as a probdet camera file,
so the two commands convert in either direction (docs/camera.md).

examples:
  probdet camera models/cameras/default.yaml --ranges 0.5 1 2 3 4
  probdet camera models/cameras/default.yaml --export-unified default_unified.yaml
  probdet camera default_unified.yaml --output default_again.yaml
"""

INPUTS = ("camera",)
OUTPUTS = (
    Output("export_unified", "file", "unified-model file", marked_yaml("probdet-unified/")),
    Output("output", "file", "camera file", marked_yaml("probdet-camera/")),
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("camera", help="camera file (YAML)")
    p.add_argument(
        "--ranges",
        type=float,
        nargs="+",
        metavar="M",
        default=[0.3, 0.5, 1.0, 1.5, 2.0, 3.0, 4.0, 4.5],
        help="floor ranges [m] for the resolution table",
    )
    p.add_argument("--markdown", action="store_true", help="print the table as Markdown")
    p.add_argument(
        "--export-unified", metavar="OUT.yaml", help="write the camera as a unified-model file (probdet-unified/1)"
    )
    p.add_argument(
        "--output", metavar="CAMERA.yaml", help="write the camera as a probdet camera file (probdet-camera/1)"
    )


def run(args: argparse.Namespace) -> int:
    R = np.asarray(args.ranges, dtype=float)
    if not np.all(np.isfinite(R) & (R > 0)):
        bad = R[~(np.isfinite(R) & (R > 0))][0]
        raise InputError(f"floor ranges must be finite and > 0 m, got {bad:g}", where="option '--ranges'")
    cam = load_camera(args.camera, allow_unified=True)
    uc = cam.unified()
    lo, hi = cam.floor_ring_m()
    print(f"camera {args.camera}")
    print(f"  beta = b/c = {cam.beta:.6f}   h = c - Z = {cam.h:.4f} m   f = {cam.f:.2f} px")
    print(f"  unified model: xi = {uc.xi:.6f}   gamma = {uc.gamma:.3f} px   centre ({uc.cx}, {uc.cy})")
    print(f"  annulus {cam.r_min_px:g}-{cam.r_max_px:g} px sees the floor from {lo:.3f} to {hi:.3f} m", end="")
    if cam.floor_r_max_px < cam.r_max_px:  # a wide mirror: beyond the horizon it sees walls and ceiling
        print(f" (to {cam.floor_r_max_px:.1f} px; the horizon is at {cam.horizon_px:.1f} px)", end="")
    print()
    radial, tangential = cam.metres_per_pixel(R)
    r_px = cam.radius_px(R)
    sep = "|" if args.markdown else " "
    head = ["range_m", "radius_px", "radial_m_per_px", "tangential_m_per_px", "radial_err_3px_m"]
    if args.markdown:
        print("| " + " | ".join(head) + " |")
        print("|" + "---|" * len(head))
    else:
        print("  " + "  ".join(f"{h:>19}" for h in head))
    for Ri, ri, a, b in zip(R, r_px, radial, tangential, strict=True):
        cells = [f"{Ri:.2f}", f"{ri:.1f}", f"{a:.4f}", f"{b:.4f}", f"{3 * a:.3f}"]
        if args.markdown:
            print(f"{sep} " + f" {sep} ".join(cells) + f" {sep}")
        else:
            print("  " + "  ".join(f"{c:>19}" for c in cells))
    if args.export_unified:
        save_unified(cam, target(args, "export_unified"), comment=yaml_mark(NAME))
        print(f"wrote {args.export_unified} (unified model)")
    if args.output:
        save_camera(cam, target(args, "output"), comment=yaml_mark(NAME))
        print(f"wrote {args.output} (probdet camera)")
    return 0
