"""The patch of floor known to be free in frame 0, from which the floor colours are learnt."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from probdet.camera import HyperbolicMirror

__all__ = ["FreeSpace", "free_space_pixels"]


@dataclass(frozen=True, slots=True)
class FreeSpace:
    """Floor rectangle known to be free in frame 0 (robot frame) [m]."""

    x: tuple[float, float]
    y: tuple[float, float]


def free_space_pixels(
    camera: HyperbolicMirror, x_range_m: tuple[float, float], y_range_m: tuple[float, float], shape_hw: tuple[int, int]
) -> np.ndarray:
    """Boolean mask (H, W) of annulus pixels whose floor point lies in the free rectangle (robot frame)."""
    h, w = shape_hw
    v, u = np.mgrid[0:h, 0:w]
    fp = camera.floor_point(np.stack([u.ravel(), v.ravel()], axis=1).astype(float))
    X, Y = fp.points_robot_m[:, 0], fp.points_robot_m[:, 1]
    with np.errstate(invalid="ignore"):
        inside = fp.valid & (X >= x_range_m[0]) & (X <= x_range_m[1]) & (Y >= y_range_m[0]) & (Y <= y_range_m[1])
    return inside.reshape(h, w)
