"""ROS message fields to arrays and back: images (raw and compressed), odometry poses, stamps.

Pure functions over any object with the messages' fields, so they serve ``rosbags`` messages
read from a bag and live ``rclpy`` messages alike (docs/streaming.md).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import cv2
import numpy as np

from probdet.errors import InputError

__all__ = [
    "image_from_ros",
    "image_from_compressed",
    "yaw_from_quaternion",
    "pose_from_odometry",
    "stamp_ns",
    "encode_raw",
    "RAW_ENCODINGS",
    "IMAGE_TYPES",
    "ODOMETRY_TYPE",
]

IMAGE_TYPES = ("sensor_msgs/msg/Image", "sensor_msgs/msg/CompressedImage")
ODOMETRY_TYPE = "nav_msgs/msg/Odometry"

# encoding -> (bytes per pixel, OpenCV conversion to BGR or None); Bayer names follow cv_bridge
RAW_ENCODINGS: dict[str, tuple[int, int | None]] = {
    "bgr8": (3, None),
    "8UC3": (3, None),
    "rgb8": (3, cv2.COLOR_RGB2BGR),
    "bgra8": (4, cv2.COLOR_BGRA2BGR),
    "8UC4": (4, cv2.COLOR_BGRA2BGR),
    "rgba8": (4, cv2.COLOR_RGBA2BGR),
    "mono8": (1, cv2.COLOR_GRAY2BGR),
    "8UC1": (1, cv2.COLOR_GRAY2BGR),
    "bayer_rggb8": (1, cv2.COLOR_BayerBG2BGR),
    "bayer_bggr8": (1, cv2.COLOR_BayerRG2BGR),
    "bayer_gbrg8": (1, cv2.COLOR_BayerGR2BGR),
    "bayer_grbg8": (1, cv2.COLOR_BayerGB2BGR),
    "yuv422": (2, cv2.COLOR_YUV2BGR_UYVY),
    "uyvy": (2, cv2.COLOR_YUV2BGR_UYVY),
    "yuv422_yuy2": (2, cv2.COLOR_YUV2BGR_YUYV),
    "yuyv": (2, cv2.COLOR_YUV2BGR_YUYV),
}


def _buffer(data: Any) -> np.ndarray:
    """The bytes of a message's ``data`` field (numpy array, bytes or array.array) as uint8 (N,)."""
    if isinstance(data, np.ndarray):
        return np.ascontiguousarray(data).reshape(-1).view(np.uint8)
    return np.frombuffer(data, dtype=np.uint8)


def image_from_ros(msg: Any, *, source: str | Path | None = None, where: str | None = None) -> np.ndarray:
    """A ``sensor_msgs/Image`` as (H, W, 3) uint8 BGR; pixels are converted, never rescaled.

    Works on any object with the message's fields (``height``, ``width``, ``encoding``, ``step``,
    ``data``): a ``rosbags`` message or a live ``rclpy`` one.

    Raises
    ------
    InputError
        An encoding outside :data:`RAW_ENCODINGS` (16-bit and float images are refused rather
        than rescaled), a bad size or row stride, or data of the wrong length.

    Examples
    --------
    >>> from types import SimpleNamespace
    >>> m = SimpleNamespace(height=1, width=2, encoding="rgb8", step=6, data=bytes([1, 2, 3, 4, 5, 6]))
    >>> image_from_ros(m).tolist()
    [[[3, 2, 1], [6, 5, 4]]]
    """
    enc = str(msg.encoding)
    if enc not in RAW_ENCODINGS:
        raise InputError(
            f"image encoding {enc!r} is not supported; supported: "
            f"{', '.join(RAW_ENCODINGS)} (probdet reads 8-bit images and never "
            "rescales pixels)",
            source=source,
            where=where,
        )
    bpp, code = RAW_ENCODINGS[enc]
    h, w, step = int(msg.height), int(msg.width), int(msg.step)
    if h <= 0 or w <= 0:
        raise InputError(f"image size {w}x{h} is empty", source=source, where=where)
    if step < w * bpp:
        raise InputError(
            f"row stride step={step} is shorter than width x {bpp} bytes = {w * bpp}", source=source, where=where
        )
    buf = _buffer(msg.data)
    if buf.size != step * h:
        raise InputError(
            f"image data has {buf.size} bytes, expected step x height = {step * h} (truncated or corrupt message)",
            source=source,
            where=where,
        )
    if enc.startswith("bayer_") and (h < 2 or w < 2):
        raise InputError(f"a Bayer image needs at least 2x2 pixels, got {w}x{h}", source=source, where=where)
    if bpp == 2 and w % 2:
        raise InputError(f"a {enc} image needs an even width, got {w}", source=source, where=where)
    img = np.ascontiguousarray(buf.reshape(h, step)[:, : w * bpp]).reshape(h, w, bpp)
    if bpp == 1:
        img = img[:, :, 0]
    return img if code is None else cv2.cvtColor(img, code)


