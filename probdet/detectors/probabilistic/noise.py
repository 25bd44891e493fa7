"""Measurement and process noise of the probabilistic detector's point tracks: pure functions.

A track is a two-model IMM over ``s = (X, Y, vX, vY)`` in the robot frame [m, m/s]: static,
``p' = R p + d`` (eq. 12 with the odometry step), ``v' = 0``; moving, ``p' = R (p + v dt) + d``,
``v' = R v``. Its measurement is the tracked pixel on the floor, of covariance
``R = J^-1 S_px J^-T`` (``J = d(u, v)/d(X, Y)`` of eq. 10, ``S_px`` the pixel noise: isotropic, or
Lucas-Kanade's aperture shape, plus a radial term): far points get large, radially stretched
covariances. The process noise holds the tracker's drift, its error proportional to the predicted
image motion, sliding along edges (all mapped through ``J^-1``), the odometry noise through eq. 12's
Jacobian and, for the moving model, white acceleration.

Kernels with a compiled twin (``_noise_compiled.py``) pick one form at import (:mod:`probdet._jit`).
"""

from __future__ import annotations

import numpy as np

from probdet._jit import twin
from probdet.camera import HyperbolicMirror
from probdet.detectors.probabilistic import _noise_compiled
from probdet.detectors.probabilistic.params import V_STATIC_VAR, MeasurementNoise, ProbParams, ProcessNoise
from probdet.filters import IMMState
from probdet.mat2 import inv2, outer2, sandwich2, sandwich2_t
from probdet.odometry import apply_eq12, eq12_jacobians
from probdet.tracking import aperture, lk_covariance

__all__ = [
    "floor_covariance",
    "measurement_covariance",
    "process_noise",
    "static_noise",
    "slide_noise",
    "filter_noise",
    "transitions",
    "model_transition",
    "odometry_covariance",
    "pixel_scale",
    "update_pixel_sigma",
    "mean_position",
    "H_POSITION",
    "V_STATIC_VAR",
]

_I2 = np.eye(2)
H_POSITION = np.eye(2, 4)  # the tracker measures the position of the state (X, Y, vX, vY)
FB_TO_SIGMA = 1.488  # median of the larger component of a forward-backward error, in tracking sigmas


