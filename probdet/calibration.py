"""Camera calibration from floor cross-points (paper Section 3.1.2, eq. 11, and beyond).

On the floor, eq. 10 sees the mirror only through ``beta = b / c``, the focus height
``h = c - Z`` and ``f``: dividing its numerator and denominator by ``c^2`` gives

    x = X f (1 - beta^2) / ((1 + beta^2) h + 2 beta sqrt(X^2 + Y^2 + h^2))

so (b, c, Z) cannot all be fitted: scaling (b, c) together while moving Z to keep ``c - Z``
leaves every floor pixel unchanged, and a fit over (b, c, f, Z) wanders along that direction
with a singular covariance. The identifiable parameters are :class:`FloorParameters`
(beta, h, f and, beyond the paper, the image centre cx, cy). ``c`` stays at the data-sheet
value of the initial camera; the fitted camera has ``b = beta c`` and ``Z = c - h``.

Two estimators:

* :func:`calibrate_nelder_mead`, the paper's: minimise ``F_v`` of eq. 11 (sum of absolute
  pixel errors) with the downhill simplex (scipy Nelder-Mead, restarted until it stops improving);
* :func:`calibrate_gtsam`, ours: Levenberg-Marquardt in GTSAM on squared reprojection errors
  (one ``gtsam.CustomFactor`` over a 5-vector key with the analytic Jacobian), with the
  parameter covariance from ``gtsam.Marginals``.

Both return a :class:`CalibrationResult`.
"""

from __future__ import annotations

import math
import time
from collections.abc import Collection
from dataclasses import dataclass, fields
from typing import Literal

import numpy as np
from scipy.optimize import minimize

from probdet.camera import HyperbolicMirror
from probdet.errors import InputError, check_finite, check_shape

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
]

Method = Literal["nelder-mead", "gtsam"]
METHODS: tuple[str, ...] = ("nelder-mead", "gtsam")
PARAMETER_NAMES: tuple[str, ...] = ("beta", "h", "f", "cx", "cy")
_UNITS = {"beta": "", "h": "m", "f": "px", "cx": "px", "cy": "px"}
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


@dataclass(frozen=True, slots=True)
class CalibrationResult:
    """Outcome of a calibration.

    Attributes
    ----------
    camera : HyperbolicMirror
        The fitted camera (``c``, annulus, mount, image size and pixel_sigma from the initial one).
    method : {"nelder-mead", "gtsam"}
    params : FloorParameters
        The fitted identifiable parameters.
    std : FloorParameters
        1-sigma standard deviation of each parameter (same units). For "gtsam", from the marginal
        covariance; for "nelder-mead", the large-sample covariance of a least-absolute-deviations
        fit under Gaussian pixel noise, ``(pi / 2) sigma^2 (J^T J)^-1``.
    covariance : ndarray, shape (5, 5)
        Parameter covariance, order of :data:`PARAMETER_NAMES`; zero rows for fixed parameters.
    fixed : tuple of str
        Parameters held at the initial camera's values.
    rms_px : float
        RMS reprojection error over the 2n pixel coordinates [px]: comparable to the per-axis
        pixel noise.
    max_error_px : float
        Largest reprojection distance of a point [px].
    sigma_px : float
        Per-axis pixel noise behind ``covariance`` [px]: given, or estimated as
        ``sqrt(sum r^2 / (2n - k))`` for k free parameters.
    iterations : int
        Optimiser iterations (simplex iterations summed over restarts; LM iterations).
    evaluations : int
        Evaluations of the cost (simplex) or linearisations (LM).
    time_s : float
        Wall-clock time of the fit [s].
    n_points : int
        Number of correspondences n.
    """

    camera: HyperbolicMirror
    method: Method
    params: FloorParameters
    std: FloorParameters
    covariance: np.ndarray
    fixed: tuple[str, ...]
    rms_px: float
    max_error_px: float
    sigma_px: float
    iterations: int
    evaluations: int
    time_s: float
    n_points: int

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"unknown method {self.method!r}; valid: {', '.join(METHODS)}")
        check_shape(self.covariance, "(5, 5)", name="covariance")
        self.covariance.setflags(write=False)

    def summary(self) -> str:
        """A few lines: RMS, iterations, time and each parameter with its standard deviation."""
        lines = [f"method {self.method}: {self.n_points} points, RMS {self.rms_px:.4f} px "
                 f"(max {self.max_error_px:.3f} px), sigma {self.sigma_px:.4f} px, "
                 f"{self.iterations} iterations, {self.time_s * 1e3:.1f} ms"]
        for name in PARAMETER_NAMES:
            unit = _UNITS[name]
            spread = "(fixed)" if name in self.fixed else f"+- {getattr(self.std, name):.6f} {unit}"
            lines.append(f"  {name:>4} = {getattr(self.params, name):.6f} {spread}".rstrip())
        cam = self.camera
        lines.append(f"  camera: b = {cam.b:.6f} m, c = {cam.c:.6f} m (kept), Z = {cam.Z:.6f} m")
        return "\n".join(lines)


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