def image_from_compressed(msg: Any, *, source: str | Path | None = None, where: str | None = None) -> np.ndarray:
    """A ``sensor_msgs/CompressedImage`` (JPEG or PNG) as (H, W, 3) uint8 BGR.

    The stored channel order is ignored: OpenCV decodes JPEG and PNG into BGR. Grey images are
    expanded to three channels, an alpha channel is dropped; 16-bit PNGs (``compressedDepth``)
    are refused.
    """
    fmt = str(getattr(msg, "format", ""))
    if "compresseddepth" in fmt.lower().replace(" ", ""):
        raise InputError(f"compressed depth images are not camera frames (format {fmt!r})", source=source, where=where)
    buf = _buffer(msg.data)
    img = cv2.imdecode(buf, cv2.IMREAD_UNCHANGED) if buf.size else None
    if img is None:
        raise InputError(
            f"cannot decode the compressed image (format {fmt!r}: corrupt, truncated or not JPEG/PNG)",
            source=source,
            where=where,
        )
    if img.dtype != np.uint8:
        raise InputError(
            f"compressed image is {img.dtype}, expected 8-bit (format {fmt!r})", source=source, where=where
        )
    if img.ndim == 2:
        return cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
    if img.shape[2] == 4:
        return cv2.cvtColor(img, cv2.COLOR_BGRA2BGR)
    return img


def yaw_from_quaternion(q_xyzw: np.ndarray) -> np.ndarray:
    """Yaw [rad] (rotation about Z, counter-clockwise) of (N, 4) quaternions (x, y, z, w).

    The quaternions are normalised first; yaw is in (-pi, pi].

    Examples
    --------
    >>> half = np.radians(30.0) / 2
    >>> np.degrees(yaw_from_quaternion(np.array([[0, 0, np.sin(half), np.cos(half)]]))).round(9)
    array([30.])
    """
    q = np.asarray(q_xyzw, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.arctan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


def pose_from_odometry(msg: Any) -> tuple[float, float, float, float, float, float, float]:
    """(x [m], y [m], qx, qy, qz, qw) of a ``nav_msgs/Odometry`` message's ``pose.pose``."""
    p, o = msg.pose.pose.position, msg.pose.pose.orientation
    return float(p.x), float(p.y), float(o.x), float(o.y), float(o.z), float(o.w)


def stamp_ns(msg: Any) -> int:
    """``header.stamp`` of a message in integer nanoseconds (ROS 2 ``sec``/``nanosec``, ROS 1 ``secs``/``nsecs``)."""
    st = msg.header.stamp
    sec = getattr(st, "sec", getattr(st, "secs", 0))
    nsec = getattr(st, "nanosec", getattr(st, "nsecs", 0))
    return int(sec) * 1_000_000_000 + int(nsec)


def encode_raw(image_bgr: np.ndarray, encoding: str) -> tuple[np.ndarray, int]:
    """BGR (H, W, 3) uint8 -> (row data (H, step), bytes per pixel) in ``encoding``."""
    if encoding == "bgr8":
        out = image_bgr
    elif encoding == "rgb8":
        out = image_bgr[:, :, ::-1]
    elif encoding == "mono8":
        out = cv2.cvtColor(image_bgr, cv2.COLOR_BGR2GRAY)
    elif encoding.startswith("bayer_") and encoding in RAW_ENCODINGS:
        pattern = encoding[len("bayer_") : -1]  # e.g. "rggb": colours at (0,0), (0,1), (1,0), (1,1)
        channel = {"b": 0, "g": 1, "r": 2}
        out = np.empty(image_bgr.shape[:2], dtype=np.uint8)
        for k, (dv, du) in enumerate(((0, 0), (0, 1), (1, 0), (1, 1))):
            out[dv::2, du::2] = image_bgr[dv::2, du::2, channel[pattern[k]]]
    else:
        raise InputError(
            f"writing encoding {encoding!r} is not supported; use bgr8, rgb8, mono8 or a bayer_*8 encoding"
        )
    out = np.ascontiguousarray(out)
    return out.reshape(out.shape[0], -1), (out.shape[2] if out.ndim == 3 else 1)