def mean_position(mu: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Position (K, 2) [m] of the two-model mixture: model probabilities ``mu`` (K, 2), states ``x``
    (K, 2, 4) or their positions (K, 2, 2)."""
    return mu[:, 0, None] * x[:, 0, :2] + mu[:, 1, None] * x[:, 1, :2]


def floor_covariance(
    camera: HyperbolicMirror,
    points_robot_m: np.ndarray,
    pixels_uv: np.ndarray,
    *,
    pixel_sigma: float,
    radial_sigma_px: float,
    pixel_cov: np.ndarray | None = None,
) -> np.ndarray:
    """Floor covariance ``R = J^-1 S_px J^-T`` of tracked pixels, (N, 2, 2) [m^2].

    Parameters
    ----------
    camera : HyperbolicMirror
    points_robot_m : ndarray, shape (N, 2)
        The pixels' floor points [m] (where the Jacobian of eq. 10 is evaluated).
    pixels_uv : ndarray, shape (N, 2)
        The pixels [px], for the image-radial direction.
    pixel_sigma, radial_sigma_px : float
        Isotropic and extra radial 1-sigma pixel noise [px].
    pixel_cov : ndarray, shape (N, 2, 2), optional
        Replaces the isotropic term ``pixel_sigma^2 I`` (e.g. Lucas-Kanade's own covariance from
        :func:`probdet.tracking.lk_covariance`) [px^2].

    Returns
    -------
    ndarray, shape (N, 2, 2)
        Floor covariance in the robot frame [m^2].
    """
    Jinv = inv2(camera.jacobian(points_robot_m))
    ru = pixels_uv[:, 0] - camera.cx
    rv = pixels_uv[:, 1] - camera.cy
    k = radial_sigma_px / np.sqrt(np.maximum(ru * ru + rv * rv, 1e-24))  # radial sigma / r
    S_px = outer2(np.stack([k * ru, k * rv], axis=1))
    S_px += pixel_sigma**2 * _I2 if pixel_cov is None else pixel_cov
    return sandwich2(Jinv, S_px)


def pixel_scale(rim: np.ndarray, params: ProbParams) -> np.ndarray:
    """(N,) factor on the tracking noise: the main window's side over the rim window's where ``rim`` (N,).

    Lucas-Kanade's error falls as the square root of the window's pixel count, i.e. as its side.
    """
    return np.where(rim, params.rim_noise_scale, 1.0)


def _scale_or_none(rim: np.ndarray | None, params: ProbParams) -> np.ndarray | None:
    return None if rim is None or not rim.any() else pixel_scale(rim, params)


def odometry_covariance(motion: np.ndarray, params: ProbParams) -> np.ndarray:
    """Covariance (3, 3) [m^2, m rad, rad^2] of the odometry step ``motion`` (3,) (dX, dY, dTheta);
    zeros in the no-odometry-noise ablation."""
    return params.odometry.motion_covariance(motion) if params.process.odometry_noise else np.zeros((3, 3))


def transitions(motion: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """F (2, 4, 4) and B (2, 4, 2) of the static and the moving model for the odometry step
    ``motion`` (3,) over ``dt`` [s]; the control input is (dX, dY)."""
    Fp, _ = eq12_jacobians(np.zeros((0, 2)), motion)
    F = np.zeros((2, 4, 4))
    F[0, :2, :2] = Fp  # static: p' = R p + d, v' = 0
    F[1, :2, :2] = Fp  # moving: p' = R (p + v dt) + d, v' = R v
    F[1, :2, 2:] = Fp * dt
    F[1, 2:, 2:] = Fp
    B = np.zeros((2, 4, 2))
    B[:, 0, 0] = B[:, 1, 1] = 1.0
    return F, B


def model_transition(dt: float, params: ProbParams) -> np.ndarray:
    """Markov matrix (2, 2) of the static/moving switch over ``dt`` [s] (rows: from, columns: to)."""
    a = 1.0 - np.exp(-params.evidence.start_rate * dt)
    b = 1.0 - np.exp(-params.evidence.stop_rate * dt)
    return np.array([[1.0 - a, a], [b, 1.0 - b]])


def measurement_covariance(
    camera: HyperbolicMirror,
    points: np.ndarray,
    pixels: np.ndarray,
    *,
    noise: MeasurementNoise,
    pixel_sigma: float,
    radial_sigma_px: float = 0.0,
    tensor: np.ndarray | None = None,
    fb_error_px: np.ndarray | None = None,
    scale: np.ndarray | None = None,
) -> np.ndarray:
    """Floor covariance (N, 2, 2) [m^2] of tracked pixels (N, 2) [px] at floor points (N, 2) [m].

    With ``tensor`` (N, 3), Lucas-Kanade's aperture shape (:func:`probdet.tracking.lk_covariance`);
    ``scale`` (N,) multiplies the tracking noise (the rim window); a forward-backward error
    ``fb_error_px`` (N,) [px] inflates the isotropic term by ``(fb / 1.488)^2`` (a track that does not
    retrace itself is a poor measurement; NaN: not checked). In the ``jacobian_noise`` ablation every
    point gets ``iso_sigma_m^2 I``.
    """
    if not noise.jacobian_noise:
        return np.tile(noise.iso_sigma_m**2 * np.eye(2), (points.shape[0], 1, 1))
    return _measurement_cov(
        camera,
        points,
        pixels,
        tensor,
        fb_error_px,
        scale,
        float(pixel_sigma),
        float(radial_sigma_px),
        float(noise.aperture_power),
    )


def _measurement_cov_numpy(
    camera: HyperbolicMirror,
    points: np.ndarray,
    pixels: np.ndarray,
    tensor: np.ndarray | None,
    fb_error_px: np.ndarray | None,
    scale: np.ndarray | None,
    pixel_sigma: float,
    radial_sigma_px: float,
    aperture_power: float,
) -> np.ndarray:
    """:func:`measurement_covariance` with the mirror-Jacobian noise, in numpy."""
    pixel_cov = None
    if tensor is not None and aperture_power > 0:
        pixel_cov = lk_covariance(tensor, pixel_sigma=pixel_sigma, aperture_power=aperture_power)
    if scale is not None:
        base = pixel_cov if pixel_cov is not None else pixel_sigma**2 * _I2[None]
        pixel_cov = base * scale[:, None, None] ** 2
    if fb_error_px is not None:
        own = np.nan_to_num(fb_error_px / FB_TO_SIGMA) ** 2
        base = pixel_cov if pixel_cov is not None else pixel_sigma**2 * _I2[None]
        pixel_cov = base + own[:, None, None] * _I2
    return floor_covariance(
        camera, points, pixels, pixel_sigma=pixel_sigma, radial_sigma_px=radial_sigma_px, pixel_cov=pixel_cov
    )


def slide_noise(du: np.ndarray, tensor: np.ndarray, Jinv: np.ndarray, edge_slide: float) -> np.ndarray:
    """Floor covariance (N, 2, 2) [m^2] of a tracked point sliding along its edge for one step.

    A window on an edge pins the motion across the edge only; along it the tracker follows the
    edge's own, motion-invariant pixels and lags the true motion. The lag is process noise along the
    edge's image direction w, of 1-sigma ``edge_slide * edginess * |w . du|``, ``du`` (N, 2) the
    predicted image motion of a static point [px], mapped to the floor by ``Jinv`` (N, 2, 2) [m/px].
    """
    weak, edginess = aperture(tensor)
    a = edge_slide * edginess * np.abs(weak[:, 0] * du[:, 0] + weak[:, 1] * du[:, 1])
    wf = (Jinv @ weak[:, :, None])[:, :, 0]  # the edge direction on the floor [m/px]
    return outer2(wf * a[:, None])


def static_noise(
    J: np.ndarray,
    du: np.ndarray,
    tensor: np.ndarray,
    dt: float,
    G: np.ndarray,
    S_odo: np.ndarray,
    process: ProcessNoise,
    scale: np.ndarray | None = None,
) -> np.ndarray:
    """Position process noise (N, 2, 2) [m^2] of static points over one step of ``dt`` [s].

    The tracker's drift in time and its error proportional to the predicted image motion ``du``
    (N, 2) [px], both isotropic in the image and times ``scale`` (N,)^2 when given (the rim window),
    plus sliding along an edge (:func:`slide_noise`), all mapped to the floor by the inverse of the
    mirror Jacobian ``J`` (N, 2, 2) [px/m]; plus the odometry covariance ``S_odo`` (3, 3) through
    eq. 12's Jacobian ``G`` (N, 2, 3).
    """
    Jinv = inv2(J)
    jitter_px2 = process.static_jitter_px**2 * dt + process.motion_jitter**2 * (du[:, 0] ** 2 + du[:, 1] ** 2)
    if scale is not None:
        jitter_px2 = jitter_px2 * scale**2
    pos = jitter_px2[:, None, None] * sandwich2_t(Jinv) + G @ S_odo @ G.transpose(0, 2, 1)
    if process.edge_slide > 0:
        pos += slide_noise(du, tensor, Jinv, process.edge_slide)
    return pos


def process_noise(
    camera: HyperbolicMirror,
    params: ProbParams,
    motion: np.ndarray,
    dt: float,
    points: np.ndarray,
    tensor: np.ndarray,
    *,
    S_odo: np.ndarray,
    rim: np.ndarray | None = None,
) -> np.ndarray:
    """Process noise Q (N, 2, 4, 4) of both models for one step of tracks at ``points`` (N, 2) [m].

    ``motion`` (3,) is the odometry step, ``S_odo`` (3, 3) its covariance, ``tensor`` (N, 3) each
    track's window gradient matrix (edge sliding), ``rim`` (N,) the tracks followed with the rim window.
    Each model's velocity noise (``V_STATIC_VAR`` for the static one, white acceleration for the
    moving one) plus, on the position, the static point's noise (:func:`static_noise`).
    """
    _, G = eq12_jacobians(points, motion)
    n = points.shape[0]
    q = params.process.accel_sigma**2
    base = np.zeros((2, 4, 4))  # what every track shares: the models' velocity noise
    base[0, 2:, 2:] = V_STATIC_VAR * _I2
    base[1, :2, :2] = q * dt**3 / 3.0 * _I2
    base[1, :2, 2:] = base[1, 2:, :2] = q * dt**2 / 2.0 * _I2
    base[1, 2:, 2:] = q * dt * _I2
    if params.measurement.jacobian_noise:
        J = camera.jacobian(points)
        du = (J @ (apply_eq12(points, motion) - points)[:, :, None])[:, :, 0]  # static point [px]
        pos = static_noise(J, du, tensor, dt, G, S_odo, params.process, _scale_or_none(rim, params))
    else:
        iso = params.measurement.iso_sigma_m
        pos = np.broadcast_to((iso**2 * dt) * _I2, (n, 2, 2)) + G @ S_odo @ G.transpose(0, 2, 1)
    Q = np.repeat(base[None], n, axis=0)
    Q[:, :, :2, :2] += pos[:, None]
    return Q


def filter_noise(
    camera: HyperbolicMirror,
    params: ProbParams,
    state: IMMState,
    z: np.ndarray,
    ok: np.ndarray,
    tracked_uv: np.ndarray,
    fb_error_px: np.ndarray,
    rim: np.ndarray,
    tensor: np.ndarray,
    motion: np.ndarray,
    S_odo: np.ndarray,
    dt: float,
    pixel_sigma: float,
) -> tuple[np.ndarray, np.ndarray]:
    """The noise of one IMM cycle of L tracks: measurement R (L, 2, 2) [m^2], process Q (L, 2, 4, 4).

    ``state`` holds the tracks (x (L, 2, 4), mu (L, 2)); ``z`` (L, 2) [m] are their floor
    measurements where ``ok`` (L,) (R is the identity elsewhere), from the tracked pixels
    ``tracked_uv`` (L, 2) with forward-backward errors ``fb_error_px`` (L,); ``rim`` (L,) marks the
    rim window, ``tensor`` (L, 3) the windows' gradient matrices; ``motion`` (3,) and ``S_odo``
    (3, 3) are the odometry step and its covariance over ``dt`` [s]. Q is evaluated at each track's
    mixture position. With Numba one compiled loop over the tracks; its twin covers the
    mirror-Jacobian noise only, so the ``jacobian_noise`` ablation always takes the numpy form.
    """
    kernel = _filter_noise if params.measurement.jacobian_noise else _filter_noise_numpy
    return kernel(
        camera, params, state, z, ok, tracked_uv, fb_error_px, rim, tensor, motion, S_odo, dt, float(pixel_sigma)
    )


def _filter_noise_numpy(
    camera: HyperbolicMirror,
    params: ProbParams,
    state: IMMState,
    z: np.ndarray,
    ok: np.ndarray,
    tracked_uv: np.ndarray,
    fb_error_px: np.ndarray,
    rim: np.ndarray,
    tensor: np.ndarray,
    motion: np.ndarray,
    S_odo: np.ndarray,
    dt: float,
    pixel_sigma: float,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`filter_noise` in numpy: :func:`measurement_covariance` and :func:`process_noise`."""
    R = np.empty((z.shape[0], 2, 2))
    R[:] = _I2
    if ok.any():
        R[ok] = measurement_covariance(
            camera,
            z[ok],
            tracked_uv[ok],
            noise=params.measurement,
            pixel_sigma=pixel_sigma,
            tensor=tensor[ok],
            fb_error_px=fb_error_px[ok],
            scale=_scale_or_none(rim[ok], params),
        )
    pos = mean_position(state.mu, state.x)
    Q = process_noise(camera, params, motion, dt, pos, tensor, S_odo=S_odo, rim=rim)
    return R, Q


