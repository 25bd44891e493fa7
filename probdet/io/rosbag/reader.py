"""Reading bags: the ``rosbags`` boundary (every library error becomes one InputError) and BagSource."""

from __future__ import annotations

import importlib
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from probdet.camera import HyperbolicMirror
from probdet.errors import InputError
from probdet.floor import FreeSpace
from probdet.io.plausibility import check_odometry
from probdet.io.rosbag.messages import (
    IMAGE_TYPES,
    ODOMETRY_TYPE,
    image_from_compressed,
    image_from_ros,
    pose_from_odometry,
    stamp_ns,
    yaw_from_quaternion,
)
from probdet.io.sources import FrameChecker, FrameCounts, interpolate_poses

__all__ = ["BagTopic", "BagSource", "list_topics", "rosbags_module"]

_FPS_PEEK = 100  # images whose median interval gives a bag's nominal frame rate


@dataclass(frozen=True, slots=True)
class BagTopic:
    """One topic of a bag: its name, message type (``pkg/msg/Type``) and message count."""

    topic: str
    msgtype: str
    count: int


def rosbags_module() -> Any:
    """``rosbags.highlevel``, imported on first use; a one-line InputError when it is not installed."""
    try:
        return importlib.import_module("rosbags.highlevel")
    except ImportError:
        raise InputError(
            "reading ROS bags needs the optional package 'rosbags': pip install 'probdet[ros]' (or pip install rosbags)"
        ) from None


def _one_line(exc: BaseException) -> str:
    text = " ".join(str(exc).split()) or type(exc).__name__
    return text if len(text) <= 200 else text[:197] + "..."


def _bag_error(exc: BaseException, path: Path, where: str | None = None) -> InputError:
    return InputError(f"cannot read the bag ({type(exc).__name__}: {_one_line(exc)})", source=path, where=where)


def _reader_path(path: Path) -> Path:
    if not path.exists():
        raise InputError("bag not found", source=path)
    if path.is_dir():
        if not (path / "metadata.yaml").is_file():
            raise InputError("not a ROS 2 bag directory (no metadata.yaml)", source=path)
        return path
    suffix = path.suffix.lower()
    if suffix == ".bag":
        if path.stat().st_size == 0:
            raise InputError("empty file", source=path)
        return path
    if suffix in (".db3", ".mcap"):
        if not (path.parent / "metadata.yaml").is_file():
            raise InputError(
                "a ROS 2 bag file needs its directory's metadata.yaml; give the bag directory", source=path
            )
        return path.parent
    raise InputError(f"not a bag: expected a .bag file or a ROS 2 bag directory, got {path.suffix!r}", source=path)


@contextmanager
def _open(path: Path) -> Iterator[Any]:
    hl = rosbags_module()
    from rosbags.typesys import Stores, get_typestore

    rpath = _reader_path(path)
    try:
        reader = hl.AnyReader([rpath], default_typestore=get_typestore(Stores.LATEST))
        reader.open()
    except InputError:
        raise
    except Exception as exc:  # rosbags and its storage back ends raise many kinds on bad files
        raise _bag_error(exc, path) from None
    try:
        yield reader
    finally:
        try:
            reader.close()
        except Exception:  # a reader that failed half-way may not close cleanly
            pass


def _messages(
    reader: Any, conns: list[Any], path: Path, topic: str, time_source: Literal["header", "bag"]
) -> Iterator[tuple[int, int, Any]]:
    """Yield ``(k, stamp_ns, message)`` of ``topic``, k counting from 1; bag errors -> InputError."""
    it = reader.messages(connections=conns)
    k = 0
    while True:
        try:
            item = next(it)
        except StopIteration:
            return
        except Exception as exc:
            raise _bag_error(exc, path, f"topic '{topic}', after message {k}") from None
        k += 1
        conn, bag_ns, raw = item
        where = f"topic '{topic}', message {k}"
        try:
            msg = reader.deserialize(raw, conn.msgtype)
            stamp = int(bag_ns) if time_source == "bag" else stamp_ns(msg)
        except Exception as exc:
            raise _bag_error(exc, path, where) from None
        if time_source == "header" and stamp == 0:
            raise InputError(
                "header stamp is zero (not set by the publisher); use the bag's record "
                "time instead (--time-source bag)",
                source=path,
                where=where,
            )
        yield k, stamp, msg


