"""Frame sources: one interface over sequence directories, ROS bags and videos.

A *frame source* is a small object with ``name``, ``camera``, ``free_space``, ``fps`` and a
``frames()`` iterator of ``(frame_index, t [s], image (H, W, 3) uint8 BGR, pose (3,))``, so a
detector (``probdet detect``) or a converter (``probdet convert``) reads every kind of input
the same way, one frame at a time. :class:`~probdet.io.sequence.Sequence` is one; bags
(:mod:`probdet.io.rosbag`) and videos (:mod:`probdet.io.video`) are the others, and
:func:`probdet.io.open_input.open_source` picks the right one from the path.

Sources that synchronise odometry to the camera (bags, videos) interpolate the pose to each
image's time stamp with :func:`interpolate_poses` and drop the frames that have no odometry on
both sides; they count what they dropped in :class:`FrameCounts`.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol, runtime_checkable

import numpy as np

from probdet.camera import HyperbolicMirror
from probdet.errors import InputError
from probdet.floor import FreeSpace
from probdet.geometry import wrap_angle_rad
from probdet.io.camera_file import check_annulus_in_image

__all__ = ["FrameSource", "FrameCounts", "SyncStatus", "interpolate_poses", "FrameChecker"]


@runtime_checkable
class FrameSource(Protocol):
    """Anything that yields synchronised camera frames with odometry.

    Attributes
    ----------
    name : str
        Name of the recording (written into a converted sequence).
    camera : HyperbolicMirror
    free_space : FreeSpace
        Floor rectangle known free in the first frame (robot frame) [m].
    fps : float
        Nominal frame rate [1/s].
    """

    name: str
    camera: HyperbolicMirror
    free_space: FreeSpace
    fps: float

    def frames(self) -> Iterator[tuple[int, float, np.ndarray, np.ndarray]]:
        """Yield ``(frame, t [s], image (H, W, 3) uint8 BGR, pose (3,) (x [m], y [m], theta [rad]))``.

        Frames are numbered 0, 1, ... in the order yielded; ``t`` strictly increases.
        """
        ...


@dataclass(slots=True)
class FrameCounts:
    """What a synchronising source read and dropped (updated while its frames are read).

    Attributes
    ----------
    read : int
        Images read from the input.
    kept : int
        Frames yielded (with an interpolated pose).
    before : int
        Dropped: earlier than the first odometry sample.
    after : int
        Dropped: later than the last odometry sample.
    gap : int
        Dropped: inside a gap between odometry samples longer than ``max_gap_s``.
    """

    read: int = 0
    kept: int = 0
    before: int = 0
    after: int = 0
    gap: int = 0

    @property
    def dropped(self) -> int:
        """Frames dropped for want of odometry on both sides."""
        return self.before + self.after + self.gap

    def drop(self, status: int) -> bool:
        """Count a frame whose pose interpolation gave ``status``; True when it is to be dropped."""
        if status == SyncStatus.OK:
            return False
        if status == SyncStatus.BEFORE:
            self.before += 1
        elif status == SyncStatus.AFTER:
            self.after += 1
        else:
            self.gap += 1
        return True

    def summary(self, max_gap_s: float) -> str:
        """One line: ``"30 frames, 2 dropped (1 before the first odometry sample, ...)"``."""
        parts = [
            f"{n} {why}"
            for n, why in (
                (self.before, "before the first odometry sample"),
                (self.after, "after the last odometry sample"),
                (self.gap, f"in odometry gaps over {max_gap_s:g} s"),
            )
            if n
        ]
        tail = f" ({', '.join(parts)})" if parts else ""
        return f"{self.kept} frames, {self.dropped} dropped{tail}"


class SyncStatus:
    """Codes of :func:`interpolate_poses`' ``status`` array."""

    OK = 0
    BEFORE = 1
    AFTER = 2
    GAP = 3


