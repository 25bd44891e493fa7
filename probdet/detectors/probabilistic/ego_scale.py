"""Online calibration of the wheel odometry from the static points: a small Kalman filter on its factors.

A differential drive whose wheel radii or wheel base are off reports mis-scaled steps: distance by
about ``1 + e_radius``, rotation by about ``(1 + e_radius) / (1 + e_base)``, and a left-right radius
difference turns a straight drive by a yaw proportional to the distance (``probdet.sim.wheel_odometry``
spells the physics out). With the eq. 12 step ``m = (dX, dY, dTheta)`` of the odometry, the true step is

    ``m_true = (c_t dX, c_t dY, c_r dTheta + beta dX)``  (linear in the factors ``c = (c_t, c_r, beta)``),

``c_t`` the translation factor [1], ``c_r`` the rotation factor [1] and ``beta`` a yaw per metre
driven [rad/m] (``dX`` is minus the forward step). The factors are constant or drift slowly (a slip
burst), so they are a random walk, estimated from the points that are confidently static:

1. Each such point's static-model innovation ``y_i`` (floor displacement observed minus predicted
   with the corrected step) is ``G_i dm + n_i``, ``G_i`` (2, 3) eq. 12's Jacobian with respect to the
   step, ``dm`` the frame's step error and ``n_i`` the point's own noise (its innovation covariance
   without the odometry term, which all points share).
2. ``dm`` is their weighted least-squares fit, iteratively reweighted on each point's Mahalanobis
   residual, Huber then Tukey (a mover or a mis-tracked point that slipped through the selection is
   left out); its covariance is the fit's plus the odometry's per-step noise.
3. ``m_used + dm = D(m) c + w`` is a linear measurement of the factors (``D`` (3, 3) from the
   odometry step); a Kalman update with a Huber weight on the frame's innovation (a slip frame or a
   frame dominated by one object moves the factors by a bounded amount). The step used is the
   factors' own prediction ``m_used = D(m) c``, so that innovation ``nu = m_used + dm - D(m) c`` is
   the fitted step error ``dm`` itself.

Only points with a small probability of moving, older than one frame, at least ``min_points`` of
them, take part. A factor of prior sigma 0 is not estimated; by default that is the translation
factor and the yaw per metre (the rotation factor alone is estimated), because a static edge above
the floor moves in the image like a floor point with its translation scaled up by ``H / (H - h)``
(mirror focus at height ``H``, edge at ``h``): the static points' translation measures the heights
of the tracked edges as much as the wheels, their rotation is the same at every height. The
factors found up to frame ``t - 1`` correct the step of frame ``t`` before any track is predicted:
the current frame's points never judge the motion they are judged by.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from probdet.camera import HyperbolicMirror
from probdet.detectors.probabilistic.params import EgoScale
from probdet.filters import IMMUpdateResult
from probdet.mat2 import inv2, outer2
from probdet.odometry import eq12_jacobians
from probdet.tracking import aperture

__all__ = [
    "EgoFactors",
    "initial_factors",
    "corrected_motion",
    "motion_design",
    "frame_step_error",
    "along_edge_covariance",
    "update_factors",
    "point_translation_factors",
    "calibration_points",
]

_PRIOR = np.array([1.0, 1.0, 0.0])  # (c_t, c_r, beta): the odometry taken as it reports


@dataclass(frozen=True, slots=True)
class EgoFactors:
    """The odometry factors' estimate ``c = (c_t [1], c_r [1], beta [rad/m])`` and its covariance (3, 3)."""

    c: np.ndarray  # (3,)
    C: np.ndarray  # (3, 3)
    frames: int = 0  # frames whose static points updated the factors


def _prior_sigmas(params: EgoScale) -> np.ndarray:
    return np.array([params.trans_scale_sigma, params.rot_scale_sigma, params.yaw_bias_sigma])


def initial_factors(params: EgoScale) -> EgoFactors:
    """The prior: factors (1, 1, 0), 1-sigma ``trans_scale_sigma``, ``rot_scale_sigma``, ``yaw_bias_sigma``."""
    s = _prior_sigmas(params)
    return EgoFactors(_PRIOR.copy(), np.diag(s * s))


def motion_design(motion: np.ndarray) -> np.ndarray:
    """D (3, 3): the corrected step ``D c`` of the odometry step ``motion`` (3,) (dX, dY, dTheta) for factors c."""
    dx, dy, dth = (float(v) for v in motion)
    return np.array([[dx, 0.0, 0.0], [dy, 0.0, 0.0], [0.0, dth, dx]])


