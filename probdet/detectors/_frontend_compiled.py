"""Compiled twins of the front end's kernels (:mod:`probdet.detectors.frontend`): one loop over the rays each.

``beside_nearer`` takes and returns what :func:`probdet.detectors.frontend._beside_nearer_numpy` does,
``rescan_moved`` what :func:`probdet.detectors.frontend._rescan_moved_numpy` does (see :mod:`probdet._jit`).
"""

from __future__ import annotations

import numpy as np

from probdet._jit import jit
from probdet.floor import window_rays

__all__ = ["beside_nearer", "rescan_moved"]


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
def beside_nearer_into(r, half, found, jump_px, out):  # pragma: no cover - compiled
    """Rays (R,) ``found`` whose boundary radius ``r`` (R,) [px] exceeds by more than ``jump_px`` the
    nearest of the ``half`` (R,) rays on either side (:func:`probdet.floor.window_rays`). The numpy
    form is :func:`probdet.detectors.frontend._beside_nearer_numpy`."""
    n = r.shape[0]
    near = np.empty(n)
    nearest_beside_into(r, half, near)
    for k in range(n):
        out[k] = found[k] and r[k] - near[k] > jump_px


def beside_nearer(camera, boundary_uv: np.ndarray, found: np.ndarray, window_px: float, jump_px: float) -> np.ndarray:
    """Rays (R,) beside a much nearer boundary: :func:`probdet.detectors.frontend._beside_nearer_numpy` compiled.

    The radii and the window's reach in rays come from their numpy forms (one pass over the rays);
    the nearest boundary beside each ray is the compiled loop.
    """
    found = np.ascontiguousarray(found, dtype=bool)
    r = np.where(found, np.hypot(boundary_uv[:, 0] - camera.cx, boundary_uv[:, 1] - camera.cy), camera.floor_r_max_px)
    out = np.empty(found.shape[0], dtype=bool)
    beside_nearer_into(r, window_rays(r, window_px, r.size), found, float(jump_px), out)
    return out


@jit
def rescan_moved_into(dist, moved, thresholds, p, changed, first, found):  # pragma: no cover - compiled
    """Sets ``dist`` (R, S) to 255 where ``moved``; writes each changed ray's index, its first run of
    ``p`` samples at or over its threshold and whether there is one; returns the count of changed rays."""
    R, S = dist.shape
    n = 0
    for r in range(R):
        hit = False
        for j in range(S):
            if moved[r, j]:
                dist[r, j] = 255
                hit = True
        if not hit:
            continue
        run = 0
        at = -1
        for j in range(S):
            run = run + 1 if dist[r, j] >= thresholds[r] else 0
            if run == p:
                at = j - p + 1
                break
        changed[n] = r
        first[n] = max(at, 0)
        found[n] = at >= 0
        n += 1
    return n


def rescan_moved(dist, moved, thresholds, p):
    """:func:`probdet.detectors.frontend._rescan_moved_numpy` compiled: the same arrays."""
    out = np.array(dist, dtype=np.uint8, order="C")  # a copy: the caller's codes are kept
    R = out.shape[0]
    changed = np.empty(R, dtype=np.intp)
    first = np.empty(R, dtype=np.intp)
    found = np.empty(R, dtype=bool)
    n = rescan_moved_into(out, np.ascontiguousarray(moved), np.ascontiguousarray(thresholds), int(p), changed, first,
                          found)  # fmt: skip
    return out, changed[:n], first[:n], found[:n]
