"""The paper's moving-obstacle classifier (Sections 3.1-3.2) and its "simple" variant (Table 2).

Per frame ``t`` (every frame, compared with the newest stored frame at least ``dt_s`` older):

1. scan the 360 rays of frame t for floor boundary points with each ray's threshold sigma;
2. track the boundary points m of frame t - dt to t with pyramidal Lucas-Kanade;
3. classification equation (eq. 12): map both positions to the floor, predict the static position
   from the odometry step, and call m static when the prediction error is below ``epsilon_m``;
4. (paper only) a point failing the CE is re-detected in frame t with ``sigma - dsigma`` on its ray,
   the new point m' is tracked back to t - dt and checked again: if it passes, m was a misplaced
   boundary of a static obstacle (relocated to m'); otherwise m is moving; either way the ray keeps
   the lower sigma (:func:`next_sigma`);
5. moving points within 10 degrees are grouped into detections.

"simple" is the same pipeline with a constant sigma and no re-detection.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from probdet.camera import HyperbolicMirror
from probdet.detectors.base import Detection, Frame
from probdet.detectors.frontend import FrameRecord, FrontEnd
from probdet.detectors.grouping import group_points
from probdet.errors import InputError
from probdet.floor import FloorParams, FreeSpace
from probdet.odometry import apply_eq12, relative_motion
from probdet.params_from_mapping import MAX_INT, build_params
from probdet.tracking import LKParams, track_points

__all__ = ["PaperParams", "PaperDetector", "ClassifiedPoints", "classify_ce", "next_sigma", "make_paper", "make_simple"]

STATIC, MOVING, UNKNOWN = 0, 1, -1


@dataclass(frozen=True, slots=True)
class PaperParams:
    """Parameters of the paper method; paper values where it gives them (Section 4.1)."""

    floor: FloorParams = field(default_factory=FloorParams)
    lk: LKParams = field(default_factory=LKParams)
    sigma_start: float = 8.0  # initial eq. 9 threshold of every ray [1] ("first uses high thresholds")
    sigma_min: float = 3.0  # lowest threshold a ray may adapt to [1]
    dsigma: float = 0.5  # decrement of the re-detection (Section 3.2.2) [1]
    sigma_recover: float = 0.01  # per-frame return of sigma toward sigma_start on rays that pass [1]
    dynamic: bool = True  # False: the "simple" method (constant sigma, no re-detection)
    lower_moving: bool = False  # True: a ray whose point is classified moving keeps sigma - dsigma
    # too (Section 3.2.2's text, see next_sigma); False: only relocated rays keep it. The default
    # stays False: the text's rule costs F on table2_pass_robot (docs/paper-method.md, step 5)
    epsilon_m: float = 0.10  # CE tolerance on the floor [m] (eq. 12's "small error")
    epsilon_px: float = 0.0  # the tolerance is at least this many pixels' footprint on the floor
    # at the point (eq. 12's error "depending on an image resolution"); 0: a constant epsilon_m
    dt_s: float = 0.33  # time between the compared frames [s]: the paper compares frames its
    # processing rate allows, with the robot some 10-20 cm further on (Fig. 4: 20 cm)
    chained: bool = False  # True: the paper's processing loop. Frame t takes its thresholds from the
    # frame t - dt it is compared with (the state after that frame's own classification) and its
    # boundary points are re-scanned with the thresholds it hands on, so thresholds and relocated
    # points advance once per dt along chains of frames dt apart (Section 3.2.1: "dt depends on a
    # processing speed"; at 30 fps and dt 0.33 s, ten interleaved runs of the paper's system).
    # False: one threshold array updated at every frame (the rule before issue 20's step 8)
    history: int = 64  # frames kept to find t - dt
    group_deg: float = 10.0  # grouping of moving points (Section 4.1) [deg]
    min_points: int = 1  # smallest group reported [points]

    def __post_init__(self) -> None:
        if not 0 < self.sigma_min <= self.sigma_start:
            raise InputError(f"need 0 < sigma_min <= sigma_start, got {self.sigma_min}, {self.sigma_start}")
        if self.dsigma <= 0 or self.sigma_recover < 0:
            raise InputError("dsigma must be > 0 and sigma_recover >= 0")
        if self.epsilon_m <= 0:
            raise InputError(f"epsilon_m={self.epsilon_m} must be > 0 m")
        if not self.epsilon_px >= 0:
            raise InputError(f"epsilon_px={self.epsilon_px} must be >= 0 px")
        if self.dt_s <= 0 or self.history < 2:
            raise InputError("dt_s must be > 0 s and history >= 2 frames")
        if not 0 < self.group_deg < 180 or self.min_points < 1:
            raise InputError("group_deg must be in (0, 180) and min_points >= 1")


@dataclass(frozen=True, slots=True)
class ClassifiedPoints:
    """The classification of one frame, for overlays and analysis.

    ``label`` (R,) is 0 static, 1 moving, -1 unknown (no boundary or tracking failed) per ray;
    ``pixels_uv`` (R, 2) are the points' positions in frame t [px]; ``points_robot_m`` (R, 2) on
    the floor [m]; ``error_m`` (R,) the CE error [m].
    """

    label: np.ndarray
    pixels_uv: np.ndarray
    points_robot_m: np.ndarray
    error_m: np.ndarray


def classify_ce(
    camera: HyperbolicMirror,
    uv_old: np.ndarray,
    uv_new: np.ndarray,
    motion: np.ndarray,
    epsilon_m: float,
    *,
    points_old_m: np.ndarray | None = None,
    epsilon_px: float = 0.0,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Paper eq. 12 as a classification equation, for all points at once.

    Parameters
    ----------
    camera : HyperbolicMirror
    uv_old, uv_new : ndarray, shape (N, 2)
        A point's pixel at t - dt and at t [px] (NaN where untracked).
    motion : ndarray, shape (3,)
        (dX, dY, dTheta) of eq. 12 from :func:`probdet.odometry.relative_motion`.
    epsilon_m : float
        Tolerance [m].
    points_old_m : ndarray, shape (N, 2), optional
        ``uv_old`` already on the floor (robot frame at t - dt [m], NaN where invalid), to
        save mapping it again.
    epsilon_px : float
        With ``> 0``, each point's tolerance is ``max(epsilon_m, epsilon_px * m/px)`` with the
        radial floor footprint of a pixel [m/px] at the new point's range.

    Returns
    -------
    static : ndarray of bool, shape (N,)
        True where eq. 12 holds within the tolerance.
    valid : ndarray of bool, shape (N,)
        Both pixels map to the floor.
    error_m : ndarray, shape (N,)
        ``|R(dTheta) p_old + d - p_new|`` [m], NaN where not valid.
    points_new_m : ndarray, shape (N, 2)
        ``uv_new`` on the floor, robot frame [m] (NaN outside the annulus).
    """
    if points_old_m is None:  # one mapping call for both ends
        n = len(uv_old)
        both = camera.floor_point(np.concatenate([uv_old, uv_new])).points_robot_m
        points_old_m, points_new_m = both[:n], both[n:]
    else:
        points_new_m = camera.floor_point(uv_new).points_robot_m
    d = apply_eq12(points_old_m, motion) - points_new_m
    err = np.hypot(d[:, 0], d[:, 1])
    valid = ~np.isnan(err)  # NaN exactly where either end is off the floor
    tol = epsilon_m
    if epsilon_px > 0:
        q = points_new_m - camera.mount
        radial_m_per_px, _ = camera.metres_per_pixel(np.hypot(q[:, 0], q[:, 1]))
        tol = np.fmax(epsilon_m, epsilon_px * radial_m_per_px)  # NaN rows keep epsilon_m
    with np.errstate(invalid="ignore"):
        static = valid & (err < tol)
    return static, valid, err, points_new_m