def list_topics(path: str | Path) -> list[BagTopic]:
    """The topics of a bag, sorted by name.

    Raises
    ------
    InputError
        Missing, empty or corrupt bag, or ``rosbags`` not installed.
    """
    path = Path(path)
    with _open(path) as reader:
        try:
            topics = reader.topics
            return [BagTopic(name, str(info.msgtype), int(info.msgcount)) for name, info in sorted(topics.items())]
        except Exception as exc:
            raise _bag_error(exc, path) from None


def _connections(reader: Any, path: Path, topic: str, types: tuple[str, ...]) -> tuple[list[Any], str]:
    conns = [c for c in reader.connections if c.topic == topic]
    if not conns:
        have = ", ".join(f"{c.topic} ({c.msgtype})" for c in reader.connections) or "none"
        raise InputError(f"no topic '{topic}' in the bag; its topics: {have}", source=path)
    msgtypes = {c.msgtype for c in conns}
    if len(msgtypes) != 1 or next(iter(msgtypes)) not in types:
        raise InputError(
            f"topic '{topic}' holds {', '.join(sorted(msgtypes))}; expected {' or '.join(types)}", source=path
        )
    return conns, next(iter(msgtypes))


def _check_order(k: int, stamp: int, prev: int | None, path: Path, topic: str, what: str) -> None:
    if prev is not None and stamp <= prev:
        how = "repeats the previous one" if stamp == prev else "goes backwards"
        raise InputError(
            f"time stamp {stamp / 1e9:.9f} s {how} ({prev / 1e9:.9f} s): {what} must be "
            "in strictly increasing time order",
            source=path,
            where=f"topic '{topic}', message {k}",
        )


