"""Per-point camera kernels of :mod:`probdet.camera` in numpy, and each one's dispatch to its compiled twin.

The numpy forms take the camera (a :class:`probdet.camera.HyperbolicMirror`) and arrays; the compiled twins
are in :mod:`probdet._camera_compiled`. Floor points (X, Y) are in the robot frame [m], pixels (u, v) [px].
"""

from __future__ import annotations

import numpy as np

from probdet import _camera_compiled
from probdet._jit import twin

__all__: list[str] = []


# ---------------------------------------------------------------- per-point kernels: numpy forms and dispatch
def _project_mirror(p: np.ndarray, b: float, c: float, f: float, cx: float, cy: float) -> np.ndarray:
    """Pixels (N, 2) of points (N, 3) in mirror coordinates [m] by eq. 10; NaN where not imaged."""
    X, Y, Zm = p[:, 0], p[:, 1], p[:, 2]
    dz = Zm - c
    den = (b * b + c * c) * dz - 2.0 * b * c * np.sqrt(X * X + Y * Y + dz * dz)
    with np.errstate(divide="ignore", invalid="ignore"):
        scale = np.where(den < 0.0, f * (b * b - c * c) / den, np.nan)
    return np.stack([cx + X * scale, cy + Y * scale], axis=1)


def _project_floor_numpy(camera, points: np.ndarray) -> np.ndarray:
    """Pixels (N, 2) [px] of floor points (N, 2) in the robot frame [m]: :meth:`HyperbolicMirror.project`."""
    return _project_mirror(camera._to_mirror(points), camera.b, camera.c, camera.f, camera.cx, camera.cy)


def _floor_point_numpy(camera, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Floor points (N, 2) [m] (NaN where not valid) and valid (N,) of pixels (N, 2) [px]:
    :meth:`HyperbolicMirror.floor_point`."""
    uc = camera.unified()
    x = uv[:, 0] - camera.cx
    y = uv[:, 1] - camera.cy
    r2 = x * x + y * y
    # range_m's closed form with R / r folded in: R / r = h lam / (gamma (lam - xi)), finite at r = 0
    m2 = r2 * (1.0 / (uc.gamma * uc.gamma))
    lam = (uc.xi + np.sqrt(1.0 + (1.0 - uc.xi * uc.xi) * m2)) / (1.0 + m2)
    s_down = lam - uc.xi
    with np.errstate(invalid="ignore"):
        valid = (r2 >= camera.r_min_px * camera.r_min_px) & (r2 <= camera.r_max_px * camera.r_max_px) & (s_down > 0.0)
    with np.errstate(divide="ignore", invalid="ignore"):
        k = (camera.h / uc.gamma) * lam / s_down
    pts = np.stack([x * k + camera.mount_x, y * k + camera.mount_y], axis=1)
    pts[~valid] = np.nan
    return pts, valid


def _jacobian_numpy(camera, p: np.ndarray) -> np.ndarray:
    """``d(u, v)/d(X, Y)`` (N, 2, 2) [px/m] at floor points (N, 2) [m]: :meth:`HyperbolicMirror.jacobian`."""
    q = p - camera.mount
    b, c, h = camera.b, camera.c, camera.h
    qx, qy = q[:, 0], q[:, 1]
    D = np.sqrt(qx * qx + qy * qy + h * h)
    den = (b * b + c * c) * h + 2.0 * b * c * D
    g = camera.f * (c * c - b * b) / den
    gk = g * (2.0 * b * c) / (D * den)
    J = np.empty((q.shape[0], 2, 2))
    J[:, 0, 0] = g - gk * qx * qx
    J[:, 1, 1] = g - gk * qy * qy
    J[:, 0, 1] = J[:, 1, 0] = -gk * qx * qy
    return J


# each kernel's one dispatch point (probdet._jit): the compiled twin with Numba, else the numpy form
_project_floor = twin(_camera_compiled.project_floor, _project_floor_numpy)
_floor_point = twin(_camera_compiled.floor_point, _floor_point_numpy)
_jacobian = twin(_camera_compiled.jacobian, _jacobian_numpy)
