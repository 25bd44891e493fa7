"""A video file plus an odometry CSV as a frame source.

The video is decoded by OpenCV (``cv2.VideoCapture``, any container and codec its FFmpeg back end
reads). Frame ``i`` is taken at ``t = i / fps`` seconds from the start of the video, with ``fps``
the container's frame rate unless given: a constant frame rate is assumed. Frame times keep the
video's clock (a frame dropped at the start does not shift them); frame numbers count the kept
frames from 0.

The odometry CSV has a header and one row per odometry sample, in strictly increasing time::

    t,x,y,theta
    0.000,0.0,0.0,0.0
    0.100,0.05,0.0,0.001

``t`` [s] on the video's clock (0 = the first frame), ``x``, ``y`` [m] and ``theta`` [rad] the
robot's pose in its odometry frame. Samples need not be one per frame: each frame's pose is
interpolated at its time (:func:`probdet.io.sources.interpolate_poses`), and a frame without a
sample on both sides, or inside a gap longer than ``max_gap_s``, is dropped and counted.
"""

from __future__ import annotations

import os
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import cv2
import numpy as np

from probdet.camera import HyperbolicMirror
from probdet.errors import InputError
from probdet.floor import FreeSpace
from probdet.io.plausibility import check_odometry
from probdet.io.sources import FrameChecker, FrameCounts, interpolate_poses
from probdet.io.tables import Column, read_csv_table

# FFmpeg, under OpenCV's video capture, writes its own complaints about a file to the process's stderr
# (below Python), beside the one line our refusal prints. OpenCV's FFmpeg backend reads its log level
# once, from this variable, when the process opens its first capture or writer; importing this module
# sets it to quiet (-8), process-wide, unless the environment already sets it.
os.environ.setdefault("OPENCV_FFMPEG_LOGLEVEL", "-8")

__all__ = ["VideoSource", "read_video_odometry", "VIDEO_ODOMETRY_HEADER"]

VIDEO_ODOMETRY_HEADER = ("t", "x", "y", "theta")


def read_video_odometry(path: str | Path) -> tuple[np.ndarray, np.ndarray]:
    """Read an odometry CSV ``t,x,y,theta`` (module docstring).

    Returns
    -------
    t : ndarray, shape (N,) [s]
        Strictly increasing, N >= 2.
    pose : ndarray, shape (N, 3)
        (x [m], y [m], theta [rad]).

    Raises
    ------
    InputError
        Missing or extra columns, non-numeric or non-finite values, time that repeats or goes
        backwards (naming the row), fewer than two rows, motion a ground robot cannot make
        (:func:`probdet.io.plausibility.check_odometry`).
    """
    path = Path(path)
    cols = read_csv_table(path, [Column(c) for c in VIDEO_ODOMETRY_HEADER])
    t = cols["t"]
    if t.size < 2:
        raise InputError("has one odometry row; interpolation needs at least 2", source=path)
    pose = np.column_stack([cols["x"], cols["y"], cols["theta"]])
    check_odometry(t, pose, source=path, where=lambda i: f"row {i + 2}")
    return t, pose


@contextmanager
def _quiet_opencv() -> Iterator[None]:
    """Silence OpenCV's own stderr messages for the block; our errors say what went wrong.

    FFmpeg's (a corrupt file's "moov atom not found") are not OpenCV's: see ``OPENCV_FFMPEG_LOGLEVEL``
    at the top of this module.
    """
    logging = cv2.utils.logging
    old = logging.getLogLevel()
    logging.setLogLevel(logging.LOG_LEVEL_SILENT)
    try:
        yield
    finally:
        logging.setLogLevel(old)


def _open_capture(path: Path) -> cv2.VideoCapture:
    if not path.exists():
        raise InputError("video file not found", source=path)
    if not path.is_file():
        raise InputError("not a video file", source=path)
    try:
        size = path.stat().st_size
        with open(path, "rb"):
            pass
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror or exc}", source=path) from None
    if size == 0:
        raise InputError("empty file", source=path)
    with _quiet_opencv():
        cap = cv2.VideoCapture(str(path))
    if not cap.isOpened():
        raise InputError("cannot open the video (corrupt, truncated or an unknown codec)", source=path)
    return cap


