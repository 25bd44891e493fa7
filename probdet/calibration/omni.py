"""The unified central catadioptric model with lens distortion (Mei and Rives 2007; OpenCV omnidir).

A point ``p = (x, y, z)`` in the camera frame [m] goes onto the unit sphere, ``s = p / |p|``,
then onto the normalised plane of a virtual perspective camera shifted by ``xi`` along z,
``m = (s_x, s_y) / (s_z + xi)``; radial (k1, k2) and tangential (p1, p2) distortion act there,

    m_d = m (1 + k1 r^2 + k2 r^4) + (2 p1 m_x m_y + p2 (r^2 + 2 m_x^2), p1 (r^2 + 2 m_y^2) + 2 p2 m_x m_y),

with ``r^2 = |m|^2``, and the pixel is ``u = gamma_x m_d,x + cx``, ``v = gamma_y m_d,y + cy`` (no
skew). This is OpenCV omnidir's model (``K = [[gamma_x, 0, cx], [0, gamma_y, cy], [0, 0, 1]]``,
``D = (k1, k2, p1, p2)``) and GTSAM's ``Cal3Unified``. Without distortion and with
``gamma_x = gamma_y`` it is exactly probdet's hyperbolic mirror (:class:`probdet.camera.UnifiedCamera`;
docs/camera.md). Unlike a pinhole chain, it images points behind the camera plane (``s_z < 0``)
as long as ``s_z + xi > 0``: wide mirrors see beyond the horizon.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from probdet.camera import UnifiedCamera
from probdet.errors import InputError, check_shape

__all__ = ["OmniIntrinsics", "INTRINSIC_NAMES", "project_omni", "lift_to_sphere"]

INTRINSIC_NAMES: tuple[str, ...] = ("xi", "gamma_x", "gamma_y", "cx", "cy", "k1", "k2", "p1", "p2")


@dataclass(frozen=True, slots=True)
class OmniIntrinsics:
    """Intrinsics of the unified model with distortion (or their standard deviations).

    Examples
    --------
    >>> k = OmniIntrinsics(xi=0.9, gamma_x=300.0, gamma_y=300.0, cx=320.0, cy=240.0)
    >>> k.to_unified()
    UnifiedCamera(xi=0.9, gamma=300.0, cx=320.0, cy=240.0)
    >>> np.round(project_omni(k, np.array([[0.0, 0.0, 1.0]])), 9)
    array([[320., 240.]])
    """

    xi: float  # sphere shift [1]: 1 parabolic mirror, 0 < xi < 1 hyperbolic, 0 pinhole
    gamma_x: float  # generalised focal length along u [px]
    gamma_y: float  # generalised focal length along v [px]
    cx: float  # principal point column [px]
    cy: float  # principal point row [px]
    k1: float = 0.0  # radial distortion, r^2 term [1]
    k2: float = 0.0  # radial distortion, r^4 term [1]
    p1: float = 0.0  # tangential distortion [1]
    p2: float = 0.0  # tangential distortion [1]

    def __post_init__(self) -> None:
        for fld in fields(self):
            v = getattr(self, fld.name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise InputError(f"{fld.name} must be a finite number, got {v!r}")

    @classmethod
    def from_array(cls, values: np.ndarray) -> OmniIntrinsics:
        """From a (9,) array in the order of :data:`INTRINSIC_NAMES`."""
        v = np.asarray(values, dtype=float)
        check_shape(v, "(9)", name="values")
        return cls(*(float(x) for x in v))

    def to_array(self) -> np.ndarray:
        """(9,) array in the order of :data:`INTRINSIC_NAMES`."""
        return np.array([getattr(self, name) for name in INTRINSIC_NAMES])

    @property
    def distortion(self) -> tuple[float, float, float, float]:
        """(k1, k2, p1, p2), OpenCV omnidir's ``D``."""
        return (self.k1, self.k2, self.p1, self.p2)

    def to_unified(self) -> UnifiedCamera:
        """The distortion-free, one-focal-length model probdet's mirror is; refused otherwise."""
        if any(self.distortion):
            raise InputError(
                f"the intrinsics have lens distortion {self.distortion}: the unified "
                "mirror model has none (calibrate with distortion 'none')"
            )
        if abs(self.gamma_x - self.gamma_y) > 1e-6 * abs(self.gamma_x):
            raise InputError(
                f"gamma_x = {self.gamma_x} and gamma_y = {self.gamma_y} differ: the "
                "mirror model has one focal length (calibrate with focal 'single')"
            )
        return UnifiedCamera(xi=self.xi, gamma=self.gamma_x, cx=self.cx, cy=self.cy)


