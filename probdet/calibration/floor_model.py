"""Eq. 10 on the floor in the identifiable parameters (beta, h, f, cx, cy), and fit coordinates.

``x = X f (1 - beta^2) / ((1 + beta^2) h + 2 beta sqrt(X^2 + Y^2 + h^2))`` (eq. 10 with its
numerator and denominator divided by ``c^2``), and the same in the unified-model coordinates
``phi = (gamma / xi, h / xi, h, cx, cy)``, where it reads ``x = X A / (B + sqrt(R^2 + h^2))``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from probdet.camera import HyperbolicMirror
from probdet.errors import InputError, check_finite, check_shape

__all__ = ["FloorParameters", "PARAMETER_NAMES", "UNITS", "project_floor", "reprojection_residuals"]

PARAMETER_NAMES: tuple[str, ...] = ("beta", "h", "f", "cx", "cy")
UNITS = {"beta": "", "h": "m", "f": "px", "cx": "px", "cy": "px"}
MIN_POINTS = 4  # 2n residuals must exceed the 5 parameters with room to estimate the noise


@dataclass(frozen=True, slots=True)
class FloorParameters:
    """The five camera quantities that floor correspondences determine (or their standard deviations).

    Only finiteness is checked here; :meth:`camera` builds a :class:`HyperbolicMirror`, which
    checks physical validity.

    Examples
    --------
    >>> cam = HyperbolicMirror(b=0.0234, c=0.0365, f=320.0, Z=-1.0, cx=160.0, cy=120.0,
    ...                        r_min_px=20.0, r_max_px=115.0)
    >>> p = FloorParameters.of_camera(cam)
    >>> round(p.beta, 6), round(p.h, 4)
    (0.641096, 1.0365)
    >>> p.camera(cam) == cam
    True
    """

    beta: float  # b / c [1]
    h: float  # height of the mirror focus above the floor, c - Z [m]
    f: float  # focal length [px]
    cx: float  # pixel column of the mirror axis [px]
    cy: float  # pixel row of the mirror axis [px]

    def __post_init__(self) -> None:
        for fld in fields(self):
            v = getattr(self, fld.name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise InputError(f"{fld.name} must be a finite number, got {v!r}")

    @classmethod
    def of_camera(cls, camera: HyperbolicMirror) -> FloorParameters:
        """The identifiable parameters of ``camera``."""
        return cls(beta=camera.beta, h=camera.h, f=camera.f, cx=camera.cx, cy=camera.cy)

    @classmethod
    def from_array(cls, values: np.ndarray) -> FloorParameters:
        """From a (5,) array in the order of :data:`PARAMETER_NAMES`."""
        v = np.asarray(values, dtype=float)
        check_shape(v, "(5)", name="values")
        return cls(*(float(x) for x in v))

    def to_array(self) -> np.ndarray:
        """(5,) array in the order of :data:`PARAMETER_NAMES` (beta [1], h [m], f, cx, cy [px])."""
        return np.array([self.beta, self.h, self.f, self.cx, self.cy])

    def camera(self, initial: HyperbolicMirror) -> HyperbolicMirror:
        """``initial`` with these parameters: ``b = beta c``, ``Z = c - h``, ``c`` and the rest kept.

        Raises :class:`~probdet.errors.InputError` when they describe no valid camera.
        """
        c = initial.c
        if self.beta == initial.beta and self.h == initial.h:  # keep b, Z bit-exact
            b, Z = initial.b, initial.Z
        else:
            b, Z = self.beta * c, c - self.h
        return initial.with_params(b=b, Z=Z, f=float(self.f), cx=float(self.cx), cy=float(self.cy))


# ------------------------------------------------------------------------ the model on the floor
def project_floor(theta: np.ndarray, points_axis_m: np.ndarray) -> np.ndarray:
    """Eq. 10 on the floor in the identifiable parameters.

    Parameters
    ----------
    theta : ndarray, shape (5,)
        (beta [1], h [m], f [px], cx [px], cy [px]).
    points_axis_m : ndarray, shape (N, 2)
        Floor points relative to the mirror axis (robot frame minus mount) [m].

    Returns
    -------
    ndarray, shape (N, 2)
        Pixels (u, v) [px].

    Examples
    --------
    >>> project_floor(np.array([0.5, 1.0, 300.0, 160.0, 120.0]), np.array([[0.0, 0.0]]))
    array([[160., 120.]])
    """
    uv, _ = _model(np.asarray(theta, dtype=float), np.asarray(points_axis_m, dtype=float), False)
    return uv


def _model(theta: np.ndarray, q: np.ndarray, with_jac: bool) -> tuple[np.ndarray, np.ndarray | None]:
    """Pixels (N, 2) and, if asked, d(u, v)/d theta (N, 2, 5)."""
    beta, h, f, cx, cy = theta
    D = np.sqrt(np.einsum("ni,ni->n", q, q) + h * h)
    one_m, one_p = 1.0 - beta * beta, 1.0 + beta * beta
    den = one_p * h + 2.0 * beta * D
    g = f * one_m / den
    uv = np.empty_like(q)
    uv[:, 0] = cx + q[:, 0] * g
    uv[:, 1] = cy + q[:, 1] * g
    if not with_jac:
        return uv, None
    dg = np.empty((q.shape[0], 5))
    dg[:, 0] = -f * (2.0 * beta * den + one_m * 2.0 * (beta * h + D)) / (den * den)
    dg[:, 1] = -f * one_m * (one_p + 2.0 * beta * h / D) / (den * den)
    dg[:, 2] = one_m / den
    dg[:, 3:] = 0.0
    J = q[:, :, None] * dg[:, None, :]
    J[:, 0, 3] = 1.0
    J[:, 1, 4] = 1.0
    return uv, J


def reprojection_residuals(camera: HyperbolicMirror, points_robot_m: np.ndarray, pixels_uv: np.ndarray) -> np.ndarray:
    """Observed minus projected pixels, shape (N, 2) [px], of floor correspondences."""
    pts, uv = _check_data(points_robot_m, pixels_uv)
    return uv - camera.project(pts)


def _check_data(points_robot_m: np.ndarray, pixels_uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    pts = np.asarray(points_robot_m, dtype=float)
    uv = np.asarray(pixels_uv, dtype=float)
    n = check_shape(pts, "(N, 2)", name="points_robot_m")["N"]
    check_shape(uv, f"({n}, 2)", name="pixels_uv")
    check_finite(pts, name="points_robot_m")
    check_finite(uv, name="pixels_uv")
    if n < MIN_POINTS:
        raise InputError(f"calibration needs at least {MIN_POINTS} correspondences, got {n}")
    distinct = np.unique(np.round(pts, 9), axis=0)
    if len(distinct) < MIN_POINTS:
        raise InputError(
            f"calibration needs at least {MIN_POINTS} distinct floor points, got {len(distinct)} "
            f"among {n} correspondences (the rest repeat them)"
        )
    copies = n - len(np.unique(np.round(np.hstack([pts, uv]), 9), axis=0))
    if copies:  # an exact copy is no second observation: it would shrink every standard deviation
        raise InputError(
            f"{copies} of the {n} correspondences repeat another exactly (same X, Y, u, v): copies "
            "are not independent observations and would understate the uncertainty; remove them"
        )
    sv = np.linalg.svd(distinct - distinct.mean(axis=0), compute_uv=False)
    if sv[1] <= 1e-6 * sv[0]:
        raise InputError(
            f"the {len(distinct)} distinct floor points lie on one line: they do not determine "
            "the camera; use points spread over the floor"
        )
    return pts, uv


# ------------------------------------------------------------------------ fit coordinates
def _to_unified(theta: np.ndarray) -> np.ndarray:
    """(beta, h, f, cx, cy) -> phi = (A, B, h, cx, cy), A = gamma / xi [px], B = h / xi [m].

    In phi, eq. 10 on the floor reads ``u = cx + X A / (B + sqrt(R^2 + h^2))``: nearly linear,
    so Levenberg-Marquardt converges in a few steps where (beta, h, f) needs hundreds.
    """
    beta, h, f, cx, cy = theta
    return np.array([f * (1.0 - beta * beta) / (2.0 * beta), h * (1.0 + beta * beta) / (2.0 * beta), h, cx, cy])


def _from_unified(phi: np.ndarray) -> np.ndarray:
    """Inverse of :func:`_to_unified`; NaN for beta and f when ``B <= h`` (no hyperbolic mirror)."""
    A, B, h, cx, cy = phi
    s = B / h  # (1 + beta^2) / (2 beta) >= 1
    if not (math.isfinite(s) and s > 1.0):
        return np.array([math.nan, h, math.nan, cx, cy])
    beta = s - math.sqrt(s * s - 1.0)
    return np.array([beta, h, 2.0 * beta * A / (1.0 - beta * beta), cx, cy])


def _d_unified(theta: np.ndarray) -> np.ndarray:
    """d phi / d theta, shape (5, 5), at ``theta``."""
    beta, h, f, _, _ = theta
    b2 = beta * beta
    T = np.eye(5)
    T[0, 0] = -f * (1.0 + b2) / (2.0 * b2)
    T[0, 1] = 0.0
    T[0, 2] = (1.0 - b2) / (2.0 * beta)
    T[1, 0] = h * (b2 - 1.0) / (2.0 * b2)
    T[1, 1] = (1.0 + b2) / (2.0 * beta)
    T[1, 2] = 0.0
    T[2, 2] = 0.0
    T[2, 1] = 1.0
    return T


def _model_unified(phi: np.ndarray, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pixels (N, 2) and d(u, v)/d phi (N, 2, 5) of eq. 10 on the floor in unified coordinates."""
    A, B, h, cx, cy = phi
    D = np.sqrt(np.einsum("ni,ni->n", q, q) + h * h)
    inv = 1.0 / (B + D)
    g = A * inv
    uv = np.empty_like(q)
    uv[:, 0] = cx + q[:, 0] * g
    uv[:, 1] = cy + q[:, 1] * g
    dg = np.zeros((q.shape[0], 5))
    dg[:, 0] = inv
    dg[:, 1] = -g * inv
    dg[:, 2] = -g * inv * h / D
    J = q[:, :, None] * dg[:, None, :]
    J[:, 0, 3] = 1.0
    J[:, 1, 4] = 1.0
    return uv, J
