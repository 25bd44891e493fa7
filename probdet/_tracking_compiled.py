"""Compiled twins of the tracker's per-point kernels (:mod:`probdet.tracking`): one loop over the points.

The wrappers take and return what the numpy forms in :mod:`probdet.tracking` do (see
:mod:`probdet._jit`). Gradient matrices are (Gxx, Gxy, Gyy) [grey levels^2 / px^2]; images uint8.
"""

from __future__ import annotations

import numpy as np

from probdet._jit import jit

__all__ = ["as_pixels", "window_tensor", "window_moments"]


@jit
def window_tensor_into(gray, u, v, windows, out):  # pragma: no cover - compiled
    """Gradient matrices (N, 3) of windows of side ``windows`` (N,) centred at integer pixels ``u``, ``v`` (N,).

    Central differences with the image's edges replicated, summed over the window; ``gray`` (H, W)
    uint8. The numpy form is :func:`probdet.tracking._window_tensor_numpy`.
    """
    h, w = gray.shape
    for k in range(u.shape[0]):
        window = windows[k]
        half = window // 2
        sxx = 0.0
        sxy = 0.0
        syy = 0.0
        u0, v0 = u[k] - half, v[k] - half  # the window's first column and row
        if u0 >= 1 and v0 >= 1 and u0 + window < w and v0 + window < h:  # inside: no clamping
            ixx = 0  # exact integer sums (at most 225 * 255^2 per window at the default size)
            ixy = 0
            iyy = 0
            for y in range(v0, v0 + window):
                for x in range(u0, u0 + window):
                    ix = np.int64(gray[y, x + 1]) - np.int64(gray[y, x - 1])
                    iy = np.int64(gray[y + 1, x]) - np.int64(gray[y - 1, x])
                    ixx += ix * ix
                    ixy += ix * iy
                    iyy += iy * iy
            sxx, sxy, syy = float(ixx), float(ixy), float(iyy)
            out[k, 0] = 0.25 * sxx
            out[k, 1] = 0.25 * sxy
            out[k, 2] = 0.25 * syy
            continue
        for dy in range(-half, window - half):
            y0 = v[k] + dy  # every coordinate clamped on its own: the replicated border
            y, ym, yp = min(max(y0, 0), h - 1), min(max(y0 - 1, 0), h - 1), min(max(y0 + 1, 0), h - 1)
            for dx in range(-half, window - half):
                x0 = u[k] + dx
                x, xm, xp = min(max(x0, 0), w - 1), min(max(x0 - 1, 0), w - 1), min(max(x0 + 1, 0), w - 1)
                ix = float(gray[y, xp]) - float(gray[y, xm])
                iy = float(gray[yp, x]) - float(gray[ym, x])
                sxx += ix * ix
                sxy += ix * iy
                syy += iy * iy
        out[k, 0] = 0.25 * sxx
        out[k, 1] = 0.25 * sxy
        out[k, 2] = 0.25 * syy


@jit
def window_moments_into(gray, u, v, cu, cv, windows, out):  # pragma: no cover - compiled
    """First moments (N, 2, 3) of the gradient matrices of windows of side ``windows`` (N,) centred at
    integer pixels ``u``, ``v`` (N,), about the sub-pixel centres ``cu``, ``cv`` (N,).

    Central differences with the image's edges replicated (each coordinate clamped on its own), as
    :func:`window_tensor_into`. The numpy form is :func:`probdet.tracking._window_moments_numpy`.
    """
    h, w = gray.shape
    for k in range(u.shape[0]):
        window = windows[k]
        half = window // 2
        for i in range(2):
            for j in range(3):
                out[k, i, j] = 0.0
        for dy in range(-half, window - half):
            y0 = v[k] + dy
            y, ym, yp = min(max(y0, 0), h - 1), min(max(y0 - 1, 0), h - 1), min(max(y0 + 1, 0), h - 1)
            ov = y0 - cv[k]
            for dx in range(-half, window - half):
                x0 = u[k] + dx
                x, xm, xp = min(max(x0, 0), w - 1), min(max(x0 - 1, 0), w - 1), min(max(x0 + 1, 0), w - 1)
                ou = x0 - cu[k]
                ix = 0.5 * (float(gray[y, xp]) - float(gray[y, xm]))
                iy = 0.5 * (float(gray[yp, x]) - float(gray[ym, x]))
                gxx, gxy, gyy = ix * ix, ix * iy, iy * iy
                out[k, 0, 0] += gxx * ou
                out[k, 0, 1] += gxy * ou
                out[k, 0, 2] += gyy * ou
                out[k, 1, 0] += gxx * ov
                out[k, 1, 1] += gxy * ov
                out[k, 1, 2] += gyy * ov


@jit
def _as_pixels_into(uv, h, w, u, v):  # pragma: no cover - compiled
    for i in range(uv.shape[0]):
        x, y = uv[i, 0], uv[i, 1]
        u[i] = int(min(max(np.rint(x if x == x else 0.0), 0.0), w - 1.0))
        v[i] = int(min(max(np.rint(y if y == y else 0.0), 0.0), h - 1.0))


def as_pixels(pixels_uv: np.ndarray, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Integer window centres (u, v), each (N,) intp: :func:`probdet.tracking._as_pixels_numpy` compiled."""
    h, w = shape
    u, v = np.empty(pixels_uv.shape[0], dtype=np.intp), np.empty(pixels_uv.shape[0], dtype=np.intp)
    _as_pixels_into(np.ascontiguousarray(pixels_uv, dtype=np.float64), h, w, u, v)
    return u, v


def window_tensor(gray: np.ndarray, pixels_uv: np.ndarray, window_px: int | np.ndarray) -> np.ndarray:
    """Gradient matrices (N, 3): :func:`probdet.tracking._window_tensor_numpy` compiled."""
    n = pixels_uv.shape[0]
    u, v = as_pixels(pixels_uv, gray.shape)
    out = np.empty((n, 3))
    window_tensor_into(
        np.ascontiguousarray(gray, dtype=np.uint8),
        u,
        v,
        np.ascontiguousarray(np.broadcast_to(np.intp(window_px), (n,))),
        out,
    )
    return out


def window_moments(gray: np.ndarray, pixels_uv: np.ndarray, window_px: int | np.ndarray) -> np.ndarray:
    """First moments (N, 2, 3): :func:`probdet.tracking._window_moments_numpy` compiled."""
    n = pixels_uv.shape[0]
    u, v = as_pixels(pixels_uv, gray.shape)
    centre = np.nan_to_num(np.ascontiguousarray(pixels_uv, dtype=np.float64))
    out = np.empty((n, 2, 3))
    window_moments_into(
        np.ascontiguousarray(gray, dtype=np.uint8),
        u,
        v,
        np.ascontiguousarray(centre[:, 0]),
        np.ascontiguousarray(centre[:, 1]),
        np.ascontiguousarray(np.broadcast_to(np.intp(window_px), (n,))),
        out,
    )
    return out