def reprojection_residuals(camera: HyperbolicMirror, points_robot_m: np.ndarray,
                           pixels_uv: np.ndarray) -> np.ndarray:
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
    return pts, uv


# ------------------------------------------------------------------------ fit coordinates
def _to_unified(theta: np.ndarray) -> np.ndarray:
    """(beta, h, f, cx, cy) -> phi = (A, B, h, cx, cy), A = gamma / xi [px], B = h / xi [m].

    In phi, eq. 10 on the floor reads ``u = cx + X A / (B + sqrt(R^2 + h^2))``: nearly linear,
    so Levenberg-Marquardt converges in a few steps where (beta, h, f) needs hundreds.
    """
    beta, h, f, cx, cy = theta
    return np.array([f * (1.0 - beta * beta) / (2.0 * beta), h * (1.0 + beta * beta) / (2.0 * beta),
                     h, cx, cy])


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


# ------------------------------------------------------------------------ estimators
def calibrate(points_robot_m: np.ndarray, pixels_uv: np.ndarray, initial: HyperbolicMirror, *,
              method: Method = "gtsam", pixel_sigma: float | None = None,
              fixed: Collection[str] = (), beta_sigma: float | None = None) -> CalibrationResult:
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
            raise InputError("a prior on beta (beta_sigma) needs the gtsam method; the paper's "
                             "simplex minimises F_v alone")
        return calibrate_nelder_mead(points_robot_m, pixels_uv, initial, pixel_sigma=pixel_sigma,
                                     fixed=fixed)
    if method == "gtsam":
        return calibrate_gtsam(points_robot_m, pixels_uv, initial, pixel_sigma=pixel_sigma,
                               fixed=fixed, beta_sigma=beta_sigma)
    raise InputError(f"unknown calibration method {method!r}; valid methods: {', '.join(METHODS)}")


@dataclass(frozen=True, slots=True)
class _Problem:
    """Checked data of one fit: points relative to the axis, pixels, start and free parameters."""

    pts: np.ndarray  # (N, 2) robot frame [m]
    q: np.ndarray  # (N, 2) relative to the mirror axis [m]
    uv: np.ndarray  # (N, 2) [px]
    theta0: np.ndarray  # (5,) initial parameters (beta, h, f, cx, cy)
    free: np.ndarray  # (5,) bool, over (beta, h, f, cx, cy)

    def full(self, theta_free: np.ndarray) -> np.ndarray:
        theta = self.theta0.copy()
        theta[self.free] = theta_free
        return theta


def _problem(points_robot_m: np.ndarray, pixels_uv: np.ndarray, initial: HyperbolicMirror,
             fixed: Collection[str]) -> _Problem:
    pts, uv = _check_data(points_robot_m, pixels_uv)
    if isinstance(fixed, str):
        fixed = (fixed,)
    unknown = [name for name in fixed if name not in PARAMETER_NAMES]
    if unknown:
        raise InputError(f"cannot fix unknown parameter(s) {', '.join(map(str, unknown))}; "
                         f"valid names: {', '.join(PARAMETER_NAMES)}")
    free = np.array([name not in fixed for name in PARAMETER_NAMES])
    if not free.any():
        raise InputError("every parameter is fixed: nothing to calibrate")
    if 2 * pts.shape[0] <= int(free.sum()):
        raise InputError(f"{pts.shape[0]} correspondences cannot determine {int(free.sum())} "
                         "parameters")
    return _Problem(pts=pts, q=pts - initial.mount, uv=uv,
                    theta0=FloorParameters.of_camera(initial).to_array(), free=free)


def calibrate_nelder_mead(points_robot_m: np.ndarray, pixels_uv: np.ndarray,
                          initial: HyperbolicMirror, *, pixel_sigma: float | None = None,
                          fixed: Collection[str] = (), max_restarts: int = 6) -> CalibrationResult:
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
        res = minimize(cost, z, method="Nelder-Mead",
                       options={"initial_simplex": simplex, "xatol": 1e-9, "fatol": 1e-11,
                                "maxiter": 20000, "maxfev": 40000, "adaptive": True})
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
        raise InputError("the correspondences do not determine the camera (singular normal "
                         "matrix)") from None
    return _result(pb, theta, cov_free, initial, "nelder-mead", sigma, nit, nfev, t0)


