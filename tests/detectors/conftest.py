"""Fixtures of the detector tests: a still textured room seen by the default camera, an image turned about the
mirror axis, and an independent reference of the grouping (union-find over neighbours in bearing)."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest


@pytest.fixture
def textured_room(camera) -> np.ndarray:
    """(240, 320, 3) uint8: a floor with 4 px texture and a wall beyond a wavy boundary 75-95 px from the centre."""
    h, w = 240, 320
    rng = np.random.default_rng(5)
    tex = np.kron(rng.normal(0, 6, (h // 4 + 1, w // 4 + 1)), np.ones((4, 4)))[:h, :w]
    v, u = np.mgrid[0:h, 0:w]
    img = np.clip(np.array([120.0, 130.0, 140.0]) + tex[..., None], 0, 255)
    wall = np.hypot(u - camera.cx, v - camera.cy) > 85 + 10 * np.cos(4 * np.arctan2(v - camera.cy, u - camera.cx))
    img[wall] = np.array([40.0, 60.0, 160.0]) + 2 * tex[wall][:, None]
    return img.astype(np.uint8)


def _reference_groups(
    pts: np.ndarray,
    scores: np.ndarray,
    *,
    max_gap_rad: float,
    min_points: int = 1,
    max_gap_m: float = 0.0,
    max_link_m: float = math.inf,
    contact_m: float = math.inf,
) -> list[tuple[float, float, float]]:
    """Per group (sorted by bearing): its contact's circular mean bearing [rad], nearest range [m] and best score.

    Neighbours in bearing (circularly) join when their bearings are within ``max_gap_rad`` or (``max_gap_m`` > 0)
    their floor points within ``max_gap_m``, and never when farther apart than ``max_link_m``; the contact is the
    members within ``contact_m`` of the group's nearest range; groups under ``min_points`` are dropped.
    """
    n = len(pts)
    bearing = np.arctan2(pts[:, 1], pts[:, 0])
    rng_m = np.hypot(pts[:, 0], pts[:, 1])
    order = list(np.argsort(bearing))
    parent = list(range(n))

    def find(i: int) -> int:
        while parent[i] != i:
            i = parent[i]
        return i

    for a, b in zip(order, order[1:] + order[:1], strict=True):
        gap = (bearing[b] - bearing[a]) % (2 * np.pi)
        dist = float(np.hypot(*(pts[b] - pts[a])))
        near = gap <= max_gap_rad or (max_gap_m > 0 and dist <= max_gap_m)
        if n > 1 and near and dist <= max_link_m:
            parent[find(a)] = find(b)
    groups: dict[int, list[int]] = {}
    for i in range(n):
        groups.setdefault(find(i), []).append(i)
    out = []
    for members in groups.values():
        if len(members) < min_points:
            continue
        m = np.array(members)
        c = m[rng_m[m] <= rng_m[m].min() + contact_m]
        mean = float(np.arctan2(np.sin(bearing[c]).sum(), np.cos(bearing[c]).sum()))
        out.append((mean, float(rng_m[m].min()), float(scores[m].max())))
    return sorted(out)


@pytest.fixture
def reference_groups():
    """:func:`_reference_groups`, the independent reference of ``group_points``."""
    return _reference_groups


def _rotate_about_axis(camera, img: np.ndarray, angle_rad: float) -> np.ndarray:
    """``img`` rotated by ``angle_rad`` (image coordinates) about the mirror axis ``(cx, cy)``, edges reflected."""
    v, u = np.mgrid[0 : img.shape[0], 0 : img.shape[1]].astype(np.float64)
    du, dv = u - camera.cx, v - camera.cy
    c, s = np.cos(-angle_rad), np.sin(-angle_rad)
    map_u = (camera.cx + c * du - s * dv).astype(np.float32)
    map_v = (camera.cy + s * du + c * dv).astype(np.float32)
    return cv2.remap(img, map_u, map_v, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)


@pytest.fixture
def rotate_about_axis():
    """:func:`_rotate_about_axis`: what a turn in place does to the image of static things."""
    return _rotate_about_axis