def next_sigma(
    sigma: np.ndarray,
    failed: np.ndarray,
    passed: np.ndarray,
    params: PaperParams,
    *,
    relocated: np.ndarray | None = None,
) -> np.ndarray:
    """Every ray's eq. 9 threshold for the next frame (Section 3.2.2), a new array.

    "Moving and confirming the CE refine the threshold of each direction where the floor boundary
    point classified as a moving obstacle is located": a ray whose point failed the CE (``failed``)
    keeps ``sigma - dsigma`` (not below ``sigma_min``) whether its re-detected point m' then passed
    (m relocated, static) or not (m moving), so that thresholds that start several ``dsigma`` too
    high step down frame by frame to the true boundary. A ray whose point passed the CE at once
    (``passed``) moves back toward ``sigma_start`` by ``sigma_recover`` (the paper's "adapts the
    threshold again" when light or floor change; how is not given, so this is our choice). Other
    rays (no point, tracking failed) keep their threshold.

    Parameters
    ----------
    sigma : ndarray, shape (R,)
        Current thresholds [1].
    failed, passed : ndarray of bool, shape (R,)
        Rays whose tracked point failed / satisfied the CE at the first check.
    params : PaperParams
    relocated : ndarray of bool, shape (R,), optional
        With ``params.lower_moving`` False, only these rays (m' passed) are lowered, and they
        recover like ``passed`` in the same step (the rule before issue 20, kept for comparison).

    Returns
    -------
    ndarray, shape (R,)
    """
    out = np.asarray(sigma, dtype=float).copy()
    lower = failed if relocated is None else relocated
    out[lower] = np.maximum(out[lower] - params.dsigma, params.sigma_min)
    ok = passed & ~failed if relocated is None else passed | relocated  # (the earlier rule recovered both)
    out[ok] = np.minimum(out[ok] + params.sigma_recover, params.sigma_start)
    return out