def observed_design(motion: np.ndarray, dt: float, params: EgoScale) -> np.ndarray:
    """D (3, 3) of :func:`motion_design` with the columns of the factors this step does not observe zeroed.

    A scale is seen only on a step long enough to be told from the per-step noise: the translation
    factor and the yaw per metre when the step is at least ``scale_min_speed * dt`` [m] long, the
    rotation factor when the turn is at least ``scale_min_turn_rate * dt`` [rad]. Below that the
    step's noise, not its scale, makes the static points' displacement (turning in place, the
    odometry reports millimetres of translation that are noise). A factor of prior sigma 0 is
    never estimated.
    """
    D = motion_design(motion)
    D[:, _prior_sigmas(params) == 0] = 0.0
    if params.trans_scale_source == "floor":  # the floor's texture measures the translation, not the points
        D[:2, 0] = 0.0
    if np.hypot(motion[0], motion[1]) < params.scale_min_speed * dt:
        D[:, 0] = 0.0
        D[2, 2] = 0.0
    if abs(float(motion[2])) < params.scale_min_turn_rate * dt:
        D[2, 1] = 0.0
    return D


def corrected_motion(factors: EgoFactors, motion: np.ndarray) -> np.ndarray:
    """The eq. 12 step (3,) of the odometry step ``motion`` (3,) [m, m, rad] corrected by ``factors``.

    Examples
    --------
    >>> f = EgoFactors(np.array([0.97, 1.02, 0.0]), np.eye(3))
    >>> corrected_motion(f, np.array([-0.01, 0.0, 0.02])).round(6).tolist()
    [-0.0097, 0.0, 0.0204]
    """
    return motion_design(motion) @ factors.c


def frame_step_error(
    points_m: np.ndarray, y: np.ndarray, S: np.ndarray, motion: np.ndarray, huber: float, tukey: float
) -> tuple[np.ndarray, np.ndarray] | None:
    """The frame's step error ``dm`` (3,) [m, m, rad] and its covariance (3, 3) from static points.

    Iteratively reweighted least squares: two passes with Huber weights (bound ``huber``), which
    never drop a point and so always converge, then three with Tukey's biweight (``tukey``), which
    drops what lies beyond it: a group of points that moves together (a person not yet called
    moving) bends a Huber fit by a fraction of a sigma, and is then left out altogether.

    Parameters
    ----------
    points_m : ndarray, shape (N, 2)
        The points at the previous frame [m] (where eq. 12's Jacobian is evaluated).
    y : ndarray, shape (N, 2)
        Their static-model innovations [m].
    S : ndarray, shape (N, 2, 2)
        Their innovation covariances without the shared odometry term [m^2].
    motion : ndarray, shape (3,)
        The step they were predicted with.
    huber, tukey : float
        Bounds on each point's Mahalanobis residual [sigma].

    Returns
    -------
    (ndarray (3,), ndarray (3, 3)) or None
        None when the weighted points do not determine the three components.
    """
    _, G = eq12_jacobians(points_m, motion)  # (N, 2, 3)
    Sinv = inv2(S)
    GtSi = np.einsum("nji,njk->nik", G, Sinv)  # (N, 3, 2)
    A_i = GtSi @ G  # (N, 3, 3)
    b_i = np.einsum("nij,nj->ni", GtSi, y)  # (N, 3)
    w = np.ones(len(y))
    dm = np.zeros(3)
    for k in range(5):
        r = y - G @ dm
        d = np.sqrt(np.maximum(np.einsum("ni,nij,nj->n", r, Sinv, r), 0.0))
        if k < 2:
            w = np.where(d > huber, huber / np.maximum(d, 1e-12), 1.0)
        else:
            w = np.square(np.clip(1.0 - np.square(d / tukey), 0.0, None))
        A = np.einsum("n,nij->ij", w, A_i)
        if np.count_nonzero(w) < 3 or np.linalg.cond(A) > 1e12:
            return None
        dm = np.linalg.solve(A, w @ b_i)
    return dm, np.linalg.inv(A)


