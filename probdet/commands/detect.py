"""``probdet detect``: run a moving-people detector on a sequence directory, a ROS bag or a video."""

from __future__ import annotations

import argparse
import sys
from contextlib import ExitStack

import cv2

from probdet.commands.convert import add_input_arguments, open_input
from probdet.detectors.base import detector_names
from probdet.detectors.run_on_source import run_sequence
from probdet.errors import InputError
from probdet.io import interrupt
from probdet.io.atomic import atomic_write_bytes
from probdet.io.detections import DETECTION_HEADER, detection_rows, write_detections
from probdet.io.outputs import Output, csv_header, staged_dir, target
from probdet.io.yamlio import load_yaml
from probdet.overlay import draw_overlay

NAME = "detect"
HELP = "detect moving people in a sequence directory, write detections.csv"
DESCRIPTION = """Run a moving-people detector frame by frame on a sequence directory (FORMATS.md
probdet-sequence/1) and write detections.csv (frame,t,bearing_deg,range_m,x,y,score).

Methods: paper (classification equation with the dynamic threshold, Sections 3.1-3.2),
simple (constant threshold, Table 2), previous (panorama + background motion, ref. [26]),
probabilistic (Kalman point tracks with mirror-Jacobian noise and a Mahalanobis gate).

--config takes a YAML mapping of parameter overrides, either for the chosen method directly
or with one section per method name (and nothing else), e.g.  paper: {epsilon_m: 0.15, dt_s: 0.25};
an optional 'format: probdet-detector/1' is checked.

A ROS bag or a video is read directly, frame by frame, with the input options of
'probdet convert' (see its help): odometry is interpolated to each image's time stamp and
frames without odometry on both sides are dropped.

examples:
  probdet simulate table2_pass_robot --seed 0 --output seq
  probdet detect seq --method paper --output det.csv --overlay overlay/
  probdet evaluate seq det.csv
  probdet detect run.bag --image-topic /omni/image_raw --odom-topic /odom \
      --camera models/cameras/default.yaml --output det.csv
"""

INPUTS = ("sequence", "config", "camera", "odometry")
OUTPUTS = (
    Output("output", "file", "detections CSV", csv_header(*DETECTION_HEADER)),
    Output("overlay", "dir", "overlay directory", names=("[0-9]*.png", "overlay.mp4")),
)


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("sequence", help="sequence directory, ROS bag or video")
    p.add_argument("--method", default="paper", help=f"detector: {', '.join(detector_names())} (default: paper)")
    p.add_argument("--output", "-o", required=True, help="detections.csv to write")
    p.add_argument("--config", help="YAML file of parameter overrides")
    p.add_argument("--overlay", metavar="DIR", help="write Fig. 7-style overlay frames to DIR")
    p.add_argument("--mp4", action="store_true", help="with --overlay, also write DIR/overlay.mp4")
    p.add_argument(
        "--force",
        action="store_true",
        help="write the overlay into a non-empty DIR probdet detect did not write (its files only)",
    )
    p.add_argument(
        "--progress",
        choices=["auto", "on", "off"],
        default="auto",
        help="progress bar on stderr (auto: when stderr is a terminal)",
    )
    add_input_arguments(p)


def run(args: argparse.Namespace) -> int:
    if args.mp4 and args.overlay is None:
        raise InputError("writes the overlay's video: give --overlay DIR too", where="option '--mp4'")
    output, overlay = target(args, "output"), target(args, "overlay")
    seq = open_input(args, args.sequence)
    config = load_yaml(args.config) if args.config else {}
    # overlays are built in a staging folder beside DIR and committed into DIR only when the whole
    # input was read (probdet.io.outputs); the mp4 is encoded frame by frame (constant memory).
    # The CSV is written after the overlay is committed, with Ctrl-C held back over both: a refused
    # or interrupted commit leaves the previous CSV and overlay.
    video: list[cv2.VideoWriter] = []
    show = args.progress == "on" or (args.progress == "auto" and sys.stderr.isatty())
    with ExitStack() as stack:
        staging = None
        if overlay is not None:
            staging = stack.enter_context(staged_dir(overlay, owner=NAME, force=args.force))
            staging.mkdir()
        stack.callback(lambda: [vw.release() for vw in video])

        def on_frame(frame, dets, det):
            interrupt.check()  # a Ctrl-C swallowed by a compiled kernel's callback stops here
            if staging is None:
                return
            last = getattr(det, "last", None)
            img = draw_overlay(
                frame.image,
                seq.camera,
                pixels_uv=getattr(last, "pixels_uv", None),
                label=getattr(last, "label", None),
                detections=dets,
            )
            ok, enc = cv2.imencode(".png", img)
            atomic_write_bytes(staging / f"{frame.index:06d}.png", enc.tobytes())
            if args.mp4:
                if not video:
                    h, w = img.shape[:2]
                    video.append(
                        cv2.VideoWriter(str(staging / "overlay.mp4"), cv2.VideoWriter_fourcc(*"mp4v"), seq.fps, (w, h))
                    )
                    if not video[0].isOpened():  # no mp4v encoder in this OpenCV build
                        raise InputError("this OpenCV cannot write mp4v video; leave out --mp4", where="option '--mp4'")
                video[0].write(img)

        results = run_sequence(seq, args.method, config, on_frame=on_frame, progress=show, config_source=args.config)
        for vw in video:
            vw.release()
        rows = [r for frame, t, dets in results for r in detection_rows(frame, t, dets)]
        interrupt.check()
        with interrupt.deferred():
            stack.close()  # commits the overlay (or raises, and the CSV is not touched)
            write_detections(output, rows)
    n_det = len(rows)
    counts = getattr(seq, "counts", None)
    dropped = f" ({counts.dropped} dropped without odometry)" if counts is not None else ""
    print(f"{args.method}: {len(results)} frames{dropped}, {n_det} detections -> {args.output}")
    return 0