def update_pixel_sigma(pixel_sigma: float, fb_error_px: np.ndarray, noise: MeasurementNoise) -> float:
    """The online tracked-pixel noise [px] after one frame's forward-backward errors ``fb_error_px`` (K,) [px].

    The forward-backward error is the difference of two tracking errors, ``N(0, 2 s^2)`` per axis;
    the median of its larger component is ``1.488 s``. Fewer than 10 finite errors (NaN: not
    checked) leave the estimate; a configured ``pixel_sigma`` > 0 is kept as it is.
    """
    if noise.pixel_sigma > 0:
        return pixel_sigma
    median, count = _finite_median(np.ascontiguousarray(fb_error_px, dtype=np.float64))
    if count < 10:
        return pixel_sigma
    est = max(float(median) / FB_TO_SIGMA, noise.pixel_sigma_min)
    return pixel_sigma + noise.pixel_sigma_rate * (est - pixel_sigma)


def _finite_median_numpy(values: np.ndarray) -> tuple[float, int]:
    """Median of the finite entries of ``values`` (N,) and their count (NaN median when there are none)."""
    finite = values[np.isfinite(values)]
    return (float(np.median(finite)) if finite.size else np.nan), int(finite.size)


# each kernel's one dispatch point (probdet._jit): the compiled twin with Numba, else the numpy form
_measurement_cov = twin(_noise_compiled.measurement_cov, _measurement_cov_numpy)
_filter_noise = twin(_noise_compiled.filter_noise, _filter_noise_numpy)
_finite_median = twin(_noise_compiled.finite_median, _finite_median_numpy)
