"""``probdet calibrate-board``: checkerboard calibration of a central catadioptric camera."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from probdet.calibration.board import BoardCalibration, BoardModel, BoardOptions, BoardView, calibrate_board
from probdet.calibration.board_camera import mirror_from_board
from probdet.calibration.corners import BoardPattern, detect_corners
from probdet.errors import InputError
from probdet.io.board_points import read_board_points, save_board_unified, write_board_csv
from probdet.io.camera_file import check_annulus_in_image, load_camera, save_camera, wide_mirror_note
from probdet.io.images import read_image
from probdet.io.marks import yaml_mark
from probdet.io.outputs import Output, csv_header, marked_yaml, target

NAME = "calibrate-board"
HELP = "calibrate an omnidirectional camera (unified model) from checkerboard images or corners"
DESCRIPTION = """Calibrate a central catadioptric camera from views of a checkerboard.

The board's inner corners are found with OpenCV in each image (COLSxROWS inner corners, as
OpenCV counts them), or read with --points from correspondences already measured: a CSV (one row
per corner: image, u, v, X_board, Y_board; the layout of Mei's toolbox exports) or an OpenCV
FileStorage XML/YAML with imagePoints and objectPoints (OpenCV omnidir's layout). The unified
model (xi, gamma_x, gamma_y, cx, cy, optional distortion) and every view's pose are fitted
jointly in GTSAM (Levenberg-Marquardt); views whose corners were not found, whose initialisation
fails, or whose RMS is far above the others' are rejected with the reason, and the rest refitted.

It prints the RMS reprojection error per point (OpenCV omnidir's convention), each view's RMS,
each parameter with its standard deviation, and the rejected views. --output writes the
intrinsics as a unified-model file (probdet-unified/1). With --floor-height (mirror focus above
the floor) and the mirror's c (--mirror-c, or --mirror with a probdet camera file whose c,
annulus, mount and pixel noise are kept), --camera-output writes the probdet camera file the
detectors use; the mirror has one focal length and no distortion, so a richer fit is fitted again
in that model first (its RMS is printed).

examples:
  probdet calibrate-board imgMei_*.jpg --pattern 8x6 --square 0.042 --parabolic \\
      --distortion radial --output mei_unified.yaml
  probdet calibrate-board --points VMRImagePts_corners.csv --square 0.03 --output vmr_unified.yaml \\
      --floor-height 0.8 --mirror-c 0.0365 --annulus 60 250 --camera-output vmr_camera.yaml
"""

_DEFAULTS = BoardOptions()
INPUTS = ("images", "points", "mirror")
OUTPUTS = (
    Output("output", "file", "unified-model file", marked_yaml("probdet-unified/")),
    Output("save_points", "file", "corner CSV", csv_header("image", "corner", "u", "v", "X", "Y", "Z")),
    Output("camera_output", "file", "camera file", marked_yaml("probdet-camera/")),
)


def _size(text: str) -> tuple[int, int]:
    parts = text.lower().split("x")
    if len(parts) != 2 or not all(p.isdigit() and int(p) > 0 for p in parts):
        raise argparse.ArgumentTypeError(f"expected WIDTHxHEIGHT, e.g. 1280x960, got {text!r}")
    return int(parts[0]), int(parts[1])


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("images", nargs="*", metavar="IMAGE", help="board images (any format OpenCV reads)")
    p.add_argument("--pattern", metavar="COLSxROWS", help="inner corners of the board, e.g. 8x6")
    p.add_argument(
        "--square",
        type=float,
        metavar="METRES",
        help="side of a board square [m] (with --points: rescales the file's grid)",
    )
    p.add_argument("--points", metavar="FILE", help="read corners from a CSV or OpenCV FileStorage file")
    p.add_argument(
        "--image-size",
        type=_size,
        metavar="WxH",
        help="image size for --points files that do not state it (principal point guess)",
    )
    p.add_argument("--parabolic", action="store_true", help="hold xi = 1 (a parabolic mirror)")
    p.add_argument(
        "--distortion",
        choices=("none", "radial", "full"),
        default="none",
        help="lens distortion terms: none, radial (k1, k2), full (k1, k2, p1, p2)",
    )
    p.add_argument(
        "--focal",
        choices=("separate", "single"),
        default="separate",
        help="fit gamma_x and gamma_y, or one gamma (default: %(default)s)",
    )
    p.add_argument(
        "--reject-factor",
        type=float,
        default=_DEFAULTS.reject_factor,
        metavar="F",
        help="reject a view whose RMS exceeds F x the median view's (default: %(default)s)",
    )
    p.add_argument(
        "--reject-min-px",
        type=float,
        default=_DEFAULTS.reject_min_px,
        metavar="PX",
        help="... and PX pixels (default: %(default)s)",
    )
    p.add_argument(
        "--output", required=True, metavar="UNIFIED.yaml", help="write the intrinsics here (probdet-unified/1)"
    )
    p.add_argument(
        "--save-points",
        metavar="POINTS.csv",
        help="write the corners used, found in IMAGES or read with --points (a FileStorage file as CSV), for --points",
    )
    p.add_argument(
        "--floor-height",
        type=float,
        metavar="METRES",
        help="height of the mirror focus above the floor [m], for --camera-output",
    )
    p.add_argument("--mirror-c", type=float, metavar="METRES", help="the mirror's constant c [m]")
    p.add_argument(
        "--mirror", metavar="CAMERA.yaml", help="probdet camera file giving c, the annulus, mount and pixel noise"
    )
    p.add_argument(
        "--annulus",
        type=float,
        nargs=2,
        metavar=("R_MIN", "R_MAX"),
        help="usable image annulus [px] (default with --mirror: the file's)",
    )
    p.add_argument(
        "--camera-output",
        metavar="CAMERA.yaml",
        help="write the probdet camera file (probdet-camera/1) the detectors use",
    )


def _views_from_images(args: argparse.Namespace) -> tuple[list[BoardView], list[tuple[str, str]], tuple[int, int]]:
    if not args.pattern or args.square is None:
        raise InputError("calibrating from images needs --pattern COLSxROWS and --square METRES")
    pattern = BoardPattern.parse(args.pattern, args.square)
    views, failed, size = [], [], None
    for path in args.images:  # loop over images
        gray = read_image(path, mode="gray")
        hw = (gray.shape[1], gray.shape[0])
        if size is None:
            size = hw
        elif hw != size:
            raise InputError(
                f"image is {hw[0]}x{hw[1]}, the first was {size[0]}x{size[1]}: one camera, one size", source=path
            )
        res = detect_corners(gray, pattern, name=Path(path).name)
        if res.view is None:
            failed.append((res.name, res.reason))
        else:
            views.append(res.view)
    assert size is not None
    return views, failed, size


def run(args: argparse.Namespace) -> int:
    if bool(args.points) == bool(args.images):
        raise InputError("give either board IMAGES or --points FILE")
    _check_camera_options(args)
    options = BoardOptions(reject_factor=args.reject_factor, reject_min_px=args.reject_min_px)
    model = BoardModel(xi=1.0 if args.parabolic else None, focal=args.focal, distortion=args.distortion)
    if args.points:
        pts = read_board_points(args.points, square_m=args.square)
        views, failed = list(pts.views), []
        size = args.image_size or pts.image_size
        unit = "m" if args.square is not None else "the file's unit"
        print(f"read {len(views)} views from {args.points} (board coordinates in {unit})")
    else:
        views, failed, size = _views_from_images(args)
        print(f"found the board in {len(views)} of {len(args.images)} images")
        for name, why in failed:
            print(f"  {name}: {why}")
    try:
        result = calibrate_board(views, model=model, options=options, image_size=size)
    except InputError as exc:
        raise exc.with_source(args.points) if args.points else exc from None
    if args.save_points:  # only once the views calibrate
        write_board_csv(target(args, "save_points"), views)
        print(f"wrote {args.save_points} ({len(views)} views)")
    print(result.summary())
    camera, fit = _camera(args, result, views, options, size)
    note = f"{len(failed)} image(s) without a board" if failed else None
    # the floor fields belong to the intrinsics they were built from: the pure-mirror fit
    mark = yaml_mark(NAME) + (f": {note}" if note else "")  # one line: the writer prefixes it with "# "
    save_board_unified(
        result, target(args, "output"), image_size=size, comment=mark, floor=camera if fit is result else None
    )
    print(f"wrote {args.output} (probdet-unified/1)")
    if camera is not None:
        if (note := wide_mirror_note(camera)) is not None:
            print(note, file=sys.stderr)
        if fit is not result:
            print(f"camera file: refitted with one focal length and no distortion: RMS {fit.rms_px:.4f} px")
        save_camera(
            camera,
            target(args, "camera_output"),
            comment=yaml_mark(
                NAME,
                f"{len(fit.views)} views, RMS {fit.rms_px:.3f} px per point, "
                f"condition number of J^T J {fit.condition:.3g}, mirror focus "
                f"{args.floor_height} m above the floor",
            ),
        )
        print(f"wrote {args.camera_output} (probdet-camera/1)")
    return 0


def _check_camera_options(args: argparse.Namespace) -> None:
    """Refuse, before any work, camera-file options without --camera-output and --camera-output without them."""
    if args.floor_height is not None and not 0.0 < args.floor_height <= 10.0:  # also refuses nan
        raise InputError(f"must be in (0, 10] m, got {args.floor_height}", where="option '--floor-height'")
    if args.mirror_c is not None and not 0.0 < args.mirror_c <= 1.0:  # also refuses nan
        raise InputError(
            f"the mirror's c (half the distance between its foci) must be in (0, 1] m, got {args.mirror_c}",
            where="option '--mirror-c'",
        )
    if args.floor_height is not None and (args.mirror_c is not None or args.mirror is not None):
        c, name = (args.mirror_c, "--mirror-c") if args.mirror_c is not None else (_mirror_c(args.mirror), "--mirror")
        if not args.floor_height > 2.0 * c:
            raise InputError(
                f"the camera's pinhole, 2 c = {2.0 * c:g} m below the mirror's focus, would be at or under the "
                f"floor (--floor-height {args.floor_height:g} m): one of the two is wrong",
                where=f"option '{name}'",
            )
    given = {"--floor-height": args.floor_height, "--mirror-c": args.mirror_c, "--mirror": args.mirror,
             "--annulus": args.annulus}  # fmt: skip
    unused = [o for o, v in given.items() if v is not None]
    if unused and not args.camera_output:
        raise InputError("builds the camera file: give --camera-output too", where=f"option '{unused[0]}'")
    if not args.camera_output:
        return
    if args.floor_height is None or (args.mirror_c is None and args.mirror is None):
        raise InputError("--camera-output needs --floor-height and the mirror's c (--mirror-c or --mirror)")
    if args.annulus is None and args.mirror is None:
        raise InputError("--camera-output needs the usable annulus: --annulus R_MIN R_MAX [px] (or --mirror)")


def _mirror_c(path: str) -> float:
    """The mirror's c [m] of the probdet camera file ``path`` (``--mirror``)."""
    return float(load_camera(path, allow_unified=True).c)


def _camera(
    args: argparse.Namespace,
    result: BoardCalibration,
    views: list[BoardView],
    options: BoardOptions,
    size: tuple[int, int] | None,
):
    if not args.camera_output:
        return None, result
    kwargs = {}
    annulus = args.annulus
    c = args.mirror_c
    if args.mirror:
        ref = load_camera(args.mirror, allow_unified=True)
        c = ref.c if c is None else c
        annulus = annulus or (ref.r_min_px, ref.r_max_px)
        kwargs = {"mount_x": ref.mount_x, "mount_y": ref.mount_y, "pixel_sigma": ref.pixel_sigma}
    camera, fit = mirror_from_board(
        result,
        views,
        c=c,
        floor_height_m=args.floor_height,
        r_min_px=annulus[0],
        r_max_px=annulus[1],
        options=options,
        image_size=size,
        **kwargs,
    )
    try:  # the camera file must read back: refuse before writing anything
        if size is not None:
            check_annulus_in_image(camera, *size)
    except InputError as exc:
        raise InputError(f"the fitted camera: {exc.problem}", where="--annulus") from None
    return camera, fit
