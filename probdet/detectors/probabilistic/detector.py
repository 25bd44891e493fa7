"""The probabilistic detector (DESIGN.md "The probabilistic method"), ours: the stages composed per frame.

Every ray holds one point track (``tracks.py``), a two-model IMM (static, moving) over its floor
position and velocity, followed by Lucas-Kanade; its noise comes from the mirror (``noise.py``).
The CE becomes a chi-square gate on the static model's innovation at the configured confidence; a
point failing it may be re-detected with ``sigma - dsigma`` on its ray and re-gated (the paper's
dynamic threshold, ``redetect.py``). A point is called moving when the IMM's posterior probability
of the moving model reaches the same confidence; that probability is its score. With ``edge_prior``
> 0 a third hypothesis, a static edge above the floor (``height.py``), competes with the IMM, and the
score is the IMM's moving probability times the probability that the point is on the floor.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from probdet.camera import HyperbolicMirror
from probdet.detectors.base import Detection, Frame
from probdet.detectors.frontend import FrameRecord, FrontEnd
from probdet.detectors.gain import with_gain
from probdet.detectors.grouping import group_points
from probdet.detectors.paper import MOVING, STATIC, UNKNOWN, ClassifiedPoints
from probdet.detectors.probabilistic.drift import DriftSums, drift_step, empty_drift
from probdet.detectors.probabilistic.ego_scale import corrected_motion, initial_factors, update_factors
from probdet.detectors.probabilistic.height import edge_step, empty_edges, m_prior
from probdet.detectors.probabilistic.junction import beside_nearer_surface
from probdet.detectors.probabilistic.mixture import depth_mixture_noise
from probdet.detectors.probabilistic.motion_field import centre_motion, centre_term_taken
from probdet.detectors.probabilistic.noise import (
    H_POSITION,
    filter_noise,
    mean_position,
    model_transition,
    odometry_covariance,
    pixel_scale,
    transitions,
    update_pixel_sigma,
)
from probdet.detectors.probabilistic.params import ProbParams
from probdet.detectors.probabilistic.redetect import redetect
from probdet.detectors.probabilistic.tracks import (
    FrameUpdate,
    PointTracks,
    at_rim,
    begin_update,
    current,
    empty_bank,
    nearest_donor,
    ray_of,
    renew,
    restart,
    seed,
    track,
    trackers,
    window_tensors,
)
from probdet.filters import chi2_cdf, chi2_threshold, imm_step, take
from probdet.mat2 import inv2
from probdet.odometry import apply_eq12, relative_motion
from probdet.tracking import aperture

__all__ = ["ProbabilisticDetector", "make_probabilistic"]

#: tolerance [s] on times summed from frame steps (grace and history spans)
_TIME_EPS_S = 1e-6


class ProbabilisticDetector:
    """Kalman/IMM point tracks with mirror-Jacobian noise; ``step(frame)`` per frame.

    Attributes
    ----------
    bank : probdet.filters.TrackBank of tracks.PointTracks
        The point tracks, two slots per ray.
    sigma : ndarray, shape (R,)
        Each ray's eq. 9 threshold [1].
    pixel_sigma : float
        The tracked-pixel noise [px] (estimated online unless configured).
    last : ClassifiedPoints or None
        The last frame's classification per slot, for overlays.
    """

    def __init__(self, camera: HyperbolicMirror, params: ProbParams, *, free_space: Any):
        self.camera = camera
        self.params = params
        # the rim margin of the boundary scan follows the smallest window that tracks there
        self.front = FrontEnd(
            camera,
            params.floor,
            free_space,
            history=params.tracks.history,
            window_px=params.tracks.rim_window_px or params.lk.window_px,
            max_sigma=params.threshold.sigma_start,
            light=params.light,
            measure_gain=params.tracks.gain_compensation,
        )
        self.gate = chi2_threshold(params.evidence.confidence, 2)
        self.gate_1 = chi2_threshold(params.tracks.occlusion_confidence, 1)  # one floor range against another
        self.trackers = trackers(params)
        self.bank = empty_bank(params)
        self.sigma = np.full(params.floor.n_rays, params.threshold.sigma_start)
        self.pixel_sigma = params.measurement.pixel_sigma or camera.pixel_sigma
        self.last: ClassifiedPoints | None = None
        self.ego = initial_factors(params.ego)  # the odometry's factors, estimated online (ego_scale.py)
        self.edges = empty_edges(self.bank.capacity)  # the third hypothesis, an edge above the floor (height.py)
        self.m_prior = m_prior(params.evidence.edge_max_height)
        self.drift = empty_drift(self.bank.capacity)  # the static innovations' sums (drift.py)
        self.unscanned_s = np.zeros(self.bank.capacity)  # how long each track's ray has had no boundary [s]
        self.unscanned_ids = np.full(self.bank.capacity, -1)  # the tracks those times belong to

    def step(self, frame: Frame) -> list[Detection]:
        """One frame: track, predict, gate, fuse, re-detect, re-seed, group."""
        p, camera = self.params, self.camera
        prev = self.front.records[-1] if self.front.records else None
        rec = self.front.observe(frame, self.sigma)
        if prev is None:
            self.bank = seed(
                self.bank,
                camera,
                p,
                rec.boundary_uv[rec.found],
                rec.points_m[rec.found],
                pixel_sigma=self.pixel_sigma,
                gate=self.gate,
            )
            cap = self.bank.capacity
            self.last = ClassifiedPoints(
                np.full(cap, UNKNOWN), self.bank.state.pixels_uv.copy(), np.full((cap, 2), np.nan), np.full(cap, np.nan)
            )
            return []
        cap = self.bank.capacity
        dt = rec.t - prev.t
        odo = relative_motion(prev.pose, rec.pose)
        motion = corrected_motion(self.ego, odo) if p.ego.ego_scale else odo
        live = np.flatnonzero(self.bank.alive)
        prev_gray = self._gain_matched(prev, rec)
        rows = take(self.bank.state, live)
        sub = rows.imm
        pos = mean_position(sub.mu, sub.x)
        rim = at_rim(camera, rows.pixels_uv, p)
        guess = None
        if rim.any():  # the rim points' search starts at their static prediction (tracks.rim_tracker)
            guess = np.full((live.size, 2), np.nan)
            guess[rim] = camera.project(apply_eq12(pos[rim], motion))
        tr = track(prev_gray, rec.gray, rows.pixels_uv, p.lk, rim, self.trackers.rim, guess)
        tensor = window_tensors(prev.gray, rows.pixels_uv, rim, p)  # (n_live, 3)
        if p.tracks.centre_motion != "off":  # Lucas-Kanade follows the window's centroid in a varying field
            tr = centre_motion(tr, camera, prev_gray, rows.pixels_uv, pos, motion, rim, tensor, p)
        fp = camera.floor_point(np.where(tr.valid[:, None], tr.pixels_uv, -1.0))
        ok = tr.valid & fp.valid
        # in units of the main window's noise: the rim window's errors are larger by the side ratio
        self.pixel_sigma = update_pixel_sigma(
            self.pixel_sigma, tr.fb_error_px[ok] / pixel_scale(rim[ok], p), p.measurement
        )
        z = np.where(ok[:, None], fp.points_robot_m, 0.0)
        S_odo = odometry_covariance(motion, p)
        R, Q = filter_noise(
            camera, p, sub, z, ok, tr.pixels_uv, tr.fb_error_px, rim, tensor, motion, S_odo, dt, self.pixel_sigma
        )
        F, B = transitions(motion, dt)
        if p.measurement.depth_mixture > 0 and p.measurement.jacobian_noise and ok.any():  # mixture.py
            R = depth_mixture_noise(camera, p, R, pos, z, ok, rows.pixels_uv, tr.pixels_uv, rim, prev, motion)
        post, res = imm_step(sub, F, Q, model_transition(dt, p), z, H_POSITION, R, B=B, u=motion[:2], mask=ok)
        if p.ego.ego_scale:  # the confidently static points (and the floor) calibrate the next frame's step
            floor = None
            if p.ego.trans_scale_source == "floor":
                floor = self.front.floor_step_error(p.ego.trans_floor_baseline_m)
            self.ego = update_factors(
                self.ego, p.ego, odo, dt, pos, sub.mu[:, 1], rows.age_s, ok, res, S_odo, camera, tensor, floor
            )
        ev = p.evidence
        mu = np.clip(post.mu, ev.min_model_probability, 1.0 - ev.min_model_probability)
        mu /= mu.sum(1, keepdims=True)
        on_floor = np.ones(live.size)  # the probability that each point is on the floor, not an edge above it
        if ev.edge_prior > 0:
            self.edges, p_edge = edge_step(
                self.edges, live, self.bank.ids[live], sub.x[:, 0, :2], sub.P[:, 0, :2, :2],
                res.log_likelihood_mixture, motion=motion, mount=camera.mount, Q_static=Q[:, 0, :2, :2],
                S_odo=S_odo, z=z, R=R, ok=ok, prior=self.m_prior, edge_prior=ev.edge_prior,
                min_probability=ev.min_model_probability,
            )  # fmt: skip
            on_floor = 1.0 - p_edge
        p_drift = np.zeros(live.size)  # the longer-baseline test's probability that a point drifts
        if ev.drift_test and ev.temporal:
            self.drift, p_drift = self._drift(live, pos, res, ok, motion, F[0, :2, :2], dt, tensor, rim)
        uv_next = tr.pixels_uv
        if p.tracks.recentre and ok.any():
            # the next window is centred on the filtered point: along an edge the tracker slides, and
            # chained windows would accumulate that slide
            uv_est = camera.project(mean_position(mu[ok], post.x[ok]))
            inside = np.isfinite(uv_est[:, 0])
            uv_next = tr.pixels_uv.copy()
            uv_next[np.flatnonzero(ok)[inside]] = uv_est[inside]
        # the live rows after the filter; the bank itself is written once, at the end of the frame (renew)
        update = begin_update(
            self.bank, live, PointTracks(post.x, post.P, mu, np.where(ok[:, None], uv_next, np.nan), rows.age_s + dt)
        )
        measured = live[ok]
        new = np.zeros(cap, dtype=bool)
        new[live] = rows.age_s == 0.0  # seeded at the end of the previous frame
        meas = np.zeros(cap, dtype=bool)
        meas[measured] = True
        d2 = np.full(cap, np.nan)  # the static model's squared Mahalanobis distance
        d2[live] = res.d2[:, 0]
        with np.errstate(invalid="ignore"):
            fails_gate = meas & (d2 > self.gate)
        if ev.temporal:
            p_moving = np.zeros(cap)
            p_moving[measured] = mu[ok, 1] * on_floor[ok]
            candidate = meas & (p_moving >= ev.confidence)
            if ev.drift_test:
                drifts = np.zeros(cap)
                drifts[measured] = p_drift[ok] * on_floor[ok]
                candidate |= meas & (drifts >= ev.drift_confidence)
                p_moving = np.maximum(p_moving, drifts)
        else:  # the gate alone on this frame pair: the Mahalanobis form of the paper's CE
            p_moving = np.where(meas, chi2_cdf(np.nan_to_num(d2), 2), 0.0)
            candidate = fails_gate
        # the paper's dynamic threshold: a point failing the gate is re-detected with sigma - dsigma,
        # by default only where the boundary scan gave its position (seeded in the previous frame)
        again = candidate & fails_gate
        if p.threshold.redetect == "new":
            again &= new
        elif p.threshold.redetect == "off":
            again[:] = False
        again_live = np.flatnonzero(again[live])  # every candidate is live
        red = redetect(
            live[again_live],
            update.rows.pixels_uv[again_live],
            self.sigma,
            prev=prev,
            rec=rec,
            motion=motion,
            prev_gray=prev_gray,
            S_odo=S_odo,
            camera=camera,
            front=self.front,
            params=p,
            trackers=self.trackers,
            pixel_sigma=self.pixel_sigma,
            gate=self.gate,
        )
        sigma = red.sigma.copy()
        if red.rescued.size:  # their tracks restart, static, at the relocated points
            update = restart(
                update,
                red.rescued,
                red.rescued_uv,
                red.rescued_m,
                camera,
                p,
                pixel_sigma=self.pixel_sigma,
                gate=self.gate,
            )
        moving = candidate.copy()
        moving[red.rescued] = False
        label = np.full(cap, UNKNOWN)
        label[meas] = STATIC
        label[moving] = MOVING
        pixels = current(update, "pixels_uv")
        th = p.threshold
        if th.sigma_recover > 0:
            rays_ok = ray_of(camera, pixels[meas & ~fails_gate], p.floor.n_rays)
            sigma[rays_ok] = np.minimum(sigma[rays_ok] + th.sigma_recover, th.sigma_start)
        points = np.full((cap, 2), np.nan)
        points[measured] = mean_position(update.rows.mu[ok], update.rows.x[ok])
        self.last = ClassifiedPoints(label, pixels, points, np.sqrt(d2))
        dets = group_points(points[moving], p_moving[moving], **p.grouping.keywords())
        usable = red.found.copy()
        if p.tracks.occlusion_jump_px > 0 and p.tracks.occlusion_gate:
            usable &= ~beside_nearer_surface(
                camera,
                red.boundary_uv,
                red.points_m,
                red.found,
                window_px=p.lk.window_px,
                pixel_sigma=self.pixel_sigma,
                radial_sigma_px=p.measurement.radial_sigma_px,
                gate=self.gate_1,
                no_junction=self._moving_rays(pixels[moving]) if p.tracks.occlusion_static_only else None,
            )
        elif p.tracks.occlusion_jump_px > 0:
            usable &= ~self.front.beside_nearer(
                red.boundary_uv, red.found, window_px=p.lk.window_px, jump_px=p.tracks.occlusion_jump_px
            )
        if p.tracks.mover_occlusion:  # the background a moving person covers and uncovers is not a contact
            usable &= ~beside_nearer_surface(
                camera, red.boundary_uv, red.points_m, red.found, window_px=p.lk.window_px,
                pixel_sigma=self.pixel_sigma, radial_sigma_px=p.measurement.radial_sigma_px, gate=self.gate_1,
                no_junction=~self._moving_rays(pixels[moving]),
            )  # fmt: skip
        self.bank = renew(
            update,
            camera,
            p,
            measured=meas,
            rescued=red.rescued,
            boundary_uv=red.boundary_uv,
            usable=usable,
            points_m=red.points_m,
            pixel_sigma=self.pixel_sigma,
            gate=self.gate,
            jump_gate=self.gate_1 if p.tracks.jump_gate else None,
            unscanned=self._unscanned(update, meas, pixels, red.found, dt),
        )
        if ev.drift_test and ev.temporal:  # a new track that continues an old one continues its sums
            self.drift = self._inherit_drift(update, meas)
        self.sigma = sigma
        return dets

    def _drift(
        self,
        live: np.ndarray,
        pos: np.ndarray,
        res: Any,
        ok: np.ndarray,
        motion: np.ndarray,
        rotation: np.ndarray,
        dt: float,
        tensor: np.ndarray,
        rim: np.ndarray,
    ) -> tuple[DriftSums, np.ndarray]:
        """The drift sums after this frame and the probability (L,) that each live track drifts (``drift.py``):
        ``live`` (L,) slots at mixture positions ``pos`` (L, 2) [m], ``res`` the IMM's update result,
        ``ok`` (L,) measured, ``rotation`` (2, 2) the step's, ``tensor`` (L, 3) and ``rim`` (L,) their windows."""
        p, camera, ev = self.params, self.camera, self.params.evidence
        J = camera.jacobian(pos)
        Jinv = inv2(J)
        du = (J @ (apply_eq12(pos, motion) - pos)[:, :, None])[:, :, 0]  # a static point's image motion [px]
        weak, edginess = aperture(tensor)
        scale = pixel_scale(rim, p)  # the rim window's errors are larger by the side ratio
        along = p.process.edge_slide * edginess * (weak[:, 0] * du[:, 0] + weak[:, 1] * du[:, 1]) * scale
        bias = (Jinv @ weak[:, :, None])[:, :, 0] * along[:, None]  # the slide along the edge [m]
        jitter = p.process.motion_jitter * np.hypot(du[:, 0], du[:, 1]) * scale
        if centre_term_taken(motion, p):  # no centroid term left this step: the error is along the motion
            unit = du / np.maximum(np.hypot(du[:, 0], du[:, 1]), 1e-12)[:, None]
            bias = bias + (Jinv @ unit[:, :, None])[:, :, 0] * jitter[:, None]
            jitter = np.zeros_like(jitter)
        los = None
        if ev.drift_radial:
            off = pos - camera.mount
            los = off / np.maximum(np.hypot(off[:, 0], off[:, 1]), 1e-9)[:, None]
        sums, T, covered = drift_step(
            self.drift, live, self.bank.ids[live], res.y[:, 0], res.S[:, 0], ok,
            bias_m=bias, jitter_px=jitter,
            Jinv=Jinv, rotation=rotation, dt=dt, tau_s=ev.drift_tau_s, los=los,
        )  # fmt: skip
        # times are sums of frame steps: compare with a tolerance (six 1/30 s steps sum to 0.19999999999999998)
        return sums, np.where(covered >= ev.drift_min_s - _TIME_EPS_S, chi2_cdf(T, 1 if ev.drift_radial else 2), 0.0)

    def _unscanned(
        self, update: FrameUpdate, measured: np.ndarray, pixels: np.ndarray, found: np.ndarray, dt: float
    ) -> np.ndarray | None:
        """(C,) bool: the measured tracks whose ray's scan found no boundary this frame, for at most
        ``scan_grace_s`` in a row (None when that is 0); keeps each slot's time without one."""
        grace = self.params.tracks.scan_grace_s
        if grace <= 0:
            return None
        ray = ray_of(self.camera, pixels, found.size)
        missed = measured & (ray >= 0) & ~found[np.maximum(ray, 0)]
        same = update.ids == self.unscanned_ids  # the slot still holds the track it held
        self.unscanned_s = np.where(missed, np.where(same, self.unscanned_s, 0.0) + dt, 0.0)
        self.unscanned_ids = update.ids.copy()
        return missed & (self.unscanned_s <= grace + _TIME_EPS_S)  # a sum of frame steps: with a tolerance

    def _inherit_drift(self, update: FrameUpdate, measured: np.ndarray) -> DriftSums:
        """The drift sums with each track born this frame given those of the track it continues: the
        measured track nearest it inside the gate, as the IMM's evidence is passed on (``tracks.renew``)."""
        bank, drift = self.bank, self.drift
        born = np.flatnonzero(bank.alive & (bank.ids >= update.next_id))
        donor_rows = np.flatnonzero(measured[update.live])
        if born.size == 0 or donor_rows.size == 0:
            return drift
        rows = update.rows
        j, d2 = nearest_donor(bank.state.x[born, 0, :2], bank.state.P[born, 0, :2, :2], rows.x, rows.P, rows.mu,
                              donor_rows)  # fmt: skip
        near = d2 <= self.gate
        to, src = born[near], update.live[donor_rows[j[near]]]
        out = [a.copy() for a in (drift.u, drift.info, drift.bias, drift.jitter, drift.time_s, drift.ids)]
        for a in out[:-1]:
            a[to] = a[src]
        out[-1][to] = bank.ids[to]
        return DriftSums(*out)

    def _moving_rays(self, pixels_uv: np.ndarray) -> np.ndarray:
        """(R,) bool: the rays of pixels (K, 2) [px] (those of the moving points)."""
        out = np.zeros(self.params.floor.n_rays, dtype=bool)
        k = ray_of(self.camera, pixels_uv, out.size)
        out[k[k >= 0]] = True
        return out

    def _gain_matched(self, prev: FrameRecord, rec: FrameRecord) -> np.ndarray:
        """The previous tracking image, times the global gain to the current one (``gain.py``), which the
        front end measured into ``rec.step_gain``."""
        if not self.params.tracks.gain_compensation:
            return prev.gray
        return with_gain(prev.gray, rec.step_gain)


def make_probabilistic(camera: HyperbolicMirror, config: dict[str, Any], *, free_space: Any) -> ProbabilisticDetector:
    """The probabilistic detector with ``config``'s flat overrides of :class:`ProbParams`."""
    return ProbabilisticDetector(camera, ProbParams.from_mapping(config), free_space=free_space)
