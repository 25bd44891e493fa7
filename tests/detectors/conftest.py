"""Fixtures of the detector tests: a still textured room seen by the default camera."""

from __future__ import annotations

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
