"""Streaming API: detect moving people frame by frame in a live loop, in constant memory.

:class:`StreamingDetector` is ``make_detector(...).step(Frame(...))`` with the bookkeeping a live
loop needs: it numbers the frames, expands grey images to three channels, and refuses frames
whose size changes, whose time does not increase, or whose pose is not finite, before the
detector sees them. Every detector keeps only a bounded history of frames (its lag ``dt``),
so memory stays flat however long the stream runs (``experiments/benchmarks/bench_stream.py``
measures it).

:class:`OdometryBuffer` keeps the last odometry samples and interpolates the pose at an image's
time stamp, the live counterpart of the synchronisation that bag and video inputs do
(docs/streaming.md has a ROS 2 node that uses both).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Mapping
from typing import Any

import cv2
import numpy as np

from probdet.camera import HyperbolicMirror
from probdet.detectors.base import Detection, Detector, Frame, make_detector
from probdet.errors import InputError
from probdet.floor import FreeSpace
from probdet.io.sources import FrameChecker, SyncStatus, interpolate_poses

__all__ = ["StreamingDetector", "OdometryBuffer"]


class StreamingDetector:
    """One detector, fed one frame at a time.

    Parameters
    ----------
    method : str
        A registered method (``paper``, ``simple``, ``probabilistic``, ``previous``).
    camera : HyperbolicMirror
    config : mapping, optional
        Parameter overrides of the method.
    free_space : FreeSpace
        Floor rectangle free in the first frame (robot frame) [m], for floor-colour learning.

    Examples
    --------
    >>> from probdet.floor import FreeSpace
    >>> cam = HyperbolicMirror(b=0.0234, c=0.0365, f=320.0, Z=-1.0, cx=160.0, cy=120.0,
    ...                        r_min_px=20.0, r_max_px=115.0)
    >>> det = StreamingDetector("paper", cam, free_space=FreeSpace((-0.5, 0.5), (-1.0, 1.0)))
    >>> floor = np.full((240, 320, 3), 128, np.uint8)
    >>> det.step(floor, 0.0, np.zeros(3)), det.step(floor, 1 / 30, np.zeros(3)), det.frames_seen
    ([], [], 2)
    """

    def __init__(
        self, method: str, camera: HyperbolicMirror, config: Mapping[str, Any] | None = None, *, free_space: FreeSpace
    ):
        self.method = method
        self.camera = camera
        self.detector: Detector = make_detector(method, camera, config, free_space=free_space)
        self.frames_seen = 0
        self._checker = FrameChecker("stream", camera)

    @property
    def last(self) -> Any:
        """The detector's per-point state of the last frame (for overlays), when it keeps one."""
        return getattr(self.detector, "last", None)

    def step(self, image: np.ndarray, t: float, pose: np.ndarray) -> list[Detection]:
        """Detect the moving obstacles in one frame.

        Parameters
        ----------
        image : ndarray, shape (H, W, 3) BGR or (H, W) grey, uint8
            Indexed ``image[v, u]``; every frame the same size.
        t : float
            Time stamp [s], strictly increasing.
        pose : ndarray, shape (3,)
            Odometry (x [m], y [m], theta [rad]) at ``t`` (see :class:`OdometryBuffer`).

        Returns
        -------
        list of Detection
            Moving obstacles (foot points in the robot frame); empty while the detector warms up.
        """
        img = np.asarray(image)
        if img.dtype == np.uint8 and img.ndim == 2:
            img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
        where = f"frame {self.frames_seen}"
        self._checker.check(img, float(t), where)
        p = np.asarray(pose, dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)):
            raise InputError(f"pose must be 3 finite numbers (x, y, theta), got {pose!r}", source="stream", where=where)
        dets = self.detector.step(Frame(index=self.frames_seen, t=float(t), image=img, pose=p))
        self.frames_seen += 1
        return dets


class OdometryBuffer:
    """The last ``maxlen`` odometry samples, interpolated at camera time stamps.

    Parameters
    ----------
    maxlen : int
        Samples kept (constant memory); enough to span the camera's latency.
    max_gap_s : float
        No interpolation between samples farther apart than this [s].

    Examples
    --------
    >>> buf = OdometryBuffer()
    >>> buf.add(0.0, [0.0, 0.0, 0.0]); buf.add(0.1, [0.1, 0.0, 0.2])
    >>> pose, status = buf.pose_at(0.05)
    >>> np.round(pose, 6).tolist(), status == SyncStatus.OK
    ([0.05, 0.0, 0.1], True)
    >>> buf.pose_at(0.2)[1] == SyncStatus.AFTER      # odometry has not caught up yet: wait
    True
    """

    def __init__(self, maxlen: int = 256, max_gap_s: float = 0.5):
        if maxlen < 2:
            raise InputError(f"maxlen must be >= 2, got {maxlen}")
        self.max_gap_s = float(max_gap_s)
        self._t: deque[float] = deque(maxlen=maxlen)
        self._pose: deque[np.ndarray] = deque(maxlen=maxlen)

    def __len__(self) -> int:
        return len(self._t)

    @property
    def latest_t(self) -> float:
        """Time of the newest sample [s] (``-inf`` when empty)."""
        return self._t[-1] if self._t else -np.inf

    def add(self, t: float, pose: np.ndarray | list[float]) -> None:
        """Append a sample (t [s], (x [m], y [m], theta [rad])); time must increase."""
        p = np.asarray(pose, dtype=float)
        if p.shape != (3,) or not np.all(np.isfinite(p)) or not np.isfinite(t):
            raise InputError(f"odometry sample must be a finite time and 3 finite numbers, got t={t!r}, pose={pose!r}")
        if self._t and t <= self._t[-1]:
            raise InputError(f"odometry time {t} s does not increase (previous {self._t[-1]} s)")
        self._t.append(float(t))
        self._pose.append(p)

    def pose_at(self, t: float) -> tuple[np.ndarray, int]:
        """Pose (3,) at ``t`` [s] and a :class:`~probdet.io.sources.SyncStatus` code.

        ``AFTER`` means the odometry has not reached ``t`` yet (keep the image and ask again);
        ``BEFORE`` that ``t`` is older than the buffer (drop the image); the pose is NaN then.
        """
        if not self._t:
            return np.full(3, np.nan), SyncStatus.AFTER
        pose, status = interpolate_poses(
            np.fromiter(self._t, float, len(self._t)),
            np.stack(self._pose),
            np.array([float(t)]),
            max_gap_s=self.max_gap_s,
        )
        return pose[0], int(status[0])
