"""Compiled twins of the camera's per-point kernels (:mod:`probdet.camera`): one loop over the points.

Each ``*_into`` loop writes into arrays the caller allocates; the wrappers below it take and return
what the numpy form in :mod:`probdet.camera` does (see :mod:`probdet._jit`). Floor points (X, Y)
are in the robot frame [m], pixels (u, v) [px]; inputs C-contiguous float64.
"""

from __future__ import annotations

import math

import numpy as np

from probdet._jit import jit

__all__ = ["project_floor", "floor_point", "jacobian"]


@jit
def project_floor_into(points, mount_x, mount_y, Z, b, c, f, cx, cy, out):  # pragma: no cover - compiled
    """Pixels (N, 2) of floor points (N, 2) [m] by eq. 10; NaN where the denominator is not negative.

    The numpy form is :func:`probdet._camera_numpy._project_floor_numpy`.
    """
    k = b * b + c * c
    num = f * (b * b - c * c)
    dz = Z - c
    for i in range(points.shape[0]):
        X = points[i, 0] - mount_x
        Y = points[i, 1] - mount_y
        den = k * dz - 2.0 * b * c * math.sqrt(X * X + Y * Y + dz * dz)
        if den < 0.0:
            scale = num / den
            out[i, 0] = cx + X * scale
            out[i, 1] = cy + Y * scale
        else:
            out[i, 0] = np.nan
            out[i, 1] = np.nan


@jit
def floor_point_into(
    uv, cx, cy, gamma, xi, h, mount_x, mount_y, r_min_px, r_max_px, out, valid
):  # pragma: no cover - compiled
    """Floor points (N, 2) [m] of pixels (N, 2) (the exact inverse of eq. 10 through the unified
    model ``gamma``, ``xi``) and ``valid`` (N,): inside ``[r_min_px, r_max_px]`` and seeing the floor
    (NaN points elsewhere). The numpy form is :func:`probdet._camera_numpy._floor_point_numpy`.
    """
    inv_g2 = 1.0 / (gamma * gamma)
    rmin2, rmax2 = r_min_px * r_min_px, r_max_px * r_max_px
    for i in range(uv.shape[0]):
        x = uv[i, 0] - cx
        y = uv[i, 1] - cy
        r2 = x * x + y * y
        m2 = r2 * inv_g2
        lam = (xi + math.sqrt(1.0 + (1.0 - xi * xi) * m2)) / (1.0 + m2)
        s_down = lam - xi
        ok = r2 >= rmin2 and r2 <= rmax2 and s_down > 0.0
        valid[i] = ok
        if ok:
            k = (h / gamma) * lam / s_down
            out[i, 0] = x * k + mount_x
            out[i, 1] = y * k + mount_y
        else:
            out[i, 0] = np.nan
            out[i, 1] = np.nan


@jit
def mirror_jacobian_into(points, mount_x, mount_y, b, c, f, h, out):  # pragma: no cover - compiled
    """``J = d(u, v)/d(X, Y)`` (N, 2, 2) [px/m] of eq. 10 at floor points (N, 2) [m].

    The numpy form is :func:`probdet._camera_numpy._jacobian_numpy`.
    """
    k = b * b + c * c
    num = f * (c * c - b * b)
    for i in range(points.shape[0]):
        qx = points[i, 0] - mount_x
        qy = points[i, 1] - mount_y
        D = math.sqrt(qx * qx + qy * qy + h * h)
        den = k * h + 2.0 * b * c * D
        g = num / den
        gk = g * (2.0 * b * c) / (D * den)
        out[i, 0, 0] = g - gk * qx * qx
        out[i, 1, 1] = g - gk * qy * qy
        out[i, 0, 1] = -gk * qx * qy
        out[i, 1, 0] = out[i, 0, 1]


def project_floor(camera, points: np.ndarray) -> np.ndarray:
    """Pixels (N, 2) of floor points (N, 2) [m]: :func:`probdet._camera_numpy._project_floor_numpy` compiled."""
    out = np.empty((points.shape[0], 2))
    project_floor_into(
        np.ascontiguousarray(points, dtype=float),
        camera.mount_x,
        camera.mount_y,
        camera.Z,
        camera.b,
        camera.c,
        camera.f,
        camera.cx,
        camera.cy,
        out,
    )
    return out


def floor_point(camera, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Floor points (N, 2) [m] and valid (N,) of pixels (N, 2): :func:`probdet._camera_numpy._floor_point_numpy`
    compiled."""
    uc = camera.unified()
    pts = np.empty(uv.shape)
    valid = np.empty(uv.shape[0], dtype=bool)
    floor_point_into(
        np.ascontiguousarray(uv, dtype=float),
        camera.cx,
        camera.cy,
        uc.gamma,
        uc.xi,
        camera.h,
        camera.mount_x,
        camera.mount_y,
        camera.r_min_px,
        camera.r_max_px,
        pts,
        valid,
    )
    return pts, valid


def jacobian(camera, points: np.ndarray) -> np.ndarray:
    """``d(u, v)/d(X, Y)`` (N, 2, 2) [px/m] at floor points (N, 2) [m]: :func:`probdet._camera_numpy._jacobian_numpy`
    compiled."""
    J = np.empty((points.shape[0], 2, 2))
    mirror_jacobian_into(
        np.ascontiguousarray(points, dtype=float),
        camera.mount_x,
        camera.mount_y,
        camera.b,
        camera.c,
        camera.f,
        camera.h,
        J,
    )
    return J