def calibrate_gtsam(points_robot_m: np.ndarray, pixels_uv: np.ndarray, initial: HyperbolicMirror,
                    *, pixel_sigma: float | None = None, fixed: Collection[str] = (),
                    beta_sigma: float | None = None, max_iterations: int = 100) -> CalibrationResult:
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

    def reprojection(this: gtsam.CustomFactor, values: gtsam.Values,
                     H: list[np.ndarray] | None) -> np.ndarray:
        nonlocal linearisations
        x = coords(values)
        pred, J = _model_unified(x, pb.q) if unified else _model(x, pb.q, True)
        if H is not None:
            linearisations += 1
            H[0] = -J[:, :, free].reshape(obs.size, -1)
        return obs - pred.reshape(-1)

    def prior(this: gtsam.CustomFactor, values: gtsam.Values,
              H: list[np.ndarray] | None) -> np.ndarray:
        x = coords(values)
        if unified:
            theta = _from_unified(x)
            dbeta = np.linalg.solve(_d_unified(theta), np.eye(5))[0] if math.isfinite(theta[0]) \
                else np.zeros(5)
        else:
            theta, dbeta = x, np.eye(5)[0]
        if H is not None:
            H[0] = dbeta[free].reshape(1, -1)
        return np.array([theta[0] - pb.theta0[0]])

    def solve(sigma_px: float, initial_values: gtsam.Values) -> tuple[gtsam.Values, gtsam.Marginals,
                                                                      int]:
        graph = gtsam.NonlinearFactorGraph()
        graph.add(gtsam.CustomFactor(gtsam.noiseModel.Isotropic.Sigma(obs.size, sigma_px), [key],
                                     reprojection))
        if beta_prior is not None:
            graph.add(gtsam.CustomFactor(gtsam.noiseModel.Isotropic.Sigma(1, beta_prior), [key],
                                         prior))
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
            raise InputError("the fit gives no hyperbolic mirror (h / xi <= h); check the "
                             "correspondences")
        T = np.linalg.solve(_d_unified(theta), np.eye(5))[np.ix_(free, free)]  # d theta / d phi
        cov_free = T @ cov_x @ T.T
    else:
        theta, cov_free = x, cov_x
    return _result(pb, theta, cov_free, initial, "gtsam", sigma, iterations, linearisations, t0)


def _positive(v: float, name: str) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not (math.isfinite(v) and v > 0.0):
        raise InputError(f"{name} must be a positive number, got {v!r}")
    return float(v)


def _noise_sigma(res_px: np.ndarray, pixel_sigma: float | None, k: int) -> float:
    """Given per-axis pixel noise, or its estimate ``sqrt(sum r^2 / (2n - k))`` [px]."""
    if pixel_sigma is not None:
        return _positive(pixel_sigma, "pixel_sigma")
    return float(math.sqrt(np.sum(res_px * res_px) / (res_px.size - k)))


def _result(pb: _Problem, theta: np.ndarray, cov_free: np.ndarray, initial: HyperbolicMirror,
            method: str, sigma: float, iterations: int, evaluations: int,
            t0: float) -> CalibrationResult:
    """Assemble the result from (5,) parameters and the (k, k) covariance of the free ones."""
    params = FloorParameters.from_array(theta)
    try:
        camera = params.camera(initial)
    except InputError as exc:
        raise InputError(f"the fit gives no valid camera: {exc.problem}", where=exc.where) from None
    res = pb.uv - _model(theta, pb.q, False)[0]
    cov = np.zeros((5, 5))
    cov[np.ix_(pb.free, pb.free)] = cov_free
    cov = 0.5 * (cov + cov.T)
    std = FloorParameters.from_array(np.sqrt(np.clip(np.diag(cov), 0.0, None)))
    fixed = tuple(name for name, free in zip(PARAMETER_NAMES, pb.free, strict=True) if not free)
    return CalibrationResult(camera=camera, method=method, params=params, std=std, covariance=cov,
                             fixed=fixed, rms_px=float(np.sqrt(np.mean(res * res))),
                             max_error_px=float(np.max(np.hypot(res[:, 0], res[:, 1]))),
                             sigma_px=sigma, iterations=iterations, evaluations=evaluations,
                             time_s=time.perf_counter() - t0, n_points=pb.pts.shape[0])
