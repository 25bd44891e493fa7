"""``probdet convert``: a ROS bag or a video plus odometry -> a sequence directory.

Also home of the input options that ``probdet detect`` shares (:func:`add_input_arguments`,
:func:`open_input`), so both commands read bags and videos the same way.
"""

from __future__ import annotations

import argparse
from pathlib import Path

from probdet.errors import InputError
from probdet.floor import FreeSpace
from probdet.io.camera_file import load_camera
from probdet.io.open_input import DEFAULT_FREE_SPACE, DEFAULT_MAX_GAP_S, input_kind, open_source
from probdet.io.outputs import Output, staged_dir, target
from probdet.io.sequence import write_sequence_frames
from probdet.io.sources import FrameSource

NAME = "convert"
INPUTS = ("input", "odometry", "camera")
OUTPUTS = (
    Output(
        "output", "dir", "sequence directory", names=("sequence.yaml", "odometry.csv", "groundtruth.csv", "frames/*")
    ),
)
HELP = "convert a ROS bag or a video plus odometry CSV into a sequence directory"
DESCRIPTION = f"""Convert a recording into a sequence directory (FORMATS.md probdet-sequence/1).

A ROS 1 .bag or a ROS 2 bag (directory with metadata.yaml, .db3 or .mcap storage) is read
without ROS (optional package rosbags: pip install 'probdet[ros]'): images from a
sensor_msgs/Image or sensor_msgs/CompressedImage topic, odometry from a nav_msgs/Odometry
topic. A video is read with OpenCV, with its odometry from a CSV 't,x,y,theta' (t in seconds
from the start of the video, x, y in metres, theta in radians).

Each image's pose is interpolated at its time stamp (linear in x, y; along the shorter arc in
theta); an image without odometry on both sides, or in a gap between odometry samples longer
than --max-odom-gap ({DEFAULT_MAX_GAP_S:g} s), is dropped and counted. Stamps that repeat or go
backwards are refused. The camera model comes from --camera; --free-space gives the floor
rectangle known to be free in the first frame (default x {list(DEFAULT_FREE_SPACE.x)},
y {list(DEFAULT_FREE_SPACE.y)} m). The output directory is written atomically: a refused
input leaves nothing behind. It must be new, or one probdet convert wrote (--force adds the
sequence's files to another non-empty directory, never replacing a file it did not write).

examples:
  probdet convert run.bag --list-topics
  probdet convert run.bag --image-topic /omni/image_raw --odom-topic /odom \\
      --camera models/cameras/default.yaml --output seq
  probdet convert walk.mp4 --odometry walk_odom.csv --camera models/cameras/default.yaml --output seq
  probdet detect seq --method paper --output det.csv
"""


def add_input_arguments(p: argparse.ArgumentParser) -> None:
    """The options that open a bag or a video (shared with ``probdet detect``)."""
    g = p.add_argument_group("bag and video input")
    g.add_argument("--image-topic", metavar="TOPIC", help="bag: sensor_msgs/Image or CompressedImage topic")
    g.add_argument("--odom-topic", metavar="TOPIC", help="bag: nav_msgs/Odometry topic")
    g.add_argument(
        "--odometry", metavar="ODOM.csv", help="video: odometry CSV t,x,y,theta (t in seconds from the video start)"
    )
    g.add_argument("--camera", metavar="CAMERA.yaml", help="camera model file (bag and video)")
    g.add_argument(
        "--free-space",
        type=float,
        nargs=4,
        metavar=("X0", "X1", "Y0", "Y1"),
        help="floor rectangle free in the first frame, robot frame [m] "
        f"(default {DEFAULT_FREE_SPACE.x[0]:g} {DEFAULT_FREE_SPACE.x[1]:g} "
        f"{DEFAULT_FREE_SPACE.y[0]:g} {DEFAULT_FREE_SPACE.y[1]:g})",
    )
    g.add_argument("--fps", type=float, help="frame rate (default: the video's, or the bag's median image interval)")
    g.add_argument(
        "--max-odom-gap",
        type=float,
        default=DEFAULT_MAX_GAP_S,
        metavar="S",
        help=f"drop frames between odometry samples more than S apart (default {DEFAULT_MAX_GAP_S:g})",
    )
    g.add_argument(
        "--time-source",
        choices=["header", "bag"],
        default="header",
        help="bag: stamp messages by header.stamp (default) or by the bag's record time",
    )


def _free_space(values: list[float] | None) -> FreeSpace | None:
    if values is None:
        return None
    x0, x1, y0, y1 = values
    if not all(abs(v) < float("inf") for v in values) or not (x0 < x1 and y0 < y1):
        raise InputError(f"--free-space needs X0 < X1 and Y0 < Y1 (finite metres), got {values}")
    return FreeSpace(x=(x0, x1), y=(y0, y1))


def open_input(args: argparse.Namespace, path: str | Path) -> FrameSource:
    """The frame source of ``path`` with the options of :func:`add_input_arguments`."""
    camera = load_camera(args.camera, allow_unified=True) if args.camera else None
    return open_source(
        path,
        camera=camera,
        image_topic=args.image_topic,
        odom_topic=args.odom_topic,
        odometry=args.odometry,
        free_space=_free_space(args.free_space),
        fps=args.fps,
        max_gap_s=args.max_odom_gap,
        time_source=args.time_source,
    )


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("input", help="ROS bag (.bag file, ROS 2 bag directory) or video file")
    p.add_argument("--output", "-o", metavar="SEQ", help="sequence directory to write")
    p.add_argument("--list-topics", action="store_true", help="bag: list its topics and exit")
    p.add_argument(
        "--force",
        action="store_true",
        help="write into a non-empty directory probdet convert did not write (its files only)",
    )
    add_input_arguments(p)


def run(args: argparse.Namespace) -> int:
    inp = Path(args.input)
    kind = input_kind(inp)
    if args.list_topics:
        if kind != "bag":
            raise InputError("--list-topics applies to ROS bags", source=inp)
        from probdet.io.rosbag import list_topics

        topics = list_topics(inp)
        width = max([len(t.topic) for t in topics] + [5])
        print(f"{'topic':<{width}}  {'messages':>8}  type")
        for t in topics:
            print(f"{t.topic:<{width}}  {t.count:>8}  {t.msgtype}")
        return 0
    if kind == "sequence":
        if not inp.exists():
            raise InputError("input not found", source=inp)
        raise InputError("is not a bag or a video (a sequence directory needs no conversion)", source=inp)
    if not args.output:
        raise InputError("--output SEQ is required")
    source = open_input(args, inp)
    frames = ((t, image, pose) for _, t, image, pose in source.frames())
    with staged_dir(target(args, "output"), owner=NAME, force=args.force) as work:
        try:
            _, n = write_sequence_frames(
                work,
                name=source.name,
                fps=source.fps,
                camera=source.camera,
                free_space=source.free_space,
                frames=frames,
            )
        except InputError as exc:  # a frame the recording gives (its time, size): name the recording
            raise exc.with_source(args.input) from None
    counts = getattr(source, "counts", None)
    summary = counts.summary(args.max_odom_gap) if counts is not None else f"{n} frames"
    print(f"wrote {args.output}: {summary}")
    return 0
