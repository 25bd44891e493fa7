"""Angles and planar rigid motions shared by every stage (FORMATS.md frames)."""

from __future__ import annotations

import numpy as np

__all__ = ["wrap_angle_rad", "bearing_rad", "rot2"]


def wrap_angle_rad(angle_rad: np.ndarray | float) -> np.ndarray:
    """Wrap angles [rad] to [-pi, pi) (any shape).

    Examples
    --------
    >>> float(wrap_angle_rad(3 * np.pi / 2))
    -1.5707963267948966
    >>> float(wrap_angle_rad(np.pi))
    -3.141592653589793
    """
    a = np.asarray(angle_rad, dtype=float)
    return (a + np.pi) % (2.0 * np.pi) - np.pi


def bearing_rad(points_robot_m: np.ndarray) -> np.ndarray:
    """Bearing ``atan2(Y, X)`` [rad] of (..., 2) robot-frame points, counter-clockwise, in [-pi, pi)."""
    p = np.asarray(points_robot_m, dtype=float)
    return wrap_angle_rad(np.arctan2(p[..., 1], p[..., 0]))


def rot2(theta_rad: np.ndarray | float) -> np.ndarray:
    """Rotation matrices, shape (..., 2, 2), of angles [rad] of any shape."""
    th = np.asarray(theta_rad, dtype=float)
    c, s = np.cos(th), np.sin(th)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)