def along_edge_covariance(
    camera: HyperbolicMirror, points_m: np.ndarray, tensor: np.ndarray, edge_px: float
) -> np.ndarray:
    """Floor covariance (N, 2, 2) [m^2] of what a tracking window on an edge does not see: its motion along the edge.

    Lucas-Kanade on an edge measures the motion across it only; along it the window stays behind
    (the aperture problem). That error is not noise but a bias shared by every point on a similar
    edge (far wall bases all run round the image, along the direction a turn moves them), so the
    calibration leaves the along-edge component out: 1-sigma ``edge_px * e / (1 - e + 0.05)`` [px]
    along each window's weak direction (``e`` its edginess in [0, 1], ``tensor`` (N, 3) its gradient
    matrix), mapped to the floor at ``points_m`` (N, 2) [m].
    """
    weak, e = aperture(tensor)
    wf = (inv2(camera.jacobian(points_m)) @ weak[:, :, None])[:, :, 0]  # [m/px]
    return outer2(wf * (edge_px * e / (1.0 - e + 0.05))[:, None])


def update_factors(
    factors: EgoFactors,
    params: EgoScale,
    motion: np.ndarray,
    dt: float,
    points_m: np.ndarray,
    p_moving: np.ndarray,
    age_s: np.ndarray,
    measured: np.ndarray,
    res: IMMUpdateResult,
    S_odo: np.ndarray,
    camera: HyperbolicMirror,
    tensor: np.ndarray,
    floor_reading: tuple[float, float] | None = None,
) -> EgoFactors:
    """The factors after one frame: random walk over ``dt`` [s], then the update from the static points.

    ``motion`` (3,) is the odometry's step; the tracks were predicted with the step ``factors``
    correct it to (:func:`corrected_motion`). The L tracks' previous positions ``points_m`` (L, 2) [m],
    probabilities of moving ``p_moving`` (L,) before the frame, ages ``age_s`` (L,) [s], ``measured``
    (L,) bool and the IMM cycle's result ``res`` (model 0 static) select and weigh the points, their
    windows' gradient matrices ``tensor`` (L, 3) take the along-edge part out
    (:func:`along_edge_covariance`); ``S_odo`` (3, 3) is the step's per-step noise. With
    ``trans_scale_source: floor`` the points do not measure the translation factor; ``floor_reading``
    ``(delta, var)`` (:meth:`probdet.detectors.frontend.FrontEnd.floor_step_error`: the true translation
    ``1 + delta`` times the odometry's, of variance ``var``) does, as a direct measurement of ``c_t``.
    """
    walk = np.array([params.scale_walk, params.scale_walk, params.yaw_bias_walk]) * (_prior_sigmas(params) > 0)
    C = factors.C + np.diag(walk * walk) * dt
    c, C, frames = _points_update(factors, params, motion, dt, C, points_m, p_moving, age_s, measured, res, S_odo,
                                  camera, tensor)  # fmt: skip
    if floor_reading is not None and params.trans_scale_source == "floor" and params.trans_scale_sigma > 0:
        c, C = _floor_update(c, C, floor_reading, params.scale_frame_huber)
    return EgoFactors(c, C, frames)


def _floor_update(
    c: np.ndarray, C: np.ndarray, reading: tuple[float, float], huber: float
) -> tuple[np.ndarray, np.ndarray]:
    """A scalar Kalman update of ``c_t`` by the floor's reading ``(delta, var)``: ``c_t`` measured as ``1 + delta``
    with variance ``var``, the innovation Huber-bounded at ``huber`` [sigma] by inflating ``var``."""
    delta, var = (float(v) for v in reading)
    if not (np.isfinite(delta) and np.isfinite(var) and var > 0):
        return c, C
    nu = 1.0 + delta - c[0]
    s = C[0, 0] + var
    d = abs(nu) / np.sqrt(s)
    if d > huber:
        var *= d / huber
        s = C[0, 0] + var
    K = C[:, 0] / s
    c_new = c + K * nu
    C_new = C - np.outer(K, C[0, :])
    return c_new, 0.5 * (C_new + C_new.T)


