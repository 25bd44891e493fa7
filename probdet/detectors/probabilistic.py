"""The probabilistic detector (DESIGN.md "The probabilistic method"), ours.

Every ray holds one point track, seeded at the ray's floor boundary point and followed frame to
frame by pyramidal Lucas-Kanade. A track is a two-model IMM over the state
``s = (X, Y, vX, vY)`` in the robot frame [m, m/s]:

* static: ``p' = R p + d`` (eq. 12 with the odometry step), ``v' = 0``;
* moving: constant velocity in the moving robot frame, ``p' = R (p + v dt) + d``, ``v' = R v``.

Each measurement is the tracked pixel mapped to the floor; its covariance comes from the mirror,
``R = J^-1 S_px J^-T`` with ``J = d(u, v)/d(X, Y)`` of eq. 10 and
``S_px = pixel_sigma^2 I + radial_sigma^2 r r^T`` (r the image-radial unit vector): far points get
large, radially stretched covariances, the paper's "a few pixels become a few metres" modelled.
The odometry noise enters both models through the Jacobian of eq. 12 with respect to
(dX, dY, dTheta). The CE becomes a chi-square gate on the static model's innovation at the
configured confidence; a point failing it is re-detected with ``sigma - dsigma`` on its ray and
re-gated (the paper's dynamic threshold). A point is called moving when the IMM's posterior
probability of the moving model reaches the same confidence; that probability is its score.
"""

from __future__ import annotations

from dataclasses import dataclass, field, replace
from typing import Any

import cv2
import numpy as np
from scipy.stats import chi2

from probdet import _compiled
from probdet.camera import HyperbolicMirror
from probdet.detectors.base import Detection, Frame
from probdet.detectors.frontend import FrameRecord, FrontEnd
from probdet.detectors.grouping import group_points
from probdet.detectors.paper import MOVING, STATIC, UNKNOWN, ClassifiedPoints
from probdet.errors import InputError
from probdet.filters import IMMState, imm_step
from probdet.floor import FloorParams
from probdet.mat2 import inv2, mahalanobis2, outer2, sandwich2, sandwich2_t
from probdet.odometry import OdometryNoise, apply_eq12, eq12_jacobians, relative_motion
from probdet.params import build_params
from probdet.tracking import LKParams, Track, aperture, lk_covariance, track_points, window_tensor

_I2 = np.eye(2)
_EMPTY, _EMPTY_TENSOR = np.zeros(0), np.zeros((0, 3))  # "not given" to the compiled kernels
_H_POSITION = np.eye(2, 4)  # the tracker measures the position of the state (X, Y, vX, vY)
_V_STATIC_VAR = 1e-6  # the static model's velocity noise [m^2/s^2 per step]: v stays 0

__all__ = ["ProbParams", "ProbabilisticDetector", "floor_covariance", "make_probabilistic"]


