"""The paper's calibration: the downhill simplex on F_v (eq. 11)."""

from __future__ import annotations

import math
import time
from collections.abc import Collection

import numpy as np
from scipy.optimize import minimize

from probdet.calibration.floor_model import _model
from probdet.calibration.result import CalibrationResult, _noise_sigma, _problem, _result
from probdet.camera import HyperbolicMirror
from probdet.errors import InputError

__all__ = ["calibrate_nelder_mead"]


def calibrate_nelder_mead(
    points_robot_m: np.ndarray,
    pixels_uv: np.ndarray,
    initial: HyperbolicMirror,
    *,
    pixel_sigma: float | None = None,
    fixed: Collection[str] = (),
    max_restarts: int = 6,
) -> CalibrationResult:
    """The paper's method: minimise F_v (eq. 11) by the downhill simplex.

    ``F_v = sum_a |u_a - u(X_a, Y_a)| + |v_a - v(X_a, Y_a)|`` over the free parameters among
    (beta, h, f, cx, cy), with scipy's Nelder-Mead in scaled coordinates, restarted from the best
    vertex with a fresh simplex until a restart no longer lowers ``F_v`` (the simplex easily
    stalls on the kinks of a sum of absolute values). See :func:`calibrate` for the parameters.

    References
    ----------
    Paper eq. 11.
    """
    t0 = time.perf_counter()
    pb = _problem(points_robot_m, pixels_uv, initial, fixed)
    scale = np.array([0.02, 0.02, 0.02 * initial.f, 2.0, 2.0])[pb.free]
    start = pb.theta0[pb.free]

    def cost(z: np.ndarray) -> float:
        theta = pb.full(start + scale * z)
        if not (0.0 < theta[0] < 1.0 and theta[1] > 0.0 and theta[2] > 0.0):
            return math.inf
        pred, _ = _model(theta, pb.q, False)
        return float(np.abs(pb.uv - pred).sum())

    k = int(pb.free.sum())
    z = np.zeros(k)
    best = cost(z)
    nit = nfev = 0
    for _ in range(max_restarts):
        simplex = np.vstack([z, z + np.eye(k)])
        res = minimize(
            cost,
            z,
            method="Nelder-Mead",
            options={
                "initial_simplex": simplex,
                "xatol": 1e-9,
                "fatol": 1e-11,
                "maxiter": 20000,
                "maxfev": 40000,
                "adaptive": True,
            },
        )
        nit += int(res.nit)
        nfev += int(res.nfev)
        improved = res.fun < best - 1e-9 * max(1.0, best)
        if res.fun <= best:
            z, best = res.x, float(res.fun)
        if not improved:
            break
    if not math.isfinite(best):
        raise InputError("the simplex found no valid camera for these correspondences")
    theta = pb.full(start + scale * z)
    _, J = _model(theta, pb.q, True)
    res_px = pb.uv - _model(theta, pb.q, False)[0]
    sigma = _noise_sigma(res_px, pixel_sigma, k)
    Jm = J[:, :, pb.free].reshape(-1, k)
    try:
        cov_free = np.linalg.solve(Jm.T @ Jm, np.eye(k)) * (math.pi / 2.0) * sigma * sigma
    except np.linalg.LinAlgError:
        raise InputError("the correspondences do not determine the camera (singular normal matrix)") from None
    return _result(pb, theta, cov_free, initial, "nelder-mead", sigma, nit, nfev, t0)
