"""The outcome of a calibration and the bookkeeping both estimators share."""

from __future__ import annotations

import math
import time
from collections.abc import Collection
from dataclasses import dataclass
from typing import Literal

import numpy as np

from probdet.calibration.floor_model import PARAMETER_NAMES, UNITS, FloorParameters, _check_data, _model
from probdet.camera import HyperbolicMirror
from probdet.errors import InputError, check_shape

__all__ = ["CalibrationResult", "Method", "METHODS", "normal_condition", "MAX_CONDITION"]

Method = Literal["nelder-mead", "gtsam"]
METHODS: tuple[str, ...] = ("nelder-mead", "gtsam")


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
    condition : float
        Condition number of the normal equations ``J^T J`` at the solution, over the free
        parameters, with the columns of J scaled to unit length (so that it does not depend on the
        parameters' units): 1 for independent parameters, large when the points barely separate
        them (about 1e4-1e6 with beta free over a floor ring, docs/camera.md).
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
    condition: float

    def __post_init__(self) -> None:
        if self.method not in METHODS:
            raise ValueError(f"unknown method {self.method!r}; valid: {', '.join(METHODS)}")
        check_shape(self.covariance, "(5, 5)", name="covariance")
        self.covariance.setflags(write=False)

    def summary(self) -> str:
        """A few lines: RMS, iterations, time and each parameter with its standard deviation."""
        lines = [
            f"method {self.method}: {self.n_points} points, RMS {self.rms_px:.4f} px "
            f"(max {self.max_error_px:.3f} px), sigma {self.sigma_px:.4f} px, "
            f"{self.iterations} iterations, {self.time_s * 1e3:.1f} ms, condition number of "
            f"J^T J {self.condition:.3g}"
        ]
        for name in PARAMETER_NAMES:
            unit = UNITS[name]
            spread = "(fixed)" if name in self.fixed else f"+- {getattr(self.std, name):.6f} {unit}"
            lines.append(f"  {name:>4} = {getattr(self.params, name):.6f} {spread}".rstrip())
        cam = self.camera
        lines.append(f"  camera: b = {cam.b:.6f} m, c = {cam.c:.6f} m (kept), Z = {cam.Z:.6f} m")
        return "\n".join(lines)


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


def _problem(
    points_robot_m: np.ndarray, pixels_uv: np.ndarray, initial: HyperbolicMirror, fixed: Collection[str]
) -> _Problem:
    pts, uv = _check_data(points_robot_m, pixels_uv)
    if isinstance(fixed, str):
        fixed = (fixed,)
    unknown = [name for name in fixed if name not in PARAMETER_NAMES]
    if unknown:
        raise InputError(
            f"cannot fix unknown parameter(s) {', '.join(map(str, unknown))}; valid names: {', '.join(PARAMETER_NAMES)}"
        )
    free = np.array([name not in fixed for name in PARAMETER_NAMES])
    if not free.any():
        raise InputError("every parameter is fixed: nothing to calibrate")
    if 2 * pts.shape[0] <= int(free.sum()):
        raise InputError(f"{pts.shape[0]} correspondences cannot determine {int(free.sum())} parameters")
    return _Problem(
        pts=pts, q=pts - initial.mount, uv=uv, theta0=FloorParameters.of_camera(initial).to_array(), free=free
    )


def _positive(v: float, name: str) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float) or not (math.isfinite(v) and v > 0.0):
        raise InputError(f"{name} must be a positive number, got {v!r}")
    return float(v)


def _noise_sigma(res_px: np.ndarray, pixel_sigma: float | None, k: int) -> float:
    """Given per-axis pixel noise, or its estimate ``sqrt(sum r^2 / (2n - k))`` [px]."""
    if pixel_sigma is not None:
        return _positive(pixel_sigma, "pixel_sigma")
    return float(math.sqrt(np.sum(res_px * res_px) / (res_px.size - k)))


def _result(
    pb: _Problem,
    theta: np.ndarray,
    cov_free: np.ndarray,
    initial: HyperbolicMirror,
    method: str,
    sigma: float,
    iterations: int,
    evaluations: int,
    t0: float,
) -> CalibrationResult:
    """Assemble the result from (5,) parameters and the (k, k) covariance of the free ones."""
    params = FloorParameters.from_array(theta)
    try:
        camera = params.camera(initial)
    except InputError as exc:
        raise InputError(f"the fit gives no valid camera: {exc.problem}", where=exc.where) from None
    pred, J = _model(theta, pb.q, True)
    res = pb.uv - pred
    condition = normal_condition(J[:, :, pb.free].reshape(-1, int(pb.free.sum())))
    if not condition < MAX_CONDITION:
        raise InputError(
            f"the points do not constrain the parameters: the normal equations J^T J are singular "
            f"(condition number {condition:.3g}); use points spread over the floor ring"
        )
    cov = np.zeros((5, 5))
    cov[np.ix_(pb.free, pb.free)] = cov_free
    cov = 0.5 * (cov + cov.T)
    std = FloorParameters.from_array(np.sqrt(np.clip(np.diag(cov), 0.0, None)))
    fixed = tuple(name for name, free in zip(PARAMETER_NAMES, pb.free, strict=True) if not free)
    return CalibrationResult(
        camera=camera,
        method=method,
        params=params,
        std=std,
        covariance=cov,
        fixed=fixed,
        rms_px=float(np.sqrt(np.mean(res * res))),
        max_error_px=float(np.max(np.hypot(res[:, 0], res[:, 1]))),
        sigma_px=sigma,
        iterations=iterations,
        evaluations=evaluations,
        time_s=time.perf_counter() - t0,
        n_points=pb.pts.shape[0],
        condition=condition,
    )


MAX_CONDITION = 1e12  # beyond this J^T J is numerically singular: some parameter is not determined


def normal_condition(J: np.ndarray) -> float:
    """Condition number of ``J^T J`` for a (M, k) Jacobian, columns scaled to unit length first.

    Scaling makes the number independent of the parameters' units; a zero column (a parameter no
    residual depends on) gives infinity.

    Examples
    --------
    >>> normal_condition(np.array([[1.0, 0.0], [0.0, 1000.0]]))
    1.0
    >>> normal_condition(np.array([[1.0, 2.0], [1.0, 2.0]])) > MAX_CONDITION  # two parameters, one direction
    True
    """
    norms = np.linalg.norm(J, axis=0)
    if J.size == 0 or not np.all(norms > 0.0) or not np.all(np.isfinite(J)):
        return math.inf
    Js = J / norms
    sv = np.linalg.svd(Js, compute_uv=False)
    return float((sv[0] / sv[-1]) ** 2) if sv[-1] > 0.0 else math.inf
