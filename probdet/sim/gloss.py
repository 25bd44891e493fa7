"""Reflections of ceiling lamps in a glossy floor: highlights that move with the viewer.

A polished floor mirrors the lamps above it. The highlight of a lamp at ``L`` (world, height
``L_z``) seen from the mirror focus ``C`` (height ``h``) lies where the floor reflects the view ray
toward the lamp: for a floor point ``P`` the view ray ``C -> P`` is reflected into
``d' = (P_x - C_x, P_y - C_y, +h)``; the point is lit by the lamp in proportion to how close the
lamp's direction ``l = L - P`` is to ``d'`` (a Gaussian lobe of angular width ``spread_rad``, the
floor's roughness), times Schlick's Fresnel factor, which makes grazing (far) reflections brighter.

Unlike any floor texture, the highlight is fixed to the viewer, not to the floor: as the robot
drives the highlight slides over the floor, so points on it do not move as the floor does (the
physics real glossy floors put in front of a floor-boundary detector). Highlights are added at
pixel resolution (they are smooth) on the floor's share of each pixel, before the exposure gain.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from probdet.errors import InputError

__all__ = ["Gloss", "add_highlights", "floor_view", "FRESNEL_F0"]

FRESNEL_F0 = 0.04  # reflectance of a dielectric (varnish, polished stone) at normal incidence [1]
_FRESNEL_CAP = 4.0  # the grazing gain is capped at this multiple of the normal-incidence one [1]


@dataclass(frozen=True, slots=True)
class Gloss:
    """A glossy floor's specular reflection of point lamps.

    Attributes
    ----------
    lamps_m : tuple of (x, y, z)
        Lamp positions in the world frame [m] (z above the floor).
    strength : float
        Peak brightness a lamp's highlight adds at normal incidence [grey levels].
    spread_rad : float
        Angular 1-sigma width of the specular lobe (the floor's roughness) [rad].
    """

    lamps_m: tuple[tuple[float, float, float], ...]
    strength: float
    spread_rad: float

    def __post_init__(self) -> None:
        if not self.lamps_m or any(len(p) != 3 or not p[2] > 0 for p in self.lamps_m):
            raise InputError("needs at least one lamp (x, y, z) with z > 0", where="field 'gloss.lamps_m'")
        if not (math.isfinite(self.strength) and self.strength >= 0):
            raise InputError(f"must be >= 0, got {self.strength}", where="field 'gloss.strength'")
        if not (math.isfinite(self.spread_rad) and self.spread_rad > 0):
            raise InputError(f"must be > 0, got {self.spread_rad}", where="field 'gloss.spread_rad'")


def add_highlights(
    small: np.ndarray,
    floor_xy_px: np.ndarray,
    floor_share: np.ndarray,
    gloss: Gloss,
    pose_world: np.ndarray,
    focus_robot: tuple[float, float, float],
) -> None:
    """Add the lamps' highlights to a rendered frame in place.

    Parameters
    ----------
    small : ndarray, shape (H, W, 3), float32
        The frame at pixel resolution before the exposure gain [grey levels].
    floor_xy_px : ndarray, shape (H, W, 2), float32
        Each pixel's floor point (X, Y) in the robot frame [m].
    floor_share : ndarray, shape (H, W), float32
        The share of each pixel that sees the floor (not an object or a wall) [1].
    gloss : Gloss
    pose_world : ndarray, shape (3,)
        The robot's true pose (x [m], y [m], theta [rad]) in the world frame.
    focus_robot : (float, float, float)
        The mirror focus (x, y, height) in the robot frame [m].
    """
    c, s = math.cos(pose_world[2]), math.sin(pose_world[2])
    cx, cy, h = (float(v) for v in focus_robot)
    px = floor_xy_px[..., 0]
    py = floor_xy_px[..., 1]
    ux, uy = px - cx, py - cy
    dist = np.sqrt(ux * ux + uy * uy + h * h)
    cos_i = h / dist  # cosine of the angle of incidence
    fresnel = FRESNEL_F0 + (1.0 - FRESNEL_F0) * (1.0 - cos_i) ** 5
    gain = np.minimum(fresnel / FRESNEL_F0, _FRESNEL_CAP) * floor_share
    total = np.zeros(px.shape, dtype=np.float32)
    inv_var = 1.0 / gloss.spread_rad**2
    for lx_w, ly_w, lz in gloss.lamps_m:  # a handful of lamps; each term is vectorised over pixels
        dx_w, dy_w = lx_w - pose_world[0], ly_w - pose_world[1]
        lx, ly = c * dx_w + s * dy_w, -s * dx_w + c * dy_w  # the lamp in the robot frame
        vx, vy = lx - px, ly - py
        cos_a = (ux * vx + uy * vy + h * lz) / (dist * np.sqrt(vx * vx + vy * vy + lz * lz))
        total += np.exp(-(1.0 - cos_a) * inv_var).astype(np.float32)
    small += (np.float32(gloss.strength) * gain * total)[..., None]


def floor_view(
    floor_robot: np.ndarray, on_floor_ss: np.ndarray, size: tuple[int, int]
) -> tuple[np.ndarray, np.ndarray]:
    """Per-pixel floor point and floor share from the supersampled ray table.

    Parameters
    ----------
    floor_robot : ndarray, shape (H2, W2, 2), float32
        Each supersample's floor hit in the robot frame [m].
    on_floor_ss : ndarray, shape (H2, W2), float32
        1 where the supersample sees the floor (nearest hit), else 0.
    size : (int, int)
        (W, H) of the image [px].

    Returns
    -------
    floor_xy_px : ndarray, shape (H, W, 2), float32
        The mean floor point (X, Y) [m] of each pixel's supersamples that see the floor (any value
        where none does: its share is then 0).
    floor_share : ndarray, shape (H, W), float32
        The share of each pixel's supersamples that see the floor [1].
    """
    share = cv2.resize(on_floor_ss, size, interpolation=cv2.INTER_AREA)
    # the mean floor point of the samples that see the floor (not of those an object or a wall hides)
    xy = cv2.resize(floor_robot * on_floor_ss[..., None], size, interpolation=cv2.INTER_AREA)
    xy /= np.maximum(share, np.float32(1e-6))[..., None]
    return xy, share
