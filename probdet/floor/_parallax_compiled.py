"""Compiled twins of the floor-motion test's kernels (:mod:`probdet.floor.parallax`): one loop each.

Each takes and returns what its numpy form in :mod:`probdet.floor.parallax` does (see
:mod:`probdet._jit`): ``residuals`` as ``_residuals_numpy``, ``pair_residuals`` as
``_pair_residuals_numpy``, ``beside_failing`` as ``_beside_failing_numpy``, ``mark`` as
``_mark_numpy`` and ``flat_median`` as ``_flat_median_numpy``.
"""

from __future__ import annotations

import math

import numpy as np

from probdet._jit import jit

__all__ = ["residuals", "pair_residuals", "beside_failing", "mark", "flat_median"]


@jit
def _corner(h, w, u, v):  # pragma: no cover - compiled
    """The top-left pixel (iu, iv) of the four around (u, v) in an (h, w) image, clamped to it, and the
    fractional offsets (al along u, be along v) (``parallax._corners`` for one point)."""
    uc = min(max(u, 0.0), w - 1.0)
    vc = min(max(v, 0.0), h - 1.0)
    iu = min(int(math.floor(uc)), w - 2)
    iv = min(int(math.floor(vc)), h - 2)
    return iu, iv, uc - iu, vc - iv


@jit
def _bilinear_slope(img, u, v):  # pragma: no cover - compiled
    """``img`` (H, W) at pixel (u, v), bilinear and clamped to the image, and its slopes along u and v
    (``parallax._bilinear_slope`` for one point)."""
    iu, iv, al, be = _corner(img.shape[0], img.shape[1], u, v)
    q00, q01 = float(img[iv, iu]), float(img[iv, iu + 1])
    q10, q11 = float(img[iv + 1, iu]), float(img[iv + 1, iu + 1])
    top, bottom = q00 + (q01 - q00) * al, q10 + (q11 - q10) * al
    return top + (bottom - top) * be, (q01 - q00) * (1.0 - be) + (q11 - q10) * be, bottom - top


@jit(inline=True)
def _step_constants(motion, mirror):  # pragma: no cover - compiled
    """What eq. 12 inverted and eq. 10 take for every sample of a step: (dx, dy, cos, sin, mount_x, mount_y,
    Z - c, b^2 + c^2, 2 b c, f (b^2 - c^2))."""
    b, cc = mirror[3], mirror[4]
    return (motion[0], motion[1], math.cos(motion[2]), math.sin(motion[2]), mirror[0], mirror[1], mirror[2] - cc,
            b * b + cc * cc, 2.0 * b * cc, mirror[5] * (b * b - cc * cc))  # fmt: skip


@jit(inline=True)
def _previous_offset(px, py, k):  # pragma: no cover - compiled
    """The previous frame's pixel, less the image centre [px], of the floor point (px, py) [m] of this
    frame (eq. 12 inverted, then eq. 10), with the constants ``k`` of :func:`_step_constants`; NaN where
    there is no floor point (px NaN) or no image of it."""
    dx, dy, c, s, mx, my, dz, k2, two_bc, num = k
    x1, y1 = px - dx, py - dy
    X = c * x1 + s * y1 - mx
    Y = -s * x1 + c * y1 - my
    den = k2 * dz - two_bc * math.sqrt(X * X + Y * Y + dz * dz)
    g = num / den if den < 0.0 else math.nan
    return X * g, Y * g


@jit(inline=True)
def _put_residual(r, j, ou, ov, cx, cy, lo2, hi2, map_u, map_v, gray, prev_gray, gain, a0, a1, n, rows, cols, uv0, e,
                  spread2):  # pragma: no cover - compiled  # fmt: skip
    """Writes sample (r, j)'s residual at index ``n`` when the previous frame imaged its floor point
    (offset (ou, ov) [px] from the centre (cx, cy), within the annulus ``lo2 .. hi2`` [px^2]); returns
    the next index."""
    u0, v0 = cx + ou, cy + ov
    q = (u0 - cx) * (u0 - cx) + (v0 - cy) * (v0 - cy)
    if not (q >= lo2 and q <= hi2):  # also NaN: no floor point, or no image of it
        return n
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
    return n + 1