@dataclass(frozen=True, slots=True)
class ProbParams:
    """Parameters of the probabilistic detector (defaults from the physics, not from a data set)."""

    floor: FloorParams = field(default_factory=FloorParams)
    lk: LKParams = field(default_factory=lambda: LKParams(fb_levels=1))  # the forward-backward check
    # is local: back from the original point with one pyramid level (no change in F on 44
    # sequences, and half the backward pass's cost)
    odometry: OdometryNoise = field(default_factory=OdometryNoise)
    confidence: float = 0.95  # chi-square gate of the CE and posterior needed to call a point moving
    pixel_sigma: float = 0.0  # 1-sigma tracked-pixel noise [px]; 0: estimated online from the tracker's
    # forward-backward errors (starting from the camera file's pixel_sigma)
    pixel_sigma_min: float = 0.03  # lower bound of the online estimate [px]
    pixel_sigma_rate: float = 0.1  # weight of each frame in the online estimate [1]
    radial_sigma_px: float = 1.0  # extra 1-sigma along the ray of a new point: where the boundary was found [px]
    edge_slide: float = 1.0  # a tracked point on an edge slides along it by this fraction of its
    # predicted image motion per frame, times the window's edginess (process noise of both models)
    aperture_power: float = 2.0  # LK's along-edge error growth (tracking.lk_covariance): the
    # along-edge standard deviation grows with the window's eigenvalue ratio (power 2; power 1, the
    # noise-only bound, ignores that the tracker lags along edges); 0: isotropic
    jacobian_noise: bool = True  # ablation: False gives every point the isotropic iso_sigma_m
    iso_sigma_m: float = 0.05  # the isotropic, range-independent floor noise of that ablation [m]
    odometry_noise: bool = True  # ablation: False ignores odometry errors
    temporal: bool = True  # ablation: False restarts every track each frame (no evidence over time)
    static_jitter_px: float = 0.1  # random walk of a static point's image position [px / sqrt(s)]:
    # the tracker's slow drift whatever the motion, mapped to the floor through the mirror
    # Jacobian (so it is larger far away)
    motion_jitter: float = 0.05  # 1-sigma error of a static point's predicted image motion per
    # step, as a fraction of that motion [1] (isotropic in the image, mapped like the above): the
    # tracker's relative error on a displacement and the calibration's error in predicting it.
    # A textured floor under a 0.018 rad/frame turn is tracked at 96 % of its true motion
    gain_compensation: bool = True  # LK on the previous image times the global gain between frames
    # (an exposure or light change breaks brightness constancy for every window at once)
    accel_sigma: float = 1.0  # white-noise acceleration of a moving person: its velocity wanders by
    # this much per sqrt(second) [m / s^1.5]
    birth_speed_sigma: float = 1.5  # prior 1-sigma speed of a new track's moving model [m/s]
    start_rate: float = 0.0  # static -> moving switching rate of the IMM [1/s]: a static point is
    # floor or furniture, which does not start to move
    stop_rate: float = 0.2  # moving -> static switching rate of the IMM [1/s]: a person keeps moving
    # for some seconds at a time (mean 1 / stop_rate); a track left on a static point by a passing
    # mover, or whose mover stopped, thus returns to "static" instead of keeping the old evidence
    redetect: str = "new"  # which points failing the gate are re-detected with sigma - dsigma (the
    # paper's dynamic threshold): "new", those seeded in the previous frame, whose position the
    # boundary scan gave (a tracked point's position is the tracker's, and one frame pair cannot
    # overrule its evidence over frames); "all", every point about to be called moving; "off"
    min_model_probability: float = 1e-3  # floor of each model's probability: no hypothesis is ever
    # certain, so evidence can turn (a bounded log-likelihood ratio)
    prior_moving: float = 0.05  # probability that a newly seen point moves
    match_px: float = 3.0  # a track this close (along its ray) to the ray's boundary follows it [px]
    occlusion_jump_px: float = 6.0  # a boundary this much farther than one within the tracking
    # window's reach lies beside a nearer silhouette: no point is tracked there [px]; 0 switches off
    max_age_s: float = 10.0  # tracks are re-seeded at least this often [s]
    rim_window_px: int = 7  # Lucas-Kanade window of points whose main window would reach past the
    # mirror rim (odd, smaller than lk.window_px; 0: none, and no point is tracked that near the rim)
    # [px]: the rim is a fixed image edge, so a window across it is pulled toward zero image motion.
    # Its tracking error, drift included, is larger by the ratio of the window sides (Lucas-Kanade's
    # error falls as the square root of the window's pixel count); no pyramid, the search starting
    # at the static prediction
    recentre: bool = True  # each frame the next tracking window is centred on the filtered point
    # (projected back into the image), not on the raw tracker output: along an edge the tracker
    # slides, and chained windows would accumulate that slide
    sigma_start: float = 8.0  # eq. 9 threshold per ray, as the paper method
    sigma_min: float = 3.0
    dsigma: float = 0.5
    sigma_recover: float = 0.01
    group_deg: float = 10.0  # grouping of moving points (paper Section 4.1) [deg]
    group_m: float = 0.8  # neighbours this close on the floor also group: one person's legs [m]
    min_points: int = 1
    history: int = 4  # frames kept (only the previous one is used)

    def __post_init__(self) -> None:
        if not self.motion_jitter >= 0:
            raise InputError(f"motion_jitter={self.motion_jitter} must be >= 0")
        if not 0.5 <= self.confidence < 1.0:
            raise InputError(f"confidence={self.confidence} must be in [0.5, 1)")
        positive = ("radial_sigma_px", "iso_sigma_m", "static_jitter_px", "accel_sigma",
                    "birth_speed_sigma", "match_px", "max_age_s", "dsigma")
        for name in positive:
            if not getattr(self, name) > 0:
                raise InputError(f"{name}={getattr(self, name)} must be > 0")
        if self.pixel_sigma < 0 or self.start_rate < 0 or self.stop_rate < 0 or self.sigma_recover < 0:
            raise InputError("pixel_sigma, start_rate, stop_rate and sigma_recover must be >= 0")
        if not 0 <= self.min_model_probability < 0.5:
            raise InputError(f"min_model_probability={self.min_model_probability} must be in [0, 0.5)")
        if not 0 < self.prior_moving < 1:
            raise InputError(f"prior_moving={self.prior_moving} must be in (0, 1)")
        if not 0 < self.sigma_min <= self.sigma_start:
            raise InputError("need 0 < sigma_min <= sigma_start")
        if self.redetect not in ("new", "all", "off"):
            raise InputError(f"redetect={self.redetect!r} must be 'new', 'all' or 'off'")
        if self.rim_window_px != 0 and not (3 <= self.rim_window_px < self.lk.window_px
                                            and self.rim_window_px % 2 == 1):
            raise InputError(f"rim_window_px={self.rim_window_px} must be 0 or an odd integer in "
                             f"[3, lk.window_px={self.lk.window_px})")