class PaperDetector:
    """The paper's detector (``dynamic=True``) or the simple one (``dynamic=False``).

    Examples
    --------
    See :func:`probdet.detectors.make_detector`; ``step`` is called once per frame.
    """

    def __init__(self, camera: HyperbolicMirror, params: PaperParams, *, free_space: FreeSpace):
        self.camera = camera
        self.params = params
        self.front = FrontEnd(
            camera,
            params.floor,
            free_space,
            history=params.history,
            window_px=params.lk.window_px,
            max_sigma=params.sigma_start,
        )
        self.sigma = np.full(params.floor.n_rays, params.sigma_start)
        self.last: ClassifiedPoints | None = None
        self._chain_sigma: dict[int, np.ndarray] = {}  # chained: frame index -> thresholds it hands on
        self._history_checked = False  # whether the history's span was checked against dt_s (when it first filled)

    def _sigma_for(self, t_s: float) -> np.ndarray:
        """Thresholds (R,) to scan frame ``t_s`` with: those handed on by the frame it is compared with
        (chained; a chain starts at ``sigma_start``), else the detector's one array."""
        if not self.params.chained:
            return self.sigma
        recs = list(self.front.records)
        if len(recs) == self.front.records.maxlen:  # the oldest is evicted when this frame is stored
            recs = recs[1:]
        old = next((r for r in reversed(recs) if r.t <= t_s - self.params.dt_s + 1e-9), None)
        if old is None or old.index not in self._chain_sigma:
            return np.full(self.params.floor.n_rays, self.params.sigma_start)
        return self._chain_sigma[old.index]

    def _check_history_span(self, frame: Frame) -> None:
        """Refuse a history that, at the frame rate of its first ``history`` frames, never reaches ``dt_s`` back
        (no frame would ever be compared: nothing detected, without a word)."""
        p = self.params
        span = frame.t - self.front.records[0].t
        if span >= p.dt_s - 1e-9:
            return
        need = int(np.ceil(p.dt_s / (span / (p.history - 1)))) + 1 if span > 0 else None
        fix = f"raise history to {need} or more" if need is not None and need <= MAX_INT else "shorten dt_s"
        raise InputError(
            f"the detector's history of {p.history} frames spans {span:.3f} s at this frame rate, less than "
            f"dt_s = {p.dt_s} s: no frame would be compared ({fix})",
            where=f"frame {frame.index}",
        )

    def step(self, frame: Frame) -> list[Detection]:
        """Classify the boundary points of ``frame`` and return the grouped moving obstacles."""
        p = self.params
        if p.chained:
            self.sigma = self._sigma_for(frame.t).copy()
        rec = self.front.observe(frame, self.sigma)
        old = self.front.before(frame.t - p.dt_s)
        n = p.floor.n_rays
        if p.chained:
            kept = {r.index for r in self.front.records}
            self._chain_sigma = {k: v for k, v in self._chain_sigma.items() if k in kept}
            self._chain_sigma[rec.index] = self.sigma  # replaced below when frame t is classified
        if not self._history_checked and len(self.front.records) == self.front.records.maxlen:
            self._history_checked = True  # once, when it first fills: later bursts of frames are the input's
            self._check_history_span(frame)
        if old is None:
            self.last = ClassifiedPoints(
                np.full(n, UNKNOWN), np.full((n, 2), np.nan), np.full((n, 2), np.nan), np.full(n, np.nan)
            )
            return []
        label, uv_new, pts, err = self._classify(old, rec)
        self.last = ClassifiedPoints(label, uv_new, pts, err)
        moving = label == MOVING
        return group_points(
            pts[moving], np.ones(int(moving.sum())), max_gap_rad=np.radians(p.group_deg), min_points=p.min_points
        )

    def _classify(self, old: FrameRecord, rec: FrameRecord):
        p = self.params
        n = p.floor.n_rays
        motion = relative_motion(old.pose, rec.pose)
        tr = track_points(old.gray, rec.gray, old.boundary_uv, p.lk)
        static, valid, err, pts = classify_ce(
            self.camera,
            old.boundary_uv,
            tr.pixels_uv,
            motion,
            p.epsilon_m,
            points_old_m=old.points_m,
            epsilon_px=p.epsilon_px,
        )
        valid &= tr.valid
        label = np.full(n, UNKNOWN)
        label[valid & static] = STATIC
        failing = valid & ~static
        label[failing] = MOVING
        uv_new = tr.pixels_uv.copy()
        passed_first = valid & static
        if p.dynamic and failing.any():
            rays = np.flatnonzero(failing)
            lowered = np.maximum(self.sigma[rays] - p.dsigma, p.sigma_min)
            sig = self.sigma.copy()
            sig[rays] = lowered
            b_uv, b_found = self.front.scan(rec.distance, sig, rays)
            back = track_points(rec.gray, old.gray, b_uv, p.lk)
            ok2, valid2, _, pts2 = classify_ce(
                self.camera, back.pixels_uv, b_uv, motion, p.epsilon_m, epsilon_px=p.epsilon_px
            )
            relocated = b_found & back.valid & valid2 & ok2
            r_ok = rays[relocated]
            label[r_ok] = STATIC
            uv_new[r_ok] = b_uv[relocated]
            pts[r_ok] = pts2[relocated]
            # the relocated boundary is where this ray's point is in frame t from now on
            rec.boundary_uv[r_ok] = b_uv[relocated]
            rec.points_m[r_ok] = pts2[relocated]
            rec.found[r_ok] = True
        if p.dynamic:
            only = None
            if not p.lower_moving:
                only = np.zeros(n, dtype=bool)
                if failing.any():
                    only[r_ok] = True
            new_sigma = next_sigma(self.sigma, failing, passed_first, p, relocated=only)
            if p.chained:  # frame t's points for the comparison t -> t + dt: scanned with the new thresholds
                redo = np.flatnonzero(new_sigma != self.sigma)
                if failing.any():
                    redo = np.setdiff1d(redo, r_ok)  # relocated rays keep m' (found with the new sigma)
                if redo.size:
                    r_uv, r_found = self.front.scan(rec.distance, new_sigma, redo)
                    rec.boundary_uv[redo] = r_uv
                    rec.found[redo] = r_found
                    rec.points_m[redo] = self.camera.floor_point(r_uv).points_robot_m
                self._chain_sigma[rec.index] = new_sigma
            self.sigma = new_sigma
        label[np.isnan(pts[:, 0]) & (label != UNKNOWN)] = UNKNOWN
        return label, uv_new, pts, err


def make_paper(camera: HyperbolicMirror, config: dict[str, Any], *, free_space: FreeSpace) -> PaperDetector:
    """The paper method (dynamic sigma) with ``config`` overrides of :class:`PaperParams`."""
    params = build_params(PaperParams, {**config, "dynamic": config.get("dynamic", True)})
    return PaperDetector(camera, params, free_space=free_space)


def make_simple(camera: HyperbolicMirror, config: dict[str, Any], *, free_space: FreeSpace) -> PaperDetector:
    """The "simple" method of Table 2: constant sigma, no re-detection."""
    if config.get("dynamic", False):
        raise InputError("the simple method has no dynamic threshold; use method 'paper'")
    params = build_params(PaperParams, {**config, "dynamic": False})
    return PaperDetector(camera, params, free_space=free_space)