@jit
def residuals_into(
    points_m, floor_until, rays, step, map_u, map_v, motion, mirror, lo_px, hi_px, gray, prev_gray, gain, align_px,
    align_frac, rows, cols, uv0, e, spread2,
):  # pragma: no cover - compiled  # fmt: skip
    """Writes the tested samples' rows, cols, previous pixels, residuals and spreads; returns their count.

    One ray at a time, in two loops: the projections of its samples first (arithmetic only, into a
    buffer that stays in the cache), then the reads of the images at them, whose addresses are then
    known ahead instead of waiting on each projection's square root and division.
    """
    k = _step_constants(motion, mirror)
    cx, cy = mirror[6], mirror[7]
    lo2, hi2 = lo_px * lo_px, hi_px * hi_px
    a0, a1 = align_px * align_px, align_frac * align_frac
    S = points_m.shape[1]
    off_u = np.empty(S)  # the previous pixel of each sample of the ray, less the image centre [px]
    off_v = np.empty(S)
    n = 0
    for r in rays:
        m = min(floor_until[r], S)
        for j in range(0, m, step):
            off_u[j], off_v[j] = _previous_offset(points_m[r, j, 0], points_m[r, j, 1], k)
        for j in range(0, m, step):
            n = _put_residual(r, j, off_u[j], off_v[j], cx, cy, lo2, hi2, map_u, map_v, gray, prev_gray, gain, a0, a1,
                              n, rows, cols, uv0, e, spread2)  # fmt: skip
    return n