class BagSource:
    """A ROS bag's image and odometry topics as a :class:`~probdet.io.sources.FrameSource`.

    Opening reads and checks the whole odometry topic (a few floats per message) and the first
    images (for ``fps``); :meth:`frames` then streams the images one by one.

    Parameters
    ----------
    path : str or Path
        ``.bag`` file, ROS 2 bag directory, or a ``.db3`` / ``.mcap`` file inside one.
    image_topic : str
        ``sensor_msgs/Image`` or ``sensor_msgs/CompressedImage``.
    odom_topic : str
        ``nav_msgs/Odometry``.
    camera : HyperbolicMirror
    free_space : FreeSpace
    fps : float, optional
        Nominal frame rate; default the median interval of the first 100 images.
    max_gap_s : float
        Frames between odometry samples farther apart than this [s] are dropped.
    time_source : {"header", "bag"}
        ``header.stamp`` of each message, or the bag's record time.

    Attributes
    ----------
    counts : FrameCounts
        Read, kept and dropped frames of the last (or current) pass of :meth:`frames`.
    t0_ns : int
        Stamp [ns] of the topic's first image, the origin of the frame times.
    odom_t_ns : ndarray of int64, shape (N,)
    odom_pose : ndarray, shape (N, 3)
        The odometry samples: stamps [ns] and (x [m], y [m], yaw [rad]).
    """

    def __init__(
        self,
        path: str | Path,
        *,
        image_topic: str,
        odom_topic: str,
        camera: HyperbolicMirror,
        free_space: FreeSpace,
        fps: float | None = None,
        max_gap_s: float = 0.5,
        time_source: Literal["header", "bag"] = "header",
    ):
        if time_source not in ("header", "bag"):
            raise InputError(f"time source must be 'header' or 'bag', got {time_source!r}")
        self.path = Path(path)
        self.name = self.path.stem if self.path.is_file() else self.path.name
        if self.path.suffix.lower() in (".db3", ".mcap"):
            self.name = self.path.parent.name
        self.camera = camera
        self.free_space = free_space
        self.image_topic = image_topic
        self.odom_topic = odom_topic
        self.max_gap_s = float(max_gap_s)
        self.time_source: Literal["header", "bag"] = time_source
        self.counts = FrameCounts()
        with _open(self.path) as reader:
            img_conns, self.image_type = _connections(reader, self.path, image_topic, IMAGE_TYPES)
            odo_conns, _ = _connections(reader, self.path, odom_topic, (ODOMETRY_TYPE,))
            self.odom_t_ns, self.odom_pose = self._read_odometry(reader, odo_conns)
            self._odom_t_s = (self.odom_t_ns - self.odom_t_ns[0]) / 1e9  # from the first sample
            stamps = []
            prev = None
            for k, stamp, _msg in _messages(reader, img_conns, self.path, image_topic, time_source):
                _check_order(k, stamp, prev, self.path, image_topic, "images")
                stamps.append(stamp)
                prev = stamp
                if len(stamps) >= _FPS_PEEK:
                    break
        if not stamps:
            raise InputError(f"topic '{image_topic}' has no messages", source=self.path)
        self.t0_ns = int(stamps[0])
        if fps is None:
            fps = 1e9 / float(np.median(np.diff(stamps))) if len(stamps) > 1 else 30.0
        self.fps = float(fps)

    def _read_odometry(self, reader: Any, conns: list[Any]) -> tuple[np.ndarray, np.ndarray]:
        topic = self.odom_topic
        t_ns: list[int] = []
        ks: list[int] = []
        vals: list[tuple[float, ...]] = []
        prev = None
        for k, stamp, msg in _messages(reader, conns, self.path, topic, self.time_source):
            _check_order(k, stamp, prev, self.path, topic, "odometry messages")
            try:
                v = pose_from_odometry(msg)
            except Exception as exc:
                raise _bag_error(exc, self.path, f"topic '{topic}', message {k}") from None
            if not all(np.isfinite(v)):
                raise InputError(
                    f"pose holds a non-finite value {v}",
                    source=self.path,
                    where=f"topic '{topic}', message {k}, field 'pose.pose'",
                )
            if not np.hypot(np.hypot(v[2], v[3]), np.hypot(v[4], v[5])) > 1e-6:
                raise InputError(
                    "orientation quaternion is zero",
                    source=self.path,
                    where=f"topic '{topic}', message {k}, field 'pose.pose.orientation'",
                )
            t_ns.append(stamp)
            ks.append(k)
            vals.append(v)
            prev = stamp
        if len(t_ns) < 2:
            raise InputError(
                f"topic '{topic}' has {len(t_ns)} message(s); interpolation needs at least 2", source=self.path
            )
        a = np.asarray(vals, dtype=float)
        pose = np.column_stack([a[:, 0], a[:, 1], yaw_from_quaternion(a[:, 2:6])])
        stamps = np.asarray(t_ns, dtype=np.int64)
        check_odometry(
            (stamps - stamps[0]) / 1e9, pose, source=self.path, where=lambda i: f"topic '{topic}', message {ks[i]}"
        )
        return stamps, pose

    def pose_at(self, stamp_ns: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Interpolated poses (M, 3) and :class:`~probdet.io.sources.SyncStatus` codes (M,) at stamps [ns]."""
        t_q = (np.asarray(stamp_ns, dtype=np.int64) - int(self.odom_t_ns[0])) / 1e9
        return interpolate_poses(self._odom_t_s, self.odom_pose, t_q, max_gap_s=self.max_gap_s)

    def frames(self) -> Iterator[tuple[int, float, np.ndarray, np.ndarray]]:
        """Stream ``(frame, t [s], image (H, W, 3) uint8 BGR, pose (3,))``; see :class:`FrameSource`."""
        self.counts = counts = FrameCounts()
        checker = FrameChecker(self.path, self.camera)
        decode = image_from_ros if self.image_type == IMAGE_TYPES[0] else image_from_compressed
        topic = self.image_topic
        prev = None
        with _open(self.path) as reader:
            conns, _ = _connections(reader, self.path, topic, IMAGE_TYPES)
            for k, stamp, msg in _messages(reader, conns, self.path, topic, self.time_source):
                _check_order(k, stamp, prev, self.path, topic, "images")
                prev = stamp
                counts.read += 1
                pose, status = self.pose_at(np.array([stamp]))
                if counts.drop(int(status[0])):
                    continue
                where = f"topic '{topic}', message {k}"
                image = decode(msg, source=self.path, where=where)
                t = (stamp - self.t0_ns) / 1e9
                checker.check(image, t, where)
                index = counts.kept
                counts.kept += 1
                yield index, t, image, pose[0]
        if counts.kept == 0:
            raise InputError(
                f"no image of topic '{topic}' has odometry on both sides ({counts.summary(self.max_gap_s)})",
                source=self.path,
            )
