"""Re-detection with a gate: the paper's dynamic threshold (Section 3.2.2) for the probabilistic detector.

A point that fails the static model's chi-square gate may be a boundary found in the wrong place
rather than a mover. Its ray is scanned again at ``sigma - dsigma``; the re-detected point is
tracked back into the previous frame from where a static floor point would have been (eq. 12
backwards), and gated again, with both ends' measurement noise and the odometry noise. A point
that passes is a static floor point: its track restarts there, static, and its ray keeps the
lower threshold (the detector restarts its track there, ``tracks.restart``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from probdet.camera import HyperbolicMirror
from probdet.detectors.frontend import FrameRecord, FrontEnd
from probdet.detectors.probabilistic.noise import measurement_covariance, pixel_scale
from probdet.detectors.probabilistic.params import ProbParams
from probdet.detectors.probabilistic.tracks import Trackers, at_rim, ray_of, track
from probdet.mat2 import mahalanobis2
from probdet.odometry import apply_eq12, eq12_jacobians, relative_motion

__all__ = ["Redetection", "redetect"]


@dataclass(frozen=True, slots=True)
class Redetection:
    """What a re-detection finds: the per-ray thresholds, the rescued tracks' new points and the rays'
    boundary points."""

    sigma: np.ndarray  # (R,) eq. 9 thresholds, lowered on the rescued rays [1]
    rescued: np.ndarray  # (K,) slots whose point was found consistent with a static floor point
    rescued_uv: np.ndarray  # (K, 2) their relocated pixels [px], where their tracks restart, static
    rescued_m: np.ndarray  # (K, 2) and those pixels' floor points [m]
    boundary_uv: np.ndarray  # (R, 2) each ray's boundary pixel [px], relocated on the rescued rays
    found: np.ndarray  # (R,) whether the ray has one
    points_m: np.ndarray  # (R, 2) their floor points [m]


def redetect(
    slots: np.ndarray,
    pixels_uv: np.ndarray,
    sigma: np.ndarray,
    *,
    prev: FrameRecord,
    rec: FrameRecord,
    motion: np.ndarray,
    prev_gray: np.ndarray,
    S_odo: np.ndarray,
    camera: HyperbolicMirror,
    front: FrontEnd,
    params: ProbParams,
    trackers: Trackers,
    pixel_sigma: float,
    gate: float,
) -> Redetection:
    """Re-scan the rays of the tracks in ``slots`` (K,), at pixels ``pixels_uv`` (K, 2) [px], at
    ``sigma - dsigma``, track back, gate again.

    ``prev`` and ``rec`` are the front end's records of the previous and the current frame,
    ``motion`` (3,) the odometry step between them and ``S_odo`` (3, 3) its covariance,
    ``prev_gray`` the previous tracking image (gain-matched), ``trackers`` the detector's
    Lucas-Kanade settings, ``gate`` the chi-square threshold. ``rec`` is not changed: the relocated
    boundary points come back in the result.
    """
    p = params
    if slots.size == 0:
        return Redetection(sigma, slots, pixels_uv, pixels_uv, rec.boundary_uv, rec.found, rec.points_m)
    rays = ray_of(camera, pixels_uv, p.floor.n_rays)
    lowered = np.maximum(sigma[rays] - p.threshold.dsigma, p.threshold.sigma_min)
    sig = sigma.copy()
    sig[rays] = lowered
    b_uv, b_found = front.scan(rec.distance, sig, rays)
    # no forward-backward check here: the gate below already asks the back-tracked point to be
    # where the static hypothesis puts it, which a failed track rarely is, and the check costs
    # another Lucas-Kanade call per frame
    back_rim = at_rim(camera, b_uv, p)
    new_fp = camera.floor_point(np.where(b_found[:, None], b_uv, -1.0))
    # the question is whether each re-detected point is a static floor point: its search starts
    # where that point was in the previous frame (eq. 12 backwards) and need only bridge the
    # prediction's error, a pixel or two (one pyramid level)
    before = apply_eq12(new_fp.points_robot_m, relative_motion(rec.pose, prev.pose))
    back = track(rec.gray, prev_gray, b_uv, trackers.back, back_rim, trackers.back_rim, camera.project(before))
    old_fp = camera.floor_point(np.where(back.valid[:, None], back.pixels_uv, -1.0))
    new_m, old_m = new_fp.points_robot_m, old_fp.points_robot_m
    ok = b_found & back.valid & new_fp.valid & old_fp.valid
    if not ok.any():
        return Redetection(sigma, slots[:0], b_uv[:0], b_uv[:0], rec.boundary_uv, rec.found, rec.points_m)
    pred = apply_eq12(old_m[ok], motion)
    k = int(ok.sum())  # both ends' covariances in one call
    rim = np.concatenate([np.zeros(k, dtype=bool), back_rim[ok]])
    both = measurement_covariance(
        camera,
        np.concatenate([new_m[ok], old_m[ok]]),
        np.concatenate([b_uv[ok], back.pixels_uv[ok]]),
        noise=p.measurement,
        pixel_sigma=pixel_sigma,
        scale=pixel_scale(rim, p) if rim.any() else None,
    )
    S = both[:k] + both[k:]
    if p.process.odometry_noise:
        _, G = eq12_jacobians(old_m[ok], motion)
        S = S + G @ S_odo @ G.transpose(0, 2, 1)
    d2 = mahalanobis2(S, new_m[ok] - pred)
    passed = np.zeros(slots.size, dtype=bool)
    passed[np.flatnonzero(ok)[d2 <= gate]] = True
    s_ok, r_ok = slots[passed], rays[passed]
    if s_ok.size == 0:
        return Redetection(sigma, s_ok, b_uv[:0], b_uv[:0], rec.boundary_uv, rec.found, rec.points_m)
    sigma = sigma.copy()
    sigma[r_ok] = lowered[passed]
    boundary_uv, found, points_m = rec.boundary_uv.copy(), rec.found.copy(), rec.points_m.copy()
    boundary_uv[r_ok] = b_uv[passed]
    points_m[r_ok] = new_m[passed]
    found[r_ok] = True
    return Redetection(sigma, s_ok, b_uv[passed], new_m[passed], boundary_uv, found, points_m)