def _mean_position(mu: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Position (K, 2) [m] of the two-model mixture: model probabilities ``mu`` (K, 2), states ``x``
    (K, 2, 4) or their positions (K, 2, 2)."""
    return mu[:, 0, None] * x[:, 0, :2] + mu[:, 1, None] * x[:, 1, :2]


def floor_covariance(camera: HyperbolicMirror, points_robot_m: np.ndarray, pixels_uv: np.ndarray, *,
                     pixel_sigma: float, radial_sigma_px: float,
                     pixel_cov: np.ndarray | None = None) -> np.ndarray:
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
    S_px += pixel_sigma ** 2 * _I2 if pixel_cov is None else pixel_cov
    return sandwich2(Jinv, S_px)


class ProbabilisticDetector:
    """Kalman/IMM point tracks with mirror-Jacobian noise; ``step(frame)`` per frame.

    Tracks live in a fixed bank of slots (no reallocation). Each frame every ray whose boundary
    point is not already followed by a track (within ``bin`` of one degree and ``match_px`` along
    the ray) gets a new one; a track dies when Lucas-Kanade loses it, when it is no longer at the
    boundary of its direction, when another track follows the same boundary point, or when it
    is older than ``max_age_s``.
    """

    def __init__(self, camera: HyperbolicMirror, params: ProbParams, *, free_space: Any):
        self.camera = camera
        self.params = params
        # the rim margin of the boundary scan follows the smallest window that tracks there
        self.front = FrontEnd(camera, params.floor, free_space, history=params.history,
                              window_px=params.rim_window_px or params.lk.window_px, max_sigma=params.sigma_start)
        # no pyramid at the rim: each rim point's search starts at its static prediction, and a point
        # there is 3 m or more away, where a mover's own motion is about a pixel a frame
        self.rim_lk = replace(params.lk, window_px=params.rim_window_px, levels=0) if params.rim_window_px else None
        # points beyond this image radius would have their main window reach past the rim [px]
        self.rim_radius_px = camera.r_max_px - (params.lk.window_px + 1) / 2
        n_rays = params.floor.n_rays
        cap = 2 * n_rays
        self.sigma = np.full(n_rays, params.sigma_start)
        self.pixel_sigma = params.pixel_sigma or camera.pixel_sigma
        self._camera_constants = np.array([camera.cx, camera.cy, camera.h, camera.mount_x, camera.mount_y, camera.b,
                                           camera.c, camera.f])  # for the compiled noise models
        self.gate = float(chi2.ppf(params.confidence, df=2))
        self.state = IMMState(np.zeros((cap, 2, 4)), np.tile(np.eye(4), (cap, 2, 1, 1)),
                              np.tile([1.0 - params.prior_moving, params.prior_moving], (cap, 1)))
        self.alive = np.zeros(cap, dtype=bool)
        self.pixels = np.full((cap, 2), np.nan)
        self.age_s = np.zeros(cap)
        self.last: ClassifiedPoints | None = None
        self.last_d2 = np.full(cap, np.nan)  # static-model squared Mahalanobis distance, last frame
        self.last_measured = np.zeros(cap, dtype=bool)
        self._gain_sample: np.ndarray | None = None  # flat pixel indices for the global gain

    # ------------------------------------------------------------------ models
    def _models(self, motion: np.ndarray, dt: float, points: np.ndarray, tensor: np.ndarray,
                rim: np.ndarray | None = None, S_odo: np.ndarray | None = None):
        """F (2, 4, 4), B (2, 4, 2) and per-track Q (N, 2, 4, 4) of the two models for one step.

        ``tensor`` (N, 3) holds each track's window gradient matrix, for the edge-sliding term;
        ``rim`` (N,) marks the tracks followed with the rim window; ``S_odo`` (3, 3) is the step's
        odometry covariance (:meth:`_odometry_cov` when not given).
        """
        p = self.params
        _, G = eq12_jacobians(points, motion)
        F, B = self._transitions(motion, dt)
        n = points.shape[0]
        q = p.accel_sigma ** 2
        base = np.zeros((2, 4, 4))  # what every track shares: the models' velocity noise
        base[0, 2:, 2:] = _V_STATIC_VAR * _I2
        base[1, :2, :2] = q * dt ** 3 / 3.0 * _I2
        base[1, :2, 2:] = base[1, 2:, :2] = q * dt ** 2 / 2.0 * _I2
        base[1, 2:, 2:] = q * dt * _I2
        S_odo = self._odometry_cov(motion) if S_odo is None else S_odo
        if p.jacobian_noise:
            J = self.camera.jacobian(points)
            du = (J @ (apply_eq12(points, motion) - points)[:, :, None])[:, :, 0]  # static point [px]
            pos = self._static_noise(J, du, tensor, dt, G, S_odo, rim)
        else:
            pos = np.broadcast_to((p.iso_sigma_m ** 2 * dt) * _I2, (n, 2, 2)) + G @ S_odo @ G.transpose(0, 2, 1)
        Q = np.repeat(base[None], n, axis=0)
        Q[:, :, :2, :2] += pos[:, None]
        return F, B, Q

    @staticmethod
    def _transitions(motion: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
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

    def _odometry_cov(self, motion: np.ndarray) -> np.ndarray:
        """Covariance (3, 3) [m^2, m rad, rad^2] of the odometry step ``motion`` (3,) (dX, dY, dTheta);
        zeros in the no-odometry-noise ablation."""
        return self.params.odometry.motion_covariance(motion) if self.params.odometry_noise else np.zeros((3, 3))

    def _filter(self, sub: IMMState, pos: np.ndarray, z: np.ndarray, ok: np.ndarray, tr: Track, rim: np.ndarray,
                tensor: np.ndarray, motion: np.ndarray, dt: float, S_odo: np.ndarray) -> tuple[IMMState, np.ndarray]:
        """One IMM cycle of the L live tracks ``sub``; returns the posterior and the static model's
        squared Mahalanobis distance (L,) (NaN where not measured).

        ``pos`` (L, 2) [m] are the tracks' mixture positions, ``z`` (L, 2) [m] their floor
        measurements where ``ok`` (L,), ``tr`` the Lucas-Kanade result they came from, ``rim`` (L,)
        the tracks followed with the rim window, ``tensor`` (L, 3) their windows' gradient
        matrices, ``motion`` (3,) and ``S_odo`` (3, 3) the odometry step and its covariance. With
        Numba the noise models of every track are one compiled call
        (:func:`probdet._compiled.filter_inputs_into`; the numpy form, :meth:`_meas_cov` and
        :meth:`_models`, is its reference and the path of the ablations), and the cycle is
        :func:`probdet.filters.imm_step`.
        """
        p = self.params
        if _compiled.AVAILABLE and p.jacobian_noise:
            n = z.shape[0]
            Rz, Q = np.empty((n, 2, 2)), np.empty((n, 2, 4, 4))
            _compiled.filter_inputs_into(
                sub.x, sub.mu, z, ok, np.ascontiguousarray(tr.pixels_uv), np.ascontiguousarray(tr.fb_error_px),
                self._pixel_scale(rim), tensor, self._camera_constants, motion, S_odo, float(self.pixel_sigma),
                float(p.aperture_power), p.static_jitter_px ** 2 * dt, float(p.motion_jitter), float(p.edge_slide),
                p.accel_sigma ** 2, dt, _V_STATIC_VAR, Rz, Q)
            F, B = self._transitions(motion, dt)
        else:
            Rz = np.empty((z.shape[0], 2, 2))
            Rz[:] = _I2
            if ok.any():
                Rz[ok] = self._meas_cov(z[ok], tr.pixels_uv[ok], tensor=tensor[ok], fb_error_px=tr.fb_error_px[ok],
                                        rim=rim[ok])
            F, B, Q = self._models(motion, dt, pos, tensor, rim, S_odo)
        post, res = imm_step(sub, F, Q, self._transition(dt), z, _H_POSITION, Rz, B=B, u=motion[:2], mask=ok)
        return post, res.d2[:, 0]

    def _static_noise(self, J: np.ndarray, du: np.ndarray, tensor: np.ndarray, dt: float, G: np.ndarray,
                      S_odo: np.ndarray, rim: np.ndarray | None = None) -> np.ndarray:
        """Position process noise (N, 2, 2) [m^2] of static points over one step of ``dt`` [s].

        The tracker's drift in time and its error proportional to the predicted image motion
        ``du`` (N, 2) [px], both isotropic in the image and larger by the window-side ratio where
        ``rim`` (N,) (the tracker's error, as in :meth:`_meas_cov`), plus sliding along an edge
        (:meth:`_slide_noise`), all mapped to the floor by the inverse of the mirror Jacobian
        ``J`` (N, 2, 2) [px/m]; plus the odometry covariance ``S_odo`` (3, 3) through eq. 12's
        Jacobian ``G`` (N, 2, 3). The numpy form of :func:`probdet._compiled.static_noise_into`, which
        :meth:`_filter` runs (inside ``filter_inputs_into``) when Numba is installed.
        """
        p = self.params
        Jinv = inv2(J)
        jitter_px2 = p.static_jitter_px ** 2 * dt + p.motion_jitter ** 2 * (du[:, 0] ** 2 + du[:, 1] ** 2)
        if rim is not None and rim.any():
            jitter_px2 = jitter_px2 * self._pixel_scale(rim) ** 2
        pos = jitter_px2[:, None, None] * sandwich2_t(Jinv) + G @ S_odo @ G.transpose(0, 2, 1)
        if p.edge_slide > 0:
            pos += self._slide_noise(du, tensor, Jinv)
        return pos

    def _slide_noise(self, du: np.ndarray, tensor: np.ndarray, Jinv: np.ndarray) -> np.ndarray:
        """Floor covariance (N, 2, 2) of a tracked point sliding along its edge for one step.

        A window on an edge pins the motion across the edge only; along it the tracker follows
        the edge's own, motion-invariant pixels and lags the true motion. The lag is modelled as
        process noise along the edge's image direction w, of 1-sigma
        ``edge_slide * edginess * |w . du|``, ``du`` (N, 2) the predicted image motion of a static
        point [px], mapped to the floor by ``Jinv`` (N, 2, 2) [m/px].
        """
        weak, edginess = aperture(tensor)
        a = self.params.edge_slide * edginess * np.abs(weak[:, 0] * du[:, 0] + weak[:, 1] * du[:, 1])
        wf = (Jinv @ weak[:, :, None])[:, :, 0]  # the edge direction on the floor [m/px]
        return outer2(wf * a[:, None])

    def _meas_cov(self, points: np.ndarray, pixels: np.ndarray, radial_sigma_px: float = 0.0,
                  tensor: np.ndarray | None = None, fb_error_px: np.ndarray | None = None,
                  rim: np.ndarray | None = None) -> np.ndarray:
        """Floor covariance (N, 2, 2) of tracked pixels.

        With ``tensor``, LK's aperture shape; with ``fb_error_px`` (N,), each point's own
        forward-backward error inflates its isotropic term (a track that does not retrace itself
        is a poor measurement); ``rim`` (N,) marks pixels tracked with the rim window, whose
        tracking noise is larger by the ratio of the window sides.
        """
        p = self.params
        if not p.jacobian_noise:
            return np.tile(p.iso_sigma_m ** 2 * np.eye(2), (points.shape[0], 1, 1))
        if _compiled.AVAILABLE:
            out = np.empty((points.shape[0], 2, 2))
            rel = np.ascontiguousarray(pixels - (self.camera.cx, self.camera.cy))
            tensor = _EMPTY_TENSOR if tensor is None else np.ascontiguousarray(tensor)
            fb = _EMPTY if fb_error_px is None else np.ascontiguousarray(fb_error_px)
            scale = _EMPTY if rim is None or not rim.any() else self._pixel_scale(rim)
            _compiled.measurement_cov_into(self.camera.jacobian(points), rel, tensor, fb, scale,
                                           float(self.pixel_sigma), float(radial_sigma_px), float(p.aperture_power),
                                           out)
            return out
        pixel_cov = None
        if tensor is not None and p.aperture_power > 0:
            pixel_cov = lk_covariance(tensor, pixel_sigma=self.pixel_sigma,
                                      aperture_power=p.aperture_power)
        if rim is not None and rim.any():
            base = pixel_cov if pixel_cov is not None else self.pixel_sigma ** 2 * _I2[None]
            pixel_cov = base * self._pixel_scale(rim)[:, None, None] ** 2
        if fb_error_px is not None:
            own = np.nan_to_num(fb_error_px / 1.488) ** 2
            base = pixel_cov if pixel_cov is not None else self.pixel_sigma ** 2 * _I2[None]
            pixel_cov = base + own[:, None, None] * _I2
        return floor_covariance(self.camera, points, pixels, pixel_sigma=self.pixel_sigma,
                                radial_sigma_px=radial_sigma_px, pixel_cov=pixel_cov)

    def _pixel_scale(self, rim: np.ndarray) -> np.ndarray:
        """(N,) factor on the tracking noise: the main window's side over the rim window's where ``rim``."""
        return np.where(rim, self.params.lk.window_px / max(self.params.rim_window_px, 1), 1.0)

    def _update_pixel_sigma(self, fb_error_px: np.ndarray) -> None:
        """Online pixel noise from forward-backward errors (when ``pixel_sigma`` is 0).

        The forward-backward error is the difference of two tracking errors, ``N(0, 2 s^2)`` per
        axis; the median of its larger component is ``1.488 s``.
        """
        p = self.params
        if p.pixel_sigma > 0:
            return
        if _compiled.AVAILABLE:  # NaN: not checked
            median, count = _compiled.finite_median(np.ascontiguousarray(fb_error_px, dtype=np.float64))
        else:
            finite = fb_error_px[np.isfinite(fb_error_px)]
            median, count = (float(np.median(finite)) if finite.size else np.nan), finite.size
        if count < 10:
            return
        est = max(float(median) / 1.488, p.pixel_sigma_min)
        self.pixel_sigma += p.pixel_sigma_rate * (est - self.pixel_sigma)

    def _transition(self, dt: float) -> np.ndarray:
        a = 1.0 - np.exp(-self.params.start_rate * dt)
        b = 1.0 - np.exp(-self.params.stop_rate * dt)
        return np.array([[1.0 - a, a], [b, 1.0 - b]])

    # ------------------------------------------------------------------ tracks
    def _seed(self, uv: np.ndarray, donors: np.ndarray | None, points_m: np.ndarray | None = None) -> np.ndarray:
        """Start tracks at boundary pixels ``uv`` (K, 2) in free slots; returns their slots.

        ``points_m`` (K, 2) are the pixels' floor points [m] when already known (NaN: off the floor).

        The initial covariance carries the radial term (where along its ray the boundary was
        found). With a ``donors`` mask over the slots, a new point inherits the model
        probabilities and the moving model's velocity from the nearest donor track inside the
        chi-square gate: the evidence stays with the object when its boundary passes from one
        track to the next.
        """
        p = self.params
        if points_m is None:
            points_m = self.camera.floor_point(uv).points_robot_m
        on_floor = ~np.isnan(points_m[:, 0])
        uv, z = uv[on_floor], points_m[on_floor]
        free = np.flatnonzero(~self.alive)
        n = min(len(free), len(uv))
        slots, uv, z = free[:n], uv[:n], z[:n]
        if n == 0:
            return slots
        Rz = self._meas_cov(z, uv, p.radial_sigma_px)
        x = np.zeros((n, 2, 4))
        x[:, :, :2] = z[:, None, :]
        P = np.zeros((n, 2, 4, 4))
        P[:, :, :2, :2] = Rz[:, None]
        P[:, 0, 2:, 2:] = 1e-6 * np.eye(2)
        P[:, 1, 2:, 2:] = p.birth_speed_sigma ** 2 * np.eye(2)
        mu = np.tile([1.0 - p.prior_moving, p.prior_moving], (n, 1))
        if donors is not None and donors.any():
            # the nearest donor, in the Mahalanobis sense of the donor's and the new point's
            # covariances, passes its evidence on when it is statistically the same point
            if _compiled.AVAILABLE:
                j, d2_min = np.empty(n, dtype=np.intp), np.empty(n)
                _compiled.nearest_donor_into(z, Rz, self.state.x, self.state.P, self.state.mu, np.flatnonzero(donors),
                                             j, d2_min)
            else:
                dmu = self.state.mu[donors]
                dpos = _mean_position(dmu, self.state.x[donors])
                dP = self.state.P[donors, :, :2, :2]
                dcov = dmu[:, 0, None, None] * dP[:, 0] + dmu[:, 1, None, None] * dP[:, 1]
                diff = z[:, None, :] - dpos[None, :, :]  # (n, D, 2)
                d2 = mahalanobis2(Rz[:, None] + dcov[None], diff)
                j = np.argmin(d2, axis=1)
                d2_min = d2[np.arange(n), j]
            near = d2_min <= self.gate
            donor = np.flatnonzero(donors)[j[near]]
            mu[near] = self.state.mu[donor]
            x[near, 1, 2:] = self.state.x[donor, 1, 2:]
            P[near, 1, 2:, 2:] = self.state.P[donor, 1, 2:, 2:]
        self.state.x[slots] = x
        self.state.P[slots] = P
        self.state.mu[slots] = mu
        self.alive[slots] = True
        self.pixels[slots] = uv
        self.age_s[slots] = 0.0
        return slots

    def _at_rim(self, pixels: np.ndarray) -> np.ndarray:
        """(K,) bool: pixels (K, 2) tracked with the rim window (False everywhere when there is none)."""
        if self.rim_lk is None:
            return np.zeros(pixels.shape[0], dtype=bool)
        with np.errstate(invalid="ignore"):
            return np.hypot(pixels[:, 0] - self.camera.cx, pixels[:, 1] - self.camera.cy) > self.rim_radius_px

    def _track(self, gray0: np.ndarray, gray1: np.ndarray, pixels: np.ndarray, lk: LKParams,
               rim: np.ndarray, guess: np.ndarray | None = None) -> Track:
        """Lucas-Kanade of pixels (K, 2) from ``gray0`` to ``gray1``: the ``rim`` (K,) ones with the rim
        tracker (``rim_lk`` with ``lk``'s forward-backward threshold); the search starts at ``guess``
        (K, 2) when given."""
        if not rim.any():
            return track_points(gray0, gray1, pixels, lk, guess)
        main = track_points(gray0, gray1, np.where(rim[:, None], np.nan, pixels), lk, guess)
        edge_lk = replace(self.rim_lk, fb_max_px=lk.fb_max_px)
        edge = track_points(gray0, gray1, pixels[rim], edge_lk, None if guess is None else guess[rim])
        main.pixels_uv[rim], main.valid[rim], main.fb_error_px[rim] = edge.pixels_uv, edge.valid, edge.fb_error_px
        return main

    def _tensor(self, gray: np.ndarray, pixels: np.ndarray, rim: np.ndarray) -> np.ndarray:
        """Window gradient matrices (K, 3) of pixels (K, 2), each over the window that tracks it."""
        if not rim.any():
            return window_tensor(gray, pixels, self.params.lk.window_px)
        return window_tensor(gray, pixels, np.where(rim, self.params.rim_window_px, self.params.lk.window_px))

    def _ray_of(self, pixels: np.ndarray) -> np.ndarray:
        """Nearest ray index (K,) of pixels (K, 2); -1 where not finite."""
        n_rays = self.params.floor.n_rays
        a = np.arctan2(pixels[:, 1] - self.camera.cy, pixels[:, 0] - self.camera.cx)
        with np.errstate(invalid="ignore"):
            k = np.round(a / (2.0 * np.pi / n_rays)) % n_rays
        return np.where(np.isfinite(k), k, -1).astype(int)

    def step(self, frame: Frame) -> list[Detection]:
        """One frame: track, predict, gate, fuse, re-detect, re-seed, group."""
        p = self.params
        prev = self.front.records[-1] if self.front.records else None
        rec = self.front.observe(frame, self.sigma)
        cap = self.alive.size
        if prev is None:
            self._seed(rec.boundary_uv[rec.found], None, rec.points_m[rec.found])
            self.last = ClassifiedPoints(np.full(cap, UNKNOWN), self.pixels.copy(), np.full((cap, 2), np.nan),
                                         np.full(cap, np.nan))
            return []
        dt = rec.t - prev.t
        motion = relative_motion(prev.pose, rec.pose)
        live = np.flatnonzero(self.alive)
        prev_gray = self._gain_matched(prev, rec)
        sub = IMMState(self.state.x[live], self.state.P[live], self.state.mu[live])
        pos = _mean_position(sub.mu, sub.x)
        rim = self._at_rim(self.pixels[live])
        guess = None
        if rim.any():  # the rim points' search starts at their static prediction (see rim_lk)
            guess = np.full((live.size, 2), np.nan)
            guess[rim] = self.camera.project(apply_eq12(pos[rim], motion))
        tr = self._track(prev_gray, rec.gray, self.pixels[live], p.lk, rim, guess)
        fp = self.camera.floor_point(np.where(tr.valid[:, None], tr.pixels_uv, -1.0))
        ok = tr.valid & fp.valid
        # in units of the main window's noise: the rim window's errors are larger by the side ratio
        self._update_pixel_sigma(tr.fb_error_px[ok] / self._pixel_scale(rim[ok]))
        z = np.where(ok[:, None], fp.points_robot_m, 0.0)
        tensor = self._tensor(prev.gray, self.pixels[live], rim)  # (n_live, 3)
        S_odo = self._odometry_cov(motion)
        post, d2_static = self._filter(sub, pos, z, ok, tr, rim, tensor, motion, dt, S_odo)
        mu = np.clip(post.mu, p.min_model_probability, 1.0 - p.min_model_probability)
        mu /= mu.sum(1, keepdims=True)
        self.state.x[live], self.state.P[live], self.state.mu[live] = post.x, post.P, mu
        meas = np.zeros(cap, dtype=bool)
        meas[live[ok]] = True
        d2 = np.full(cap, np.nan)
        d2[live] = d2_static
        self.last_d2, self.last_measured = d2, meas
        if p.recentre and ok.any():
            est = _mean_position(mu[ok], post.x[ok])
            uv_est = self.camera.project(est)
            inside = np.isfinite(uv_est[:, 0])
            uv_next = tr.pixels_uv.copy()
            uv_next[np.flatnonzero(ok)[inside]] = uv_est[inside]
        else:
            uv_next = tr.pixels_uv
        self.pixels[live] = np.where(ok[:, None], uv_next, np.nan)
        new = np.zeros(cap, dtype=bool)
        new[live] = self.age_s[live] == 0.0  # seeded at the end of the previous frame
        self.age_s[live] += dt
        with np.errstate(invalid="ignore"):
            fails_gate = meas & (d2 > self.gate)
        if p.temporal:
            p_moving = np.where(meas, self.state.mu[:, 1], 0.0)
            candidate = meas & (p_moving >= p.confidence)
        else:  # the gate alone on this frame pair: the Mahalanobis form of the paper's CE
            p_moving = np.where(meas, chi2.cdf(np.nan_to_num(d2), df=2), 0.0)
            candidate = fails_gate
        # the paper's dynamic threshold: a point failing the gate is re-detected with sigma - dsigma,
        # by default only where the boundary scan gave its position (seeded in the previous frame)
        again = candidate & fails_gate
        if p.redetect == "new":
            again &= new
        elif p.redetect == "off":
            again[:] = False
        rescued = self._redetect(np.flatnonzero(again), prev, rec, motion, prev_gray, S_odo)
        moving = candidate.copy()
        moving[rescued] = False
        label = np.full(cap, UNKNOWN)
        label[meas] = STATIC
        label[moving] = MOVING
        if p.sigma_recover > 0:
            rays_ok = self._ray_of(self.pixels[meas & ~fails_gate])
            self.sigma[rays_ok] = np.minimum(self.sigma[rays_ok] + p.sigma_recover, p.sigma_start)
        points = _mean_position(self.state.mu, self.state.x)
        points[~meas] = np.nan
        self.last = ClassifiedPoints(label, self.pixels.copy(), points, np.sqrt(d2))
        dets = group_points(points[moving], p_moving[moving], max_gap_rad=np.radians(p.group_deg),
                            min_points=p.min_points, max_gap_m=p.group_m)
        self._renew(meas, rescued, rec)
        return dets

    def _renew(self, meas: np.ndarray, rescued: np.ndarray, rec: FrameRecord) -> None:
        """Deaths (lost, off the boundary, duplicate, too old) and births on uncovered rays."""
        p = self.params
        n_rays = p.floor.n_rays
        donors = meas.copy() if p.temporal else None
        alive = meas.copy()
        alive[rescued] = True
        alive &= self.age_s <= p.max_age_s
        if not p.temporal:
            alive[:] = False
        usable = rec.found.copy()
        if p.occlusion_jump_px > 0:
            usable &= ~self.front.beside_nearer(rec.boundary_uv, rec.found, window_px=p.lk.window_px,
                                                jump_px=p.occlusion_jump_px)
        idx = np.flatnonzero(alive)
        ray = self._ray_of(self.pixels[idx])
        r_track = np.hypot(self.pixels[idx, 0] - self.camera.cx, self.pixels[idx, 1] - self.camera.cy)
        r_bound = np.hypot(rec.boundary_uv[ray, 0] - self.camera.cx, rec.boundary_uv[ray, 1] - self.camera.cy)
        with np.errstate(invalid="ignore"):
            at_boundary = usable[ray] & (np.abs(r_track - r_bound) <= p.match_px)
        # one track per ray: the oldest at the boundary stays
        order = np.lexsort((-self.age_s[idx], ray))
        first = np.ones(idx.size, dtype=bool)
        first[1:] = ray[order][1:] != ray[order][:-1]
        keep = np.zeros(idx.size, dtype=bool)
        keep[order] = first
        keep &= at_boundary
        alive[idx[~keep]] = False
        self.alive = alive
        covered = np.zeros(n_rays, dtype=bool)
        covered[ray[keep]] = True
        new_rays = np.flatnonzero(usable & ~covered)
        self._seed(rec.boundary_uv[new_rays], donors, rec.points_m[new_rays])

    def _gain_matched(self, prev: FrameRecord, rec: FrameRecord) -> np.ndarray:
        """The previous tracking image times the global gain between it and the current one.

        Lucas-Kanade assumes brightness constancy; a change of exposure or of the light breaks
        it for every window at once. The gain is the median over a fixed sample of annulus pixels
        of their brightness ratio (robust to what moves or enters the view); below a 0.3 % change
        the previous image is used as it is.
        """
        if not self.params.gain_compensation:
            return prev.gray
        if self._gain_sample is None:
            h, w = rec.gray.shape
            v, u = np.mgrid[0:h:6, 0:w:6]  # about a thousand pixels: the median to 0.1 %
            r = np.hypot(u - self.camera.cx, v - self.camera.cy)
            inside = (r > self.camera.r_min_px + 2) & (r < self.camera.r_max_px - 2)
            self._gain_sample = (v[inside] * w + u[inside]).astype(np.intp)
        if _compiled.AVAILABLE:
            gain = _compiled.median_gain(prev.gray, rec.gray, self._gain_sample, 16.0, 100)
        else:
            g0 = prev.gray.reshape(-1)[self._gain_sample].astype(float)
            g1 = rec.gray.reshape(-1)[self._gain_sample].astype(float)
            lit = g0 >= 16.0
            gain = float(np.median(g1[lit] / g0[lit])) if lit.sum() >= 100 else np.nan
        if not abs(gain - 1.0) >= 3e-3:  # also NaN: too few lit pixels to tell
            return prev.gray
        return cv2.convertScaleAbs(prev.gray, alpha=gain)

    def _redetect(self, slots: np.ndarray, prev: FrameRecord, rec: FrameRecord, motion: np.ndarray,
                  prev_gray: np.ndarray, S_odo: np.ndarray) -> np.ndarray:
        """Section 3.2.2 with a gate: re-scan the slots' rays at sigma - dsigma, track back, gate again.

        ``S_odo`` (3, 3) is the covariance of the odometry step ``motion``.

        Returns the slots whose re-detected point is consistent with a static floor point; their
        tracks restart there (static) and the rays keep the lower threshold.
        """
        p = self.params
        if slots.size == 0:
            return slots
        rays = self._ray_of(self.pixels[slots])
        lowered = np.maximum(self.sigma[rays] - p.dsigma, p.sigma_min)
        sig = self.sigma.copy()
        sig[rays] = lowered
        b_uv, b_found = self.front.scan(rec.distance, sig, rays)
        # no forward-backward check here: the gate below already asks the back-tracked point to be
        # where the static hypothesis puts it, which a failed track rarely is, and the check costs
        # another Lucas-Kanade call per frame
        back_rim = self._at_rim(b_uv)
        new_fp = self.camera.floor_point(np.where(b_found[:, None], b_uv, -1.0))
        # the question is whether each re-detected point is a static floor point: its search starts
        # where that point was in the previous frame (eq. 12 backwards) and need only bridge the
        # prediction's error, a pixel or two (one pyramid level)
        before = apply_eq12(new_fp.points_robot_m, relative_motion(rec.pose, prev.pose))
        back = self._track(rec.gray, prev_gray, b_uv, replace(p.lk, fb_max_px=0.0, levels=min(1, p.lk.levels)),
                           back_rim, self.camera.project(before))
        old_fp = self.camera.floor_point(np.where(back.valid[:, None], back.pixels_uv, -1.0))
        new_m, old_m = new_fp.points_robot_m, old_fp.points_robot_m
        ok = b_found & back.valid & new_fp.valid & old_fp.valid
        if not ok.any():
            return slots[:0]
        pred = apply_eq12(old_m[ok], motion)
        k = int(ok.sum())  # both ends' covariances in one call
        both = self._meas_cov(np.concatenate([new_m[ok], old_m[ok]]),
                              np.concatenate([b_uv[ok], back.pixels_uv[ok]]),
                              rim=np.concatenate([np.zeros(k, dtype=bool), back_rim[ok]]))
        S = both[:k] + both[k:]
        if p.odometry_noise:
            _, G = eq12_jacobians(old_m[ok], motion)
            S = S + G @ S_odo @ G.transpose(0, 2, 1)
        nu = new_m[ok] - pred
        d2 = mahalanobis2(S, nu)
        passed = np.zeros(slots.size, dtype=bool)
        passed[np.flatnonzero(ok)[d2 <= self.gate]] = True
        s_ok, r_ok = slots[passed], rays[passed]
        if s_ok.size:
            self.sigma[r_ok] = lowered[passed]
            rec.boundary_uv[r_ok] = b_uv[passed]
            rec.points_m[r_ok] = new_m[passed]
            rec.found[r_ok] = True
            # restart the rescued tracks, static, at their relocated points
            self.alive[s_ok] = False
            self._seed(b_uv[passed], None, new_m[passed])
        return s_ok


def make_probabilistic(camera: HyperbolicMirror, config: dict[str, Any], *,
                       free_space: Any) -> ProbabilisticDetector:
    """The probabilistic detector with ``config`` overrides of :class:`ProbParams`."""
    return ProbabilisticDetector(camera, build_params(ProbParams, config), free_space=free_space)
