"""Open any input as a frame source: a sequence directory, a ROS bag or a video, told apart by its path."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import numpy as np

from probdet.camera import HyperbolicMirror
from probdet.errors import InputError
from probdet.floor import FreeSpace
from probdet.io.rosbag import BagSource
from probdet.io.sequence import read_sequence
from probdet.io.sources import FrameSource
from probdet.io.video import VideoSource

__all__ = [
    "open_source",
    "input_kind",
    "InputKind",
    "DEFAULT_FREE_SPACE",
    "DEFAULT_MAX_GAP_S",
    "VIDEO_SUFFIXES",
    "BAG_SUFFIXES",
]

DEFAULT_FREE_SPACE = FreeSpace(x=(-0.5, 0.5), y=(-1.0, 1.0))
DEFAULT_MAX_GAP_S = 0.5
VIDEO_SUFFIXES = (".mp4", ".avi", ".mkv", ".mov", ".m4v", ".webm", ".mpg", ".mpeg", ".ogv", ".wmv")
BAG_SUFFIXES = (".bag", ".db3", ".mcap")

InputKind = Literal["sequence", "bag", "video"]


def input_kind(path: str | Path) -> InputKind:
    """What ``path`` holds: a ``"sequence"`` directory, a ROS ``"bag"`` or a ``"video"``.

    A directory with ``metadata.yaml`` (and no ``sequence.yaml``) is a ROS 2 bag; ``.bag``,
    ``.db3`` and ``.mcap`` files are bags; the suffixes of :data:`VIDEO_SUFFIXES` are videos;
    anything else is taken for a sequence directory (whose reader then names what is missing).

    Examples
    --------
    >>> input_kind("run.bag"), input_kind("walk.mp4"), input_kind("runs/seq0")
    ('bag', 'video', 'sequence')
    """
    p = Path(path)
    if p.is_dir():
        if not (p / "sequence.yaml").exists() and (p / "metadata.yaml").exists():
            return "bag"
        return "sequence"
    suffix = p.suffix.lower()
    if suffix in BAG_SUFFIXES:
        return "bag"
    if suffix in VIDEO_SUFFIXES:
        return "video"
    if p.is_file():
        raise InputError(
            f"unknown input file type {p.suffix!r}: expected a sequence directory, a "
            f"ROS bag ({', '.join(BAG_SUFFIXES)} or a ROS 2 bag directory) or a video "
            f"({', '.join(VIDEO_SUFFIXES)})",
            source=p,
        )
    return "sequence"


def open_source(
    path: str | Path,
    *,
    camera: HyperbolicMirror | None = None,
    image_topic: str | None = None,
    odom_topic: str | None = None,
    odometry: str | Path | None = None,
    free_space: FreeSpace | None = None,
    fps: float | None = None,
    max_gap_s: float = DEFAULT_MAX_GAP_S,
    time_source: Literal["header", "bag"] = "header",
) -> FrameSource:
    """Open a sequence directory, a ROS bag or a video as a :class:`FrameSource`.

    Parameters
    ----------
    path : str or Path
        See :func:`input_kind`.
    camera : HyperbolicMirror, optional
        Required for bags and videos (a sequence names its own camera).
    image_topic, odom_topic : str, optional
        Bags only: ``sensor_msgs/Image`` or ``sensor_msgs/CompressedImage``, and
        ``nav_msgs/Odometry``.
    odometry : str or Path, optional
        Videos only: the odometry CSV (``t,x,y,theta``, t in seconds from the video start).
    free_space : FreeSpace, optional
        Bags and videos; default :data:`DEFAULT_FREE_SPACE`.
    fps : float, optional
        Bags and videos: nominal frame rate; a video's frame times are ``i / fps``. Default: the
        container's rate (video) or the median image interval of the first 100 images (bag).
    max_gap_s : float
        Bags and videos: frames between odometry samples farther apart than this are dropped.
    time_source : {"header", "bag"}
        Bags only: stamp messages by their ``header.stamp`` or by the bag's record time.

    Raises
    ------
    InputError
        Unreadable input, or options that do not apply to its kind.
    """
    kind = input_kind(path)
    given = {
        "--image-topic": image_topic,
        "--odom-topic": odom_topic,
        "--odometry": odometry,
        "--camera": camera,
        "--free-space": free_space,
        "--fps": fps,
    }
    allowed = {
        "sequence": set(),
        "bag": {"--image-topic", "--odom-topic", "--camera", "--free-space", "--fps"},
        "video": {"--odometry", "--camera", "--free-space", "--fps"},
    }[kind]
    extra = [k for k, v in given.items() if v is not None and k not in allowed]
    if extra:
        what = {"sequence": "a sequence directory", "bag": "a ROS bag", "video": "a video"}[kind]
        raise InputError(f"{', '.join(extra)}: not an option for {what}", source=path)
    if kind == "sequence":
        return read_sequence(path)
    if camera is None:
        raise InputError(f"a {kind} needs a camera model: give --camera CAMERA.yaml", source=path)
    if fps is not None and not (np.isfinite(fps) and fps > 0):
        raise InputError(f"--fps must be a positive number, got {fps}")
    if not max_gap_s > 0:
        raise InputError(f"--max-odom-gap must be > 0 s, got {max_gap_s}")
    space = free_space if free_space is not None else DEFAULT_FREE_SPACE
    if kind == "bag":
        missing = [k for k, v in (("--image-topic", image_topic), ("--odom-topic", odom_topic)) if v is None]
        if missing:
            raise InputError(
                f"a bag needs {' and '.join(missing)} (list them with 'probdet convert BAG --list-topics')", source=path
            )
        return BagSource(
            path,
            image_topic=str(image_topic),
            odom_topic=str(odom_topic),
            camera=camera,
            free_space=space,
            fps=fps,
            max_gap_s=max_gap_s,
            time_source=time_source,
        )
    if odometry is None:
        raise InputError("a video needs --odometry ODOM.csv (t,x,y,theta)", source=path)
    return VideoSource(path, odometry=odometry, camera=camera, free_space=space, fps=fps, max_gap_s=max_gap_s)
