"""Compiled twin of the front end's occlusion test (:mod:`probdet.detectors.frontend`): one loop over the rays.

The wrapper takes and returns what :func:`probdet.detectors.frontend._beside_nearer_numpy` does (see
:mod:`probdet._jit`).
"""

from __future__ import annotations

import math

import numpy as np

from probdet._jit import jit

__all__ = ["beside_nearer"]


@jit
def nearest_beside_into(r, half, out):  # pragma: no cover - compiled
    """``out[k] = min(r[k - half[k] .. k - 1], r[k + 1 .. k + half[k]])`` (n,), indices circular.

    The numpy form is :func:`probdet.detectors.frontend.circular_range_min` over the two runs.
    """
    n = r.shape[0]
    for k in range(n):
        best = np.inf
        for j in range(1, half[k] + 1):
            best = min(best, r[(k + j) % n], r[(k - j) % n])
        out[k] = best


@jit
def beside_nearer_into(boundary_uv, found, cx, cy, r_max_px, window_px, jump_px, out):  # pragma: no cover
    """Rays (R,) whose boundary ``boundary_uv`` (R, 2) [px] lies more than ``jump_px`` farther from the
    image centre (``cx``, ``cy``) than a boundary within the tracking window's angular half-width
    (``window_px`` / 2 at the boundary's radius, at least one ray); rays not ``found`` count as free to
    ``r_max_px``. The numpy form is :func:`probdet.detectors.frontend._beside_nearer_numpy`."""
    n = boundary_uv.shape[0]
    r = np.empty(n)
    half = np.empty(n, dtype=np.intp)
    for k in range(n):
        r[k] = math.hypot(boundary_uv[k, 0] - cx, boundary_uv[k, 1] - cy) if found[k] else r_max_px
        h = math.ceil(math.degrees((window_px / 2.0) / max(r[k], 1.0)) * n / 360.0)
        half[k] = min(max(h, 1), n - 1)
    near = np.empty(n)
    nearest_beside_into(r, half, near)
    for k in range(n):
        out[k] = found[k] and r[k] - near[k] > jump_px


def beside_nearer(camera, boundary_uv: np.ndarray, found: np.ndarray, window_px: float, jump_px: float) -> np.ndarray:
    """Rays (R,) beside a much nearer boundary: :func:`probdet.detectors.frontend._beside_nearer_numpy` compiled."""
    out = np.empty(found.shape[0], dtype=bool)
    beside_nearer_into(
        np.ascontiguousarray(boundary_uv, dtype=float),
        np.ascontiguousarray(found),
        camera.cx,
        camera.cy,
        camera.r_max_px,
        float(window_px),
        float(jump_px),
        out,
    )
    return out