def residuals(
    points_m, floor_until, rays, step, map_u, map_v, motion, mirror, lo_px, hi_px, gray, prev_gray, gain, align_px,
    align_frac,
):  # fmt: skip
    """``parallax._residuals_numpy`` compiled: the same arrays, in the same (ray, sample) order."""
    out = _outputs(rays.shape[0] * ((points_m.shape[1] + step - 1) // step))
    n = residuals_into(
        points_m, floor_until, np.ascontiguousarray(rays, dtype=np.intp), step, map_u, map_v, motion, mirror, lo_px,
        hi_px, gray, prev_gray, gain, align_px, align_frac, *out,
    )  # fmt: skip
    return tuple(a[:n] for a in out)


def _outputs(m: int) -> tuple[np.ndarray, ...]:
    """Room for ``m`` tested samples: rows, cols (m,) intp, previous pixels (m, 2), residuals and spreads (m,)."""
    return np.empty(m, dtype=np.intp), np.empty(m, dtype=np.intp), np.empty((m, 2)), np.empty(m), np.empty(m)


@jit
def pair_residuals_into(
    points_m, rows_in, cols_in, map_u, map_v, motion, mirror, lo_px, hi_px, gray, prev_gray, gain, align_px,
    align_frac, rows, cols, uv0, e, spread2,
):  # pragma: no cover - compiled  # fmt: skip
    """:func:`residuals_into` for the listed samples (``rows_in``, ``cols_in``), one at a time."""
    k = _step_constants(motion, mirror)
    cx, cy = mirror[6], mirror[7]
    lo2, hi2 = lo_px * lo_px, hi_px * hi_px
    a0, a1 = align_px * align_px, align_frac * align_frac
    n = 0
    for i in range(rows_in.shape[0]):
        r, j = rows_in[i], cols_in[i]
        ou, ov = _previous_offset(points_m[r, j, 0], points_m[r, j, 1], k)
        n = _put_residual(r, j, ou, ov, cx, cy, lo2, hi2, map_u, map_v, gray, prev_gray, gain, a0, a1, n, rows, cols,
                          uv0, e, spread2)  # fmt: skip
    return n


def pair_residuals(
    points_m, rows_in, cols_in, map_u, map_v, motion, mirror, lo_px, hi_px, gray, prev_gray, gain, align_px,
    align_frac,
):  # fmt: skip
    """``parallax._pair_residuals_numpy`` compiled: the same arrays, in the listed order."""
    rows_in = np.ascontiguousarray(rows_in, dtype=np.intp)
    cols_in = np.ascontiguousarray(cols_in, dtype=np.intp)
    out = _outputs(rows_in.shape[0])
    n = pair_residuals_into(
        points_m, rows_in, cols_in, map_u, map_v, motion, mirror, lo_px, hi_px, gray, prev_gray, gain, align_px,
        align_frac, *out,
    )  # fmt: skip
    return tuple(a[:n] for a in out)


@jit
def _beside_failing_into(out, floor_until, step, rows, cols):  # pragma: no cover - compiled
    """Writes the untested samples within ``step - 1`` of a failing one, ray by ray; returns their count."""
    S = out.shape[1]
    n = 0
    for r in range(out.shape[0]):
        m = min(floor_until[r], S)
        last = -1  # the last sample written on this ray (each once, in order)
        for t in range(0, m, step):  # the tested samples; most rays have no failing one
            if not out[r, t]:
                continue
            for j in range(max(t - step + 1, last + 1, 0), min(t + step, m)):
                if j != t:  # the only tested sample within a step of t
                    rows[n] = r
                    cols[n] = j
                    n += 1
                last = j
    return n


def beside_failing(out, floor_until, step):
    """``parallax._beside_failing_numpy`` compiled: the same indices, in the same order."""
    rows = np.empty(out.size, dtype=np.intp)
    cols = np.empty(out.size, dtype=np.intp)
    n = _beside_failing_into(out, np.ascontiguousarray(floor_until, dtype=np.intp), step, rows, cols)
    return rows[:n], cols[:n]


@jit
def _channel(img, iu, iv, al, be, ch):  # pragma: no cover - compiled
    """Channel ``ch`` of ``img`` (H, W, C), bilinear from corner (iv, iu) at offsets (al, be)."""
    q00, q01 = float(img[iv, iu, ch]), float(img[iv, iu + 1, ch])
    q10, q11 = float(img[iv + 1, iu, ch]), float(img[iv + 1, iu + 1, ch])
    top, bottom = q00 + (q01 - q00) * al, q10 + (q11 - q10) * al
    return top + (bottom - top) * be


@jit
def _bilinear_colour(img, u, v):  # pragma: no cover - compiled
    """``img`` (H, W, 3) at pixel (u, v), bilinear and clamped to the image (``parallax.bilinear`` for
    one point), as three floats."""
    iu, iv, al, be = _corner(img.shape[0], img.shape[1], u, v)
    return _channel(img, iu, iv, al, be, 0), _channel(img, iu, iv, al, be, 1), _channel(img, iu, iv, al, be, 2)


@jit
def mark(
    rows, cols, uv0, e, spread2, map_u, map_v, bgr, prev_bgr, gain, noise_var, threshold, ratio_max, darkest,
    shade_gate, out,
):  # pragma: no cover - compiled  # fmt: skip
    """``parallax._mark_numpy`` compiled: sets ``out[r, j]`` where a tested sample fails the gate and is no
    change of light."""
    for n in range(rows.shape[0]):
        var = noise_var + spread2[n]
        if not e[n] * e[n] > threshold * var:
            continue
        r, j = rows[n], cols[n]
        a0, a1, a2 = _bilinear_colour(bgr, float(map_u[r, j]), float(map_v[r, j]))
        b0, b1, b2 = _bilinear_colour(prev_bgr, uv0[n, 0], uv0[n, 1])
        b0, b1, b2 = b0 * gain, b1 * gain, b2 * gain
        bb = max(b0 * b0 + b1 * b1 + b2 * b2, 1.0)
        k = (a0 * b0 + a1 * b1 + a2 * b2) / bb
        across = (a0 * a0 + a1 * a1 + a2 * a2) - k * k * bb
        if k > darkest and k <= ratio_max and across < shade_gate * var:
            continue  # the previous colour under another light
        out[r, j] = True


_BIN_GREY = 16.0  # bins of the residual's size per grey level, for the median's histogram [1/grey level]
_BINS = 1024  # bins up to 64 grey levels, then one that holds every larger residual, then the steep samples'


@jit
def _rank_value(e, bins, counts, k):  # pragma: no cover - compiled
    """The ``k``-th smallest ``e^2`` (from 0) over the samples of ``bins`` (N,) below ``_BINS + 1``, whose
    histogram is ``counts``: the bin that holds rank ``k``, then only that bin's values, sorted."""
    below = 0
    at = 0
    while below + counts[at] <= k:
        below += counts[at]
        at += 1
    buf = np.empty(counts[at])
    m = 0
    for i in range(e.shape[0]):
        if bins[i] == at:
            buf[m] = e[i] * e[i]
            m += 1
    buf.sort()
    return buf[k - below]


@jit
def flat_median(e, spread2):  # pragma: no cover - compiled
    """``parallax._flat_median_numpy`` compiled: the median of ``e^2`` where ``spread2 < 1``, and the count.

    Exact, in linear time: the order of ``e^2`` is that of ``|e|``, so a histogram of ``|e|`` finds the
    bin of each middle rank, and only that bin's values are sorted (a selection over all of them costs
    about as much as the residuals themselves).
    """
    N = e.shape[0]
    bins = np.empty(N, dtype=np.int32)
    nan = False
    for i in range(N):  # the steep samples go to a bin of their own
        a = abs(e[i]) * _BIN_GREY
        flat = spread2[i] < 1.0
        nan |= flat and a != a
        at = int(a) if a < _BINS else _BINS  # also inf and NaN: past the last grey bin
        bins[i] = at if flat else _BINS + 1
    counts = np.zeros(_BINS + 2, dtype=np.int64)
    for i in range(N):
        counts[bins[i]] += 1
    n = N - counts[_BINS + 1]
    if n == 0:
        return 0.0, 0
    if nan:  # as np.median: NaN in, NaN out
        return math.nan, n
    lo = _rank_value(e, bins, counts, (n - 1) // 2)
    hi = lo if n % 2 else _rank_value(e, bins, counts, n // 2)
    return 0.5 * (lo + hi), n