def _normalised(p: np.ndarray, xi: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """m (N, 2), D = z + xi |p| (N,) and |p| (N,) of camera-frame points p (N, 3)."""
    rho = np.linalg.norm(p, axis=1)
    D = p[:, 2] + xi * rho
    with np.errstate(divide="ignore", invalid="ignore"):
        m = np.where(D[:, None] > 0.0, p[:, :2] / D[:, None], np.nan)
    return m, D, rho


def _distort(m: np.ndarray, k: np.ndarray) -> np.ndarray:
    k1, k2, p1, p2 = k
    x, y = m[:, 0], m[:, 1]
    r2 = x * x + y * y
    radial = 1.0 + k1 * r2 + k2 * r2 * r2
    return np.stack(
        [
            x * radial + 2.0 * p1 * x * y + p2 * (r2 + 2.0 * x * x),
            y * radial + p1 * (r2 + 2.0 * y * y) + 2.0 * p2 * x * y,
        ],
        axis=1,
    )


def project_omni(intrinsics: OmniIntrinsics, points_camera_m: np.ndarray) -> np.ndarray:
    """Pixels of camera-frame points through the unified model with distortion.

    Parameters
    ----------
    intrinsics : OmniIntrinsics
    points_camera_m : ndarray, shape (N, 3)
        Points in the camera frame [m] (any length unit: the model sees directions only).

    Returns
    -------
    ndarray, shape (N, 2)
        Pixels (u, v) [px]; NaN where ``s_z + xi <= 0`` (not imaged).
    """
    p = np.asarray(points_camera_m, dtype=float)
    check_shape(p, "(N, 3)", name="points_camera_m")
    th = intrinsics.to_array()
    m, _, _ = _normalised(p, th[0])
    md = _distort(m, th[5:])
    return np.stack([th[1] * md[:, 0] + th[3], th[2] * md[:, 1] + th[4]], axis=1)


def project_with_jacobians(theta: np.ndarray, p: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pixels (N, 2), d pixel / d p (N, 2, 3) and d pixel / d theta (N, 2, 9) of points p (N, 3).

    ``theta`` is the (9,) array of :data:`INTRINSIC_NAMES`. Points not imaged give NaN rows.
    """
    xi, gx, gy, cx, cy, k1, k2, p1, p2 = theta
    m, D, rho = _normalised(p, xi)
    n = p.shape[0]
    with np.errstate(divide="ignore", invalid="ignore"):
        inv = 1.0 / D
        # d m / d p: m = p_xy / D, dD/dp = e_z + xi p / rho
        dD = xi * p / rho[:, None]
        dD[:, 2] += 1.0
        dm_dp = np.zeros((n, 2, 3))
        dm_dp[:, 0, 0] = inv
        dm_dp[:, 1, 1] = inv
        dm_dp -= (m * inv[:, None])[:, :, None] * dD[:, None, :]
        dm_dxi = -m * (rho * inv)[:, None]
    x, y = m[:, 0], m[:, 1]
    r2 = x * x + y * y
    radial = 1.0 + k1 * r2 + k2 * r2 * r2
    dradial = k1 + 2.0 * k2 * r2  # d radial / d r2
    md = _distort(m, theta[5:])
    dmd_dm = np.empty((n, 2, 2))
    dmd_dm[:, 0, 0] = radial + 2.0 * x * x * dradial + 2.0 * p1 * y + 6.0 * p2 * x
    dmd_dm[:, 0, 1] = 2.0 * x * y * dradial + 2.0 * p1 * x + 2.0 * p2 * y
    dmd_dm[:, 1, 0] = 2.0 * x * y * dradial + 2.0 * p1 * x + 2.0 * p2 * y
    dmd_dm[:, 1, 1] = radial + 2.0 * y * y * dradial + 6.0 * p1 * y + 2.0 * p2 * x
    G = np.array([gx, gy])
    uv = md * G + np.array([cx, cy])
    d_dm = dmd_dm * G[None, :, None]  # d pixel / d m
    d_dp = np.einsum("nij,njk->nik", d_dm, dm_dp)
    J = np.zeros((n, 2, 9))
    J[:, :, 0] = np.einsum("nij,nj->ni", d_dm, dm_dxi)
    J[:, 0, 1] = md[:, 0]
    J[:, 1, 2] = md[:, 1]
    J[:, 0, 3] = 1.0
    J[:, 1, 4] = 1.0
    J[:, 0, 5], J[:, 1, 5] = gx * x * r2, gy * y * r2
    J[:, 0, 6], J[:, 1, 6] = gx * x * r2 * r2, gy * y * r2 * r2
    J[:, 0, 7], J[:, 1, 7] = gx * 2.0 * x * y, gy * (r2 + 2.0 * y * y)
    J[:, 0, 8], J[:, 1, 8] = gx * (r2 + 2.0 * x * x), gy * 2.0 * x * y
    return uv, d_dp, J


def lift_to_sphere(intrinsics: OmniIntrinsics, pixels_uv: np.ndarray, *, iterations: int = 20) -> np.ndarray:
    """Unit bearing vectors (N, 3) in the camera frame of pixels (N, 2): the model's inverse.

    The distortion is undone by fixed-point iteration on the normalised plane (exact when it is
    zero), then ``m`` is lifted: ``lambda = (xi + sqrt(1 + (1 - xi^2) r^2)) / (1 + r^2)``,
    ``s = (lambda m_x, lambda m_y, lambda - xi)``. NaN rows where the pixel lies beyond the model's
    image (``1 + (1 - xi^2) r^2 < 0``, only for ``xi > 1``).

    Examples
    --------
    >>> k = OmniIntrinsics(xi=0.95, gamma_x=260.0, gamma_y=259.0, cx=512.0, cy=384.0, k1=-0.05)
    >>> p = np.array([[0.3, -0.2, 0.1], [1.0, 0.5, -0.2]])
    >>> s = lift_to_sphere(k, project_omni(k, p))
    >>> bool(np.allclose(s, p / np.linalg.norm(p, axis=1, keepdims=True), atol=1e-9))
    True
    """
    uv = np.asarray(pixels_uv, dtype=float)
    check_shape(uv, "(N, 2)", name="pixels_uv")
    th = intrinsics.to_array()
    md = (uv - th[3:5]) / th[1:3]
    m = md.copy()
    if np.any(th[5:] != 0.0):
        for _ in range(iterations):  # iterations of the whole batch, vectorised over pixels
            x, y = m[:, 0], m[:, 1]
            r2 = x * x + y * y
            radial = 1.0 + th[5] * r2 + th[6] * r2 * r2
            tang = np.stack(
                [2.0 * th[7] * x * y + th[8] * (r2 + 2.0 * x * x), th[7] * (r2 + 2.0 * y * y) + 2.0 * th[8] * x * y],
                axis=1,
            )
            m = (md - tang) / radial[:, None]
    xi = th[0]
    r2 = np.einsum("ni,ni->n", m, m)
    with np.errstate(invalid="ignore"):
        lam = (xi + np.sqrt(1.0 + (1.0 - xi * xi) * r2)) / (1.0 + r2)
    return np.stack([lam * m[:, 0], lam * m[:, 1], lam - xi], axis=1)
