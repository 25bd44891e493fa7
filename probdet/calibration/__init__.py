"""Camera calibration from floor cross-points (paper Section 3.1.2, eq. 11, and beyond).

On the floor, eq. 10 sees the mirror only through ``beta = b / c``, the focus height
``h = c - Z`` and ``f``: dividing its numerator and denominator by ``c^2`` gives

    x = X f (1 - beta^2) / ((1 + beta^2) h + 2 beta sqrt(X^2 + Y^2 + h^2))

so (b, c, Z) cannot all be fitted: scaling (b, c) together while moving Z to keep ``c - Z``
leaves every floor pixel unchanged, and a fit over (b, c, f, Z) wanders along that direction
with a singular covariance. The identifiable parameters are :class:`FloorParameters`
(beta, h, f and, beyond the paper, the image centre cx, cy). ``c`` stays at the data-sheet
value of the initial camera; the fitted camera has ``b = beta c`` and ``Z = c - h``.

In practice floor points determine beta only weakly: over a 0.3-4.5 m ring, (beta, h, f) are
more than 99% correlated, and a camera with b 15% off fits every floor pixel to a tenth of the
pixel noise. When b and c come from the mirror's data sheet, hold beta there
(``fixed=("beta",)``) or give its tolerance as a prior (``beta_sigma``, GTSAM only); then h and
f are well determined (docs/camera.md, "Identifiability").

Two estimators:

* :func:`calibrate_nelder_mead`, the paper's: minimise ``F_v`` of eq. 11 (sum of absolute
  pixel errors) with the downhill simplex (scipy Nelder-Mead, restarted until it stops improving);
* :func:`calibrate_gtsam`, ours: Levenberg-Marquardt in GTSAM on squared reprojection errors
  (one ``gtsam.CustomFactor`` over a vector key with the analytic Jacobian, in the unified-model
  coordinates where eq. 10 on the floor is nearly linear), with the parameter covariance from
  ``gtsam.Marginals``.

Both return a :class:`CalibrationResult`; :func:`calibrate` chooses between them.
"""

from __future__ import annotations

from collections.abc import Collection

import numpy as np

from probdet.calibration.floor_model import PARAMETER_NAMES, FloorParameters, project_floor, reprojection_residuals
from probdet.calibration.lm import calibrate_gtsam
from probdet.calibration.result import METHODS, CalibrationResult, Method
from probdet.calibration.simplex import calibrate_nelder_mead
from probdet.camera import HyperbolicMirror
from probdet.errors import InputError

__all__ = [
    "FloorParameters",
    "CalibrationResult",
    "Method",
    "METHODS",
    "PARAMETER_NAMES",
    "calibrate",
    "calibrate_nelder_mead",
    "calibrate_gtsam",
    "project_floor",
    "reprojection_residuals",
    "floor_grid_points",
]


def floor_grid_points(camera: HyperbolicMirror, spacing_m: float = 0.5, half_count: int = 12) -> np.ndarray:
    """Cross-points of a square floor grid that ``camera``'s usable annulus sees, (N, 2) [m].

    The grid is ``spacing_m`` apart, ``2 half_count + 1`` lines each way, centred on the robot
    origin (robot frame); points whose pixel lies strictly inside ``(r_min_px, r_max_px)`` are
    kept. The data of a floor calibration (paper Section 3.1.2) in tests and benchmarks.
    """
    k = np.arange(-half_count, half_count + 1) * spacing_m
    X, Y = np.meshgrid(k, k)
    pts = np.stack([X.ravel(), Y.ravel()], axis=1)
    uv = camera.project(pts)
    r = np.hypot(uv[:, 0] - camera.cx, uv[:, 1] - camera.cy)
    return pts[(r > camera.r_min_px) & (r < camera.r_max_px)]


def calibrate(
    points_robot_m: np.ndarray,
    pixels_uv: np.ndarray,
    initial: HyperbolicMirror,
    *,
    method: Method = "gtsam",
    pixel_sigma: float | None = None,
    fixed: Collection[str] = (),
    beta_sigma: float | None = None,
) -> CalibrationResult:
    """Fit (beta, h, f, cx, cy) to floor cross-point correspondences.

    Parameters
    ----------
    points_robot_m : ndarray, shape (N, 2)
        Cross-points (X, Y) on the floor in the robot frame [m].
    pixels_uv : ndarray, shape (N, 2)
        Their pixels (u, v) [px].
    initial : HyperbolicMirror
        Starting camera; its ``c`` (data sheet), annulus, mount and image size are kept.
    method : {"nelder-mead", "gtsam"}
        The paper's simplex on eq. 11, or Levenberg-Marquardt with marginal covariances.
    pixel_sigma : float, optional
        Known per-axis pixel noise [px] for the covariance; estimated from the residuals if None.
    fixed : collection of str
        Names from :data:`PARAMETER_NAMES` held at the initial camera's values (standard
        deviation 0). ``("beta",)`` when b and c both come from the mirror's data sheet: floor
        points barely separate beta from h and f (docs/camera.md, "Identifiability").
    beta_sigma : float, optional
        "gtsam" only: a prior on beta, centred on the initial camera's b / c with this standard
        deviation [1] (the data sheet's tolerance), instead of fixing it.

    Returns
    -------
    CalibrationResult

    References
    ----------
    Paper eqs. 10 and 11.
    """
    if method == "nelder-mead":
        if beta_sigma is not None:
            raise InputError(
                "a prior on beta (beta_sigma) needs the gtsam method; the paper's simplex minimises F_v alone"
            )
        return calibrate_nelder_mead(points_robot_m, pixels_uv, initial, pixel_sigma=pixel_sigma, fixed=fixed)
    if method == "gtsam":
        return calibrate_gtsam(
            points_robot_m, pixels_uv, initial, pixel_sigma=pixel_sigma, fixed=fixed, beta_sigma=beta_sigma
        )
    raise InputError(f"unknown calibration method {method!r}; valid methods: {', '.join(METHODS)}")