def _points_update(
    factors: EgoFactors,
    params: EgoScale,
    motion: np.ndarray,
    dt: float,
    C: np.ndarray,
    points_m: np.ndarray,
    p_moving: np.ndarray,
    age_s: np.ndarray,
    measured: np.ndarray,
    res: IMMUpdateResult,
    S_odo: np.ndarray,
    camera: HyperbolicMirror,
    tensor: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, int]:
    """:func:`update_factors`' update from the static points, after the random walk (``C``)."""
    c = factors.c
    D = observed_design(motion, dt, params)
    if not np.any(D):  # no factor observed on this step: the points are not even selected
        return c, C, factors.frames
    points = calibration_points(
        factors, params, motion, points_m, p_moving, age_s, measured, res, S_odo, camera, tensor
    )
    if points is None:
        return c, C, factors.frames
    pts, y, S, used = points
    fit = frame_step_error(pts, y, S, used, params.scale_huber, params.scale_tukey)
    if fit is None:
        return c, C, factors.frames
    # the measured true step used + dm less its prediction D(motion) c = used (the columns left out of D
    # do not change the prediction): the innovation is the fitted step error
    nu, Cdm = fit
    N = Cdm + S_odo
    Sk = D @ C @ D.T + N
    d = float(np.sqrt(max(nu @ np.linalg.solve(Sk, nu), 0.0)))
    if d > params.scale_frame_huber:  # a frame far off the factors pulls by at most the Huber bound
        N = N * (d / params.scale_frame_huber)
        Sk = D @ C @ D.T + N
    K = C @ D.T @ np.linalg.inv(Sk)
    c_new = c + K @ nu
    IKD = np.eye(3) - K @ D
    C_new = IKD @ C @ IKD.T + K @ N @ K.T  # Joseph form
    return c_new, 0.5 * (C_new + C_new.T), factors.frames + 1


def calibration_points(
    factors: EgoFactors,
    params: EgoScale,
    motion: np.ndarray,
    points_m: np.ndarray,
    p_moving: np.ndarray,
    age_s: np.ndarray,
    measured: np.ndarray,
    res: IMMUpdateResult,
    S_odo: np.ndarray,
    camera: HyperbolicMirror,
    tensor: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray] | None:
    """The points that calibrate the factors this frame (:func:`update_factors`' arguments): their previous
    positions (N, 2) [m], static-model innovations (N, 2) [m], covariances without the shared odometry term and
    with the along-edge part (N, 2, 2) [m^2], and the step (3,) they were predicted with; None when fewer than
    ``scale_min_points`` are measured, confidently static and older than one frame."""
    use = measured & (p_moving <= params.scale_max_moving) & (age_s > 0.0)
    if np.count_nonzero(use) < params.scale_min_points:
        return None
    pts = points_m[use]
    used = corrected_motion(factors, motion)
    _, G = eq12_jacobians(pts, used)
    S = res.S[use, 0] - G @ S_odo @ G.transpose(0, 2, 1)  # the point's own noise, without the shared step noise
    if params.scale_edge_px > 0:
        S = S + along_edge_covariance(camera, pts, tensor[use], params.scale_edge_px)
    return pts, res.y[use, 0], S, used


def point_translation_factors(
    y: np.ndarray, S: np.ndarray, motion: np.ndarray, c_t: float
) -> tuple[np.ndarray, np.ndarray]:
    """Each static point's own reading of the translation factor, and its information (a diagnostic).

    With the translation part ``g = (dX, dY)`` of the step ``motion`` (3,) [m, m, rad] the tracks were
    predicted with, ``c_t`` times the odometry's (eq. 12's Jacobian with respect to the translation is the
    identity), a point whose static-model innovation is ``y`` (2,) [m], of covariance ``S`` (2, 2) [m^2],
    reads the factor as ``c_t (1 + g^T S^-1 y / g^T S^-1 g)``, with information ``g^T S^-1 g`` [1]: what the
    point alone says the step was, as a multiple of the odometry's, if it is a static point on the floor.
    An edge at height ``h`` under a mirror focus at ``H`` reads ``H / (H - h)`` times the floor's factor,
    whatever its range.

    Parameters
    ----------
    y : ndarray, shape (N, 2)
        The points' static-model innovations [m].
    S : ndarray, shape (N, 2, 2)
        Their covariances without the shared odometry term [m^2].
    motion : ndarray, shape (3,)
        The step they were predicted with, ``c_t`` times the odometry's translation.
    c_t : float
        The translation factor that step used [1].

    Returns
    -------
    (ndarray (N,), ndarray (N,))
        The factor each point reads [1] and its information [1]; NaN and 0 on a step without translation.
    """
    g = np.asarray(motion, dtype=float)[:2]
    Sinv = inv2(np.asarray(S, dtype=float))
    Sg = Sinv @ g  # (N, 2)
    info = Sg @ g
    with np.errstate(divide="ignore", invalid="ignore"):
        factor = c_t * (1.0 + np.einsum("ni,ni->n", Sg, np.asarray(y, dtype=float)) / info)
    return np.where(info > 0, factor, np.nan), np.where(info > 0, info, 0.0)
