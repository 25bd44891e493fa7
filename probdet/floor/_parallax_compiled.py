"""Compiled twin of the floor-motion test's per-sample kernel (:mod:`probdet.floor.parallax`): one loop.

It takes and returns what ``parallax._residuals_numpy`` does (see :mod:`probdet._jit`).
"""

from __future__ import annotations

import math

import numpy as np

from probdet._jit import jit

__all__ = ["residuals"]


@jit
def _bilinear_slope(img, u, v):  # pragma: no cover - compiled
    """``img`` (H, W) at pixel (u, v), bilinear and clamped to the image, and its slopes along u and v
    (``parallax._bilinear_slope`` for one point)."""
    h, w = img.shape
    uc = min(max(u, 0.0), w - 1.0)
    vc = min(max(v, 0.0), h - 1.0)
    iu = min(int(math.floor(uc)), w - 2)
    iv = min(int(math.floor(vc)), h - 2)
    al, be = uc - iu, vc - iv
    q00, q01 = float(img[iv, iu]), float(img[iv, iu + 1])
    q10, q11 = float(img[iv + 1, iu]), float(img[iv + 1, iu + 1])
    top, bottom = q00 + (q01 - q00) * al, q10 + (q11 - q10) * al
    return top + (bottom - top) * be, (q01 - q00) * (1.0 - be) + (q11 - q10) * be, bottom - top


@jit
def residuals_into(
    points_m, floor_until, map_u, map_v, motion, mirror, lo_px, hi_px, gray, prev_gray, gain, align_px, align_frac,
    rows, cols, uv0, e, spread2,
):  # pragma: no cover - compiled  # fmt: skip
    """Writes the tested samples' rows, cols, previous pixels, residuals and spreads; returns their count."""
    dx, dy, dth = motion[0], motion[1], motion[2]
    c, s = math.cos(dth), math.sin(dth)
    mx, my, Z, b, cc, f, cx, cy = mirror[0], mirror[1], mirror[2], mirror[3], mirror[4], mirror[5], mirror[6], mirror[7]
    dz = Z - cc
    k2 = b * b + cc * cc
    num = f * (b * b - cc * cc)
    lo2, hi2 = lo_px * lo_px, hi_px * hi_px
    a0 = align_px * align_px
    a1 = align_frac * align_frac
    n = 0
    for r in range(points_m.shape[0]):
        for j in range(min(floor_until[r], points_m.shape[1])):
            px, py = points_m[r, j, 0], points_m[r, j, 1]
            if not math.isfinite(px):
                continue
            x1, y1 = px - dx, py - dy
            X = c * x1 + s * y1 - mx
            Y = -s * x1 + c * y1 - my
            den = k2 * dz - 2.0 * b * cc * math.sqrt(X * X + Y * Y + dz * dz)
            if not den < 0.0:
                continue
            u0 = cx + X * (num / den)
            v0 = cy + Y * (num / den)
            q = (u0 - cx) * (u0 - cx) + (v0 - cy) * (v0 - cy)
            if q < lo2 or q > hi2:
                continue
            g0, du, dv = _bilinear_slope(prev_gray, u0, v0)  # the previous grey level and its slope
            u1, v1 = float(map_u[r, j]), float(map_v[r, j])
            g1, _, _ = _bilinear_slope(gray, u1, v1)  # the current grey level at the sample
            rows[n] = r
            cols[n] = j
            uv0[n, 0] = u0
            uv0[n, 1] = v0
            e[n] = g1 - gain * g0
            d2 = (u1 - u0) * (u1 - u0) + (v1 - v0) * (v1 - v0)
            spread2[n] = gain * gain * (du * du + dv * dv) * (a0 + a1 * d2)
            n += 1
    return n


def residuals(
    points_m, floor_until, map_u, map_v, motion, mirror, lo_px, hi_px, gray, prev_gray, gain, align_px, align_frac
):
    """``parallax._residuals_numpy`` compiled: the same arrays, in the same (ray, sample) order."""
    m = points_m.shape[0] * points_m.shape[1]
    rows = np.empty(m, dtype=np.intp)
    cols = np.empty(m, dtype=np.intp)
    uv0 = np.empty((m, 2))
    e = np.empty(m)
    spread2 = np.empty(m)
    n = residuals_into(
        points_m, floor_until, map_u, map_v, motion, mirror, lo_px, hi_px, gray, prev_gray, gain, align_px,
        align_frac, rows, cols, uv0, e, spread2,
    )  # fmt: skip
    return rows[:n], cols[:n], uv0[:n], e[:n], spread2[:n]