def interpolate_poses(
    t_odom_s: np.ndarray, pose_odom: np.ndarray, t_query_s: np.ndarray, *, max_gap_s: float = np.inf
) -> tuple[np.ndarray, np.ndarray]:
    """Odometry poses at the query times: linear in (x, y), shortest-arc linear in theta.

    For planar poses, linear interpolation of the yaw along the shorter arc is exactly the
    quaternion slerp between the two yaw rotations.

    Parameters
    ----------
    t_odom_s : ndarray, shape (N,) [s]
        Odometry sample times, strictly increasing.
    pose_odom : ndarray, shape (N, 3)
        (x [m], y [m], theta [rad]) in the odometry frame.
    t_query_s : ndarray, shape (M,) [s]
        Times to interpolate at (camera time stamps).
    max_gap_s : float
        A query between two samples farther apart than this is not interpolated (status GAP).

    Returns
    -------
    pose : ndarray, shape (M, 3)
        Interpolated poses, theta wrapped to [-pi, pi); NaN rows where ``status`` is not OK.
    status : ndarray of int8, shape (M,)
        :class:`SyncStatus` codes: OK, BEFORE (earlier than the first sample), AFTER (later than
        the last), GAP.

    Examples
    --------
    >>> t = np.array([0.0, 1.0])
    >>> pose = np.array([[0.0, 0.0, 3.0], [1.0, 2.0, -3.0]])   # turns through +pi
    >>> p, s = interpolate_poses(t, pose, np.array([0.5, 2.0]))
    >>> np.round(p[0], 4).tolist(), s.tolist()
    ([0.5, 1.0, -3.1416], [0, 2])
    """
    t = np.asarray(t_odom_s, dtype=float)
    pose = np.asarray(pose_odom, dtype=float)
    q = np.asarray(t_query_s, dtype=float)
    if t.ndim != 1 or pose.shape != (t.size, 3) or t.size == 0:
        raise ValueError(f"need t (N,) and pose (N, 3) with N >= 1, got {t.shape} and {pose.shape}")
    status = np.full(q.shape, SyncStatus.OK, dtype=np.int8)
    status[q < t[0]] = SyncStatus.BEFORE
    status[q > t[-1]] = SyncStatus.AFTER
    out = np.full(q.shape + (3,), np.nan)
    if t.size == 1:
        hit = q == t[0]
        out[hit] = pose[0]
        status[~hit & (status == SyncStatus.OK)] = SyncStatus.GAP
        return out, status
    i1 = np.clip(np.searchsorted(t, q, side="left"), 1, t.size - 1)
    i0 = i1 - 1
    span = t[i1] - t[i0]
    status[(status == SyncStatus.OK) & (span > max_gap_s)] = SyncStatus.GAP
    ok = status == SyncStatus.OK
    w = ((q - t[i0]) / span)[ok][:, None]
    p0, p1 = pose[i0[ok]], pose[i1[ok]]
    xy = p0[:, :2] + w * (p1[:, :2] - p0[:, :2])
    th = p0[:, 2] + w[:, 0] * wrap_angle_rad(p1[:, 2] - p0[:, 2])
    out[ok] = np.column_stack([xy, wrap_angle_rad(th)])
    return out, status


class FrameChecker:
    """Checks every frame a source yields: one size, 8-bit 3-channel, time strictly increasing.

    Parameters
    ----------
    source : str or Path
        Named in the errors.
    camera : HyperbolicMirror
        Its ``width`` and ``height``, when set, must match the frames; its usable annulus must lie
        inside them (:func:`probdet.io.camera_file.check_annulus_in_image`).
    """

    def __init__(self, source: str | Path, camera: HyperbolicMirror):
        self.source = str(source)
        self.camera = camera
        self.size: tuple[int, int] | None = None
        self.last_t: float | None = None

    def check(self, image: np.ndarray, t_s: float, where: str) -> None:
        """Raise :class:`InputError` naming ``where`` (e.g. ``"message 12"``) for a bad frame."""
        if image.dtype != np.uint8 or image.ndim != 3 or image.shape[2] != 3:
            raise InputError(
                f"expected an 8-bit 3-channel image, got {image.dtype} {image.shape}", source=self.source, where=where
            )
        h, w = image.shape[:2]
        if self.size is None:
            cam = self.camera
            if cam.width is not None and cam.height is not None and (cam.width, cam.height) != (w, h):
                raise InputError(
                    f"frames are {w}x{h} but the camera file says {cam.width}x{cam.height}",
                    source=self.source,
                    where=where,
                )
            check_annulus_in_image(cam, w, h, source=self.source, where=where)
            self.size = (w, h)
        elif self.size != (w, h):
            raise InputError(
                f"frame is {w}x{h}, the first frame is {self.size[0]}x{self.size[1]} "
                "(all frames must be the same size)",
                source=self.source,
                where=where,
            )
        if not np.isfinite(t_s):
            raise InputError(f"time stamp {t_s} is not finite", source=self.source, where=where)
        if self.last_t is not None and t_s <= self.last_t:
            what = "repeats the previous one" if t_s == self.last_t else "goes backwards"
            raise InputError(
                f"time stamp {t_s:.6f} s {what} ({self.last_t:.6f} s): the images "
                "must be in strictly increasing time order",
                source=self.source,
                where=where,
            )
        self.last_t = t_s