class VideoSource:
    """A video and its odometry CSV as a :class:`~probdet.io.sources.FrameSource`.

    Parameters
    ----------
    path : str or Path
        The video file.
    odometry : str or Path
        The odometry CSV (:func:`read_video_odometry`).
    camera : HyperbolicMirror
    free_space : FreeSpace
    fps : float, optional
        Frame rate [1/s]; default the container's. Frame ``i`` is at ``i / fps`` s.
    max_gap_s : float
        Frames between odometry samples farther apart than this [s] are dropped.

    Attributes
    ----------
    counts : FrameCounts
        Read, kept and dropped frames of the last (or current) pass of :meth:`frames`.
    announced_frames : int
        Frame count in the container header (0 when it does not say).
    """

    def __init__(
        self,
        path: str | Path,
        *,
        odometry: str | Path,
        camera: HyperbolicMirror,
        free_space: FreeSpace,
        fps: float | None = None,
        max_gap_s: float = 0.5,
    ):
        self.path = Path(path)
        self.name = self.path.stem
        self.camera = camera
        self.free_space = free_space
        self.max_gap_s = float(max_gap_s)
        self.odometry_path = Path(odometry)
        self.odom_t, self.odom_pose = read_video_odometry(self.odometry_path)
        cap = _open_capture(self.path)
        try:
            container_fps = float(cap.get(cv2.CAP_PROP_FPS) or 0.0)
            count = cap.get(cv2.CAP_PROP_FRAME_COUNT)
        finally:
            cap.release()
        self.announced_frames = int(count) if np.isfinite(count) and count > 0 else 0
        if fps is None:
            if not (np.isfinite(container_fps) and 0 < container_fps < 10_000):
                raise InputError(
                    f"the video does not state a usable frame rate ({container_fps}); give --fps", source=self.path
                )
            fps = container_fps
        self.fps = float(fps)
        self.counts = FrameCounts()

    def frames(self) -> Iterator[tuple[int, float, np.ndarray, np.ndarray]]:
        """Stream ``(frame, t [s], image (H, W, 3) uint8 BGR, pose (3,))``; see :class:`FrameSource`.

        A video that ends before the frame count its header announces is refused (truncated).
        """
        self.counts = counts = FrameCounts()
        checker = FrameChecker(self.path, self.camera)
        cap = _open_capture(self.path)
        try:
            i = 0
            while True:
                with _quiet_opencv():
                    ok, image = cap.read()
                if not ok:
                    break
                where = f"frame {i}"
                t_video = i / self.fps
                i += 1
                counts.read += 1
                pose, status = interpolate_poses(
                    self.odom_t, self.odom_pose, np.array([t_video]), max_gap_s=self.max_gap_s
                )
                if counts.drop(int(status[0])):
                    continue
                if image is None or image.ndim != 3 or image.shape[2] != 3:
                    shape = None if image is None else image.shape
                    raise InputError(
                        f"decoded frame has shape {shape}, expected (H, W, 3)", source=self.path, where=where
                    )
                checker.check(image, t_video, where)
                index = counts.kept
                counts.kept += 1
                yield index, t_video, image, pose[0]
        finally:
            cap.release()
        if counts.read == 0:
            raise InputError("no frame could be decoded (corrupt file or unknown codec)", source=self.path)
        if self.announced_frames and counts.read < self.announced_frames:
            raise InputError(
                f"the video ends after {counts.read} frames but its header announces "
                f"{self.announced_frames} (truncated or corrupt file)",
                source=self.path,
            )
        if counts.kept == 0:
            raise InputError(
                f"no frame has odometry on both sides ({counts.summary(self.max_gap_s)}); "
                f"odometry covers t = {self.odom_t[0]:g} .. {self.odom_t[-1]:g} s of "
                f"the video, which lasts {counts.read / self.fps:g} s",
                source=self.odometry_path,
            )
