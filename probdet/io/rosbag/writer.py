"""Writing bags: images and odometry as a ROS 1 ``.bag`` or a ROS 2 bag directory (tests, exports)."""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import ExitStack
from pathlib import Path
from typing import Any, Literal

import cv2
import numpy as np

from probdet.errors import InputError
from probdet.io.atomic import atomic_path, building_dir
from probdet.io.rosbag.messages import encode_raw
from probdet.io.rosbag.reader import rosbags_module

__all__ = ["write_bag"]


def write_bag(
    path: str | Path,
    *,
    images: Iterator[tuple[int, np.ndarray]] | list[tuple[int, np.ndarray]],
    odometry: Iterator[tuple[int, np.ndarray]] | list[tuple[int, np.ndarray]],
    ros: Literal[1, 2] = 1,
    storage: Literal["sqlite3", "mcap"] = "sqlite3",
    image_format: Literal["raw", "jpeg", "png"] = "raw",
    encoding: str = "bgr8",
    jpeg_quality: int = 95,
    image_topic: str = "/camera/image",
    odom_topic: str = "/odom",
) -> Path:
    """Write images and odometry as a ROS 1 ``.bag`` or a ROS 2 bag directory.

    For tests and for replaying probdet sequences through ROS tools. Messages are written in
    time order, each with ``header.stamp`` and the bag's record time equal to its stamp.

    Parameters
    ----------
    path : str or Path
        ``X.bag`` (ROS 1) or a directory to create (ROS 2). Written beside its name and moved into
        place when complete (:mod:`probdet.io.atomic`); an existing one is replaced only when it
        is a bag (a ROS 1 bag file, or a folder with ``metadata.yaml``).
    images : iterable of (stamp [ns], image (H, W, 3) uint8 BGR)
    odometry : iterable of (stamp [ns], pose (3,) (x [m], y [m], yaw [rad]))
    ros : {1, 2}
    storage : {"sqlite3", "mcap"}
        ROS 2 storage plug-in.
    image_format : {"raw", "jpeg", "png"}
        ``sensor_msgs/Image`` in ``encoding``, or ``sensor_msgs/CompressedImage``.
    encoding : str
        Raw images: ``bgr8``, ``rgb8``, ``mono8`` or ``bayer_rggb8`` (and the other Bayer orders).
    """
    rosbags_module()
    from rosbags.rosbag1 import Writer as Writer1
    from rosbags.rosbag2 import StoragePlugin
    from rosbags.rosbag2 import Writer as Writer2
    from rosbags.typesys import Stores, get_typestore

    path = Path(path)
    ts = get_typestore(Stores.ROS1_NOETIC if ros == 1 else Stores.LATEST)
    T = ts.types
    if ros == 1 and path.exists() and not (path.is_file() and _is_bag1(path)):
        raise InputError("exists and is not a ROS 1 bag: refusing to replace it", source=path)

    def header(stamp: int, frame_id: str) -> Any:
        t = T["builtin_interfaces/msg/Time"](sec=stamp // 1_000_000_000, nanosec=stamp % 1_000_000_000)
        if ros == 1:
            return T["std_msgs/msg/Header"](seq=0, stamp=t, frame_id=frame_id)
        return T["std_msgs/msg/Header"](stamp=t, frame_id=frame_id)

    def image_msg(stamp: int, img: np.ndarray) -> tuple[str, Any]:
        if image_format == "raw":
            rows, bpp = encode_raw(img, encoding)
            return "sensor_msgs/msg/Image", T["sensor_msgs/msg/Image"](
                header=header(stamp, "camera"),
                height=rows.shape[0],
                width=rows.shape[1] // bpp,
                encoding=encoding,
                is_bigendian=0,
                step=rows.shape[1],
                data=rows.reshape(-1),
            )
        ext, params = (
            (".jpg", [cv2.IMWRITE_JPEG_QUALITY, int(jpeg_quality)]) if image_format == "jpeg" else (".png", [])
        )
        ok, enc = cv2.imencode(ext, img, params)
        if not ok:
            raise RuntimeError(f"{image_format} encoding failed")
        return "sensor_msgs/msg/CompressedImage", T["sensor_msgs/msg/CompressedImage"](
            header=header(stamp, "camera"), format=f"bgr8; {image_format} compressed bgr8", data=enc.reshape(-1)
        )

    def odom_msg(stamp: int, pose: np.ndarray) -> Any:
        x, y, yaw = (float(v) for v in pose)
        G = "geometry_msgs/msg/"
        p = T[G + "Pose"](
            position=T[G + "Point"](x=x, y=y, z=0.0),
            orientation=T[G + "Quaternion"](x=0.0, y=0.0, z=float(np.sin(yaw / 2)), w=float(np.cos(yaw / 2))),
        )
        zero = T[G + "Vector3"](x=0.0, y=0.0, z=0.0)
        return T["nav_msgs/msg/Odometry"](
            header=header(stamp, "odom"),
            child_frame_id="base_link",
            pose=T[G + "PoseWithCovariance"](pose=p, covariance=np.zeros(36)),
            twist=T[G + "TwistWithCovariance"](
                twist=T[G + "Twist"](linear=zero, angular=zero), covariance=np.zeros(36)
            ),
        )

    events = sorted(
        [(int(s), 1, "odom", np.asarray(p, dtype=float)) for s, p in odometry]
        + [(int(s), 0, "image", img) for s, img in images],
        key=lambda e: (e[0], e[1]),
    )
    itype = "sensor_msgs/msg/Image" if image_format == "raw" else "sensor_msgs/msg/CompressedImage"
    writer: Any
    serialize = ts.serialize_ros1 if ros == 1 else ts.serialize_cdr
    with ExitStack() as stack:
        if ros == 1:
            tmp = stack.enter_context(atomic_path(path, suffix=".bag"))
            tmp.unlink()  # the bag writer creates its file
            writer = Writer1(tmp)
        else:  # built under its own name in a private folder: the storage file is named after it
            tmp = stack.enter_context(building_dir(path, own="metadata.yaml"))
            plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
            writer = Writer2(tmp, version=9, storage_plugin=plugin)
        with writer:
            c_img = writer.add_connection(image_topic, itype, typestore=ts)
            c_odo = writer.add_connection(odom_topic, "nav_msgs/msg/Odometry", typestore=ts)
            for stamp, _, kind, payload in events:
                if kind == "image":
                    msgtype, msg = image_msg(stamp, payload)
                    writer.write(c_img, stamp, serialize(msg, msgtype))
                else:
                    writer.write(c_odo, stamp, serialize(odom_msg(stamp, payload), "nav_msgs/msg/Odometry"))
    return path


def _is_bag1(path: Path) -> bool:
    with open(path, "rb") as fh:
        return fh.read(13) == b"#ROSBAG V2.0\n"
