"""``probdet birdseye``: the floor seen from above (paper Fig. 3b), to check a calibration."""

from __future__ import annotations

import argparse

import cv2
import numpy as np

from probdet.birdseye import birdseye_map, render_birdseye
from probdet.errors import InputError
from probdet.io.atomic import atomic_write_bytes
from probdet.io.camera_file import check_annulus_in_image, load_camera
from probdet.io.images import read_image, write_image
from probdet.io.marks import mark_image
from probdet.io.outputs import IMAGE, Output, target

NAME = "birdseye"
HELP = "render the bird's-eye view of the floor from a camera image (paper Fig. 3b)"
DESCRIPTION = """Render the bird's-eye view of the floor from an omnidirectional image.

Each output pixel shows the floor point (X, Y) = mount + (column - centre, row - centre) * SCALE
in the robot frame, looked up in the image through the camera model (eq. 10) by a
precomputed remap. The output keeps the camera picture's orientation (forward to the right,
left down) with the mirror axis at the centre; outside the usable annulus it is black.
With a good calibration, straight lines on the floor come out straight.

example:
  probdet birdseye models/calibration/sample_grid.png --camera models/cameras/default.yaml \\
      --scale 0.05 --output birdseye.png
"""

INPUTS = ("image", "camera")
OUTPUTS = (Output("output", "file", "image", IMAGE),)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("image", metavar="IMAGE", help="omnidirectional camera image (PNG, JPEG, ...)")
    p.add_argument("--camera", required=True, metavar="CAMERA.yaml", help="camera model file")
    p.add_argument(
        "--scale", type=float, default=0.05, metavar="M", help="floor metres per output pixel (default: %(default)s)"
    )
    p.add_argument(
        "--range",
        type=float,
        default=None,
        metavar="M",
        dest="range_m",
        help="half-width of the floor square shown [m] (default: the floor ring's edge)",
    )
    p.add_argument("--output", required=True, metavar="OUT.png", help="output image file")


def run(args: argparse.Namespace) -> int:
    camera = load_camera(args.camera)
    image = read_image(args.image, mode="unchanged")
    if image.dtype not in (np.uint8, np.uint16):  # a float or signed image: no pixel scale to keep
        raise InputError(f"{image.dtype} pixels: the image must be 8- or 16-bit unsigned", source=args.image)
    h, w = image.shape[:2]
    if camera.width is not None and camera.height is not None and (w, h) != (camera.width, camera.height):
        raise InputError(
            f"image is {w}x{h} but the camera {args.camera} is {camera.width}x{camera.height}", source=args.image
        )
    check_annulus_in_image(camera, w, h, source=args.camera, image=str(args.image))
    bmap = birdseye_map(camera, scale_m=args.scale, range_m=args.range_m)
    out = target(args, "output")
    picture = render_birdseye(image, bmap)
    if out.suffix.lower() in (".png", ".jpg", ".jpeg"):  # formats that carry probdet's mark
        ok, enc = cv2.imencode(out.suffix.lower(), picture)
        if not ok:
            raise InputError("image encoding failed", source=args.output)
        atomic_write_bytes(out, mark_image(enc.tobytes()))
    else:
        write_image(out, picture)
    H, W = bmap.shape
    print(
        f"wrote {args.output}: {W}x{H} px, {bmap.scale_m:g} m/px, floor "
        f"[-{bmap.range_m:.2f}, {bmap.range_m:.2f}] m around the mirror axis"
    )
    return 0
