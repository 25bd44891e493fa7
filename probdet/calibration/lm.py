"""Our calibration: Levenberg-Marquardt in GTSAM with marginal covariances."""

from __future__ import annotations

import math
import time
from collections.abc import Collection

import numpy as np

from probdet.calibration.floor_model import _d_unified, _from_unified, _model, _model_unified, _to_unified
from probdet.calibration.result import CalibrationResult, _noise_sigma, _positive, _problem, _result
from probdet.camera import HyperbolicMirror
from probdet.errors import InputError

__all__ = ["calibrate_gtsam"]


def calibrate_gtsam(
    points_robot_m: np.ndarray,
    pixels_uv: np.ndarray,
    initial: HyperbolicMirror,
    *,
    pixel_sigma: float | None = None,
    fixed: Collection[str] = (),
    beta_sigma: float | None = None,
    max_iterations: int = 100,
) -> CalibrationResult:
    """Ours: Levenberg-Marquardt in GTSAM on squared reprojection errors, with marginal covariance.

    One ``gtsam.CustomFactor`` holds all 2n residuals (vectorised, analytic 2n x k Jacobian) on
    one key whose value is the vector of the k free fit coordinates. While beta, h and f are all
    free these are the unified-model coordinates ``(gamma / xi, h / xi, h, cx, cy)``, in which eq. 10
    on the floor is nearly linear (a handful of iterations instead of hundreds in (beta, h, f));
    otherwise the free ones among (beta, h, f, cx, cy). The covariance of (beta, h, f, cx, cy) is
    ``gtsam.Marginals`` mapped through the Jacobian of the coordinate change.

    The pixel noise is ``pixel_sigma`` when given; otherwise it is estimated from the residuals,
    ``sqrt(sum r^2 / (2n - k))``, and the fit is repeated with it (which matters only with a prior).
    ``beta_sigma`` adds a second factor: a Gaussian prior on beta at the initial camera's b / c.
    See :func:`calibrate` for the parameters.
    """
    import gtsam  # a heavy import, needed only here

    t0 = time.perf_counter()
    pb = _problem(points_robot_m, pixels_uv, initial, fixed)
    unified = bool(pb.free[:3].all())
    if beta_sigma is not None and not pb.free[0]:
        raise InputError("beta is fixed: a prior on it (beta_sigma) has no effect; drop one of them")
    beta_prior = None if beta_sigma is None else _positive(beta_sigma, "beta_sigma")
    start = _to_unified(pb.theta0) if unified else pb.theta0.copy()
    free = pb.free
    obs = pb.uv.reshape(-1)
    key = 0
    linearisations = 0

    def coords(values: gtsam.Values) -> np.ndarray:
        x = start.copy()
        x[free] = values.atVector(key)
        return x

    def reprojection(this: gtsam.CustomFactor, values: gtsam.Values, H: list[np.ndarray] | None) -> np.ndarray:
        nonlocal linearisations
        x = coords(values)
        pred, J = _model_unified(x, pb.q) if unified else _model(x, pb.q, True)
        if H is not None:
            linearisations += 1
            H[0] = -J[:, :, free].reshape(obs.size, -1)
        return obs - pred.reshape(-1)

    def prior(this: gtsam.CustomFactor, values: gtsam.Values, H: list[np.ndarray] | None) -> np.ndarray:
        x = coords(values)
        if unified:
            theta = _from_unified(x)
            dbeta = np.linalg.solve(_d_unified(theta), np.eye(5))[0] if math.isfinite(theta[0]) else np.zeros(5)
        else:
            theta, dbeta = x, np.eye(5)[0]
        if H is not None:
            H[0] = dbeta[free].reshape(1, -1)
        return np.array([theta[0] - pb.theta0[0]])

    def solve(sigma_px: float, initial_values: gtsam.Values) -> tuple[gtsam.Values, gtsam.Marginals, int]:
        graph = gtsam.NonlinearFactorGraph()
        graph.add(gtsam.CustomFactor(gtsam.noiseModel.Isotropic.Sigma(obs.size, sigma_px), [key], reprojection))
        if beta_prior is not None:
            graph.add(gtsam.CustomFactor(gtsam.noiseModel.Isotropic.Sigma(1, beta_prior), [key], prior))
        params = gtsam.LevenbergMarquardtParams()
        params.setMaxIterations(max_iterations)
        params.setRelativeErrorTol(1e-10)
        params.setAbsoluteErrorTol(1e-12)
        params.setDiagonalDamping(True)
        optimizer = gtsam.LevenbergMarquardtOptimizer(graph, initial_values, params)
        try:
            solution = optimizer.optimize()
            marginals = gtsam.Marginals(graph, solution)
        except RuntimeError as exc:  # an indeterminant system: too few or degenerate points
            raise InputError(f"the correspondences do not determine the camera ({exc})") from None
        return solution, marginals, int(optimizer.iterations())

    values = gtsam.Values()
    values.insert(key, start[free])
    sigma = initial.pixel_sigma if pixel_sigma is None else _positive(pixel_sigma, "pixel_sigma")
    solution, marginals, iterations = solve(sigma, values)
    if pixel_sigma is None:
        x = coords(solution)
        pred = (_model_unified(x, pb.q) if unified else _model(x, pb.q, False))[0]
        sigma_hat = _noise_sigma(pb.uv - pred, None, int(free.sum()))
        if beta_prior is None:  # the optimum does not depend on sigma: rescale only
            cov_scale = (sigma_hat / sigma) ** 2
        else:
            solution, marginals, more = solve(sigma_hat, solution)
            iterations += more
            cov_scale = 1.0
        sigma = sigma_hat
    else:
        cov_scale = 1.0
    x = coords(solution)
    cov_x = np.asarray(marginals.marginalCovariance(key), dtype=float) * cov_scale
    if unified:
        theta = _from_unified(x)
        if not math.isfinite(theta[0]):
            raise InputError(
                "the least-squares optimum is no hyperbolic mirror (xi >= 1): these "
                "points do not determine beta = b/c; hold it at the data sheet's value "
                "(--fix beta) or give its tolerance (--beta-sigma)"
            )
        T = np.linalg.solve(_d_unified(theta), np.eye(5))[np.ix_(free, free)]  # d theta / d phi
        cov_free = T @ cov_x @ T.T
    else:
        theta, cov_free = x, cov_x
    return _result(pb, theta, cov_free, initial, "gtsam", sigma, iterations, linearisations, t0)
