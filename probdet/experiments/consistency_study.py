"""Monte Carlo consistency of the static point model: NEES and NIS of tracks of static floor points.

The probabilistic detector's static hypothesis predicts a floor point through the odometry step
(eq. 12, odometry noise through its Jacobian) and measures it through the mirror (pixel noise
through ``J^-1`` of eq. 10). :func:`static_track_consistency` checks that this model reports the
covariance its errors really have: the robot drives past static floor points, odometry is the
true motion corrupted by :class:`~probdet.odometry.OdometryNoise`, each point's pixel is its true
projection plus Gaussian pixel noise, and a batched Kalman filter (:mod:`probdet.filters`) with
the detector's noise model tracks every point. With the mirror-Jacobian noise the normalised
errors are chi-square; with an isotropic, range-independent floor noise (the ablation) they are
not, because a pixel is worth millimetres near the robot and decimetres far from it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from probdet.camera import HyperbolicMirror
from probdet.detectors.probabilistic import floor_covariance
from probdet.filters import GaussianState, predict, update
from probdet.filters.consistency import ConsistencyResult, average_test, nees
from probdet.odometry import OdometryNoise, apply_eq12, eq12_jacobians, relative_motion

__all__ = ["ConsistencyRun", "static_track_consistency"]


@dataclass(frozen=True, slots=True)
class ConsistencyRun:
    """NEES (per step, averaged over runs and points) and NIS (over everything) of static tracks.

    ``nees_by_range`` maps the lower edge of each range bin [m] to the points' average NEES there.
    """

    nees: ConsistencyResult
    nis: ConsistencyResult
    nees_by_range: dict[float, float]


def static_track_consistency(
    camera: HyperbolicMirror,
    *,
    rng: np.random.Generator,
    runs: int = 50,
    points: int = 20,
    steps: int = 45,
    fps: float = 30.0,
    speed_m_s: float = 0.4,
    turn_rad_s: float = 0.2,
    pixel_sigma: float = 0.5,
    odometry: OdometryNoise | None = None,
    jacobian_noise: bool = True,
    iso_sigma_m: float = 0.05,
    confidence: float = 0.95,
) -> ConsistencyRun:
    """Monte Carlo NEES / NIS of the static model on ``runs`` drives past ``points`` floor points.

    Parameters
    ----------
    camera : HyperbolicMirror
    rng : numpy.random.Generator
    runs, points, steps : int
        Monte Carlo runs, static points per run, frames per run.
    fps, speed_m_s, turn_rad_s : float
        Frame rate [1/s] and the robot's true forward speed [m/s] and turn rate [rad/s].
    pixel_sigma : float
        True 1-sigma pixel noise of every measurement [px] (also what the filter assumes).
    odometry : OdometryNoise, optional
        Wheel-odometry errors (true and assumed); the default model when None.
    jacobian_noise : bool
        False gives the filter the isotropic floor noise ``iso_sigma_m`` [m] instead.
    confidence : float
        Of the two-sided chi-square intervals.

    Returns
    -------
    ConsistencyRun
    """
    odo = odometry or OdometryNoise()
    lo, hi = camera.floor_ring_m()
    hi = min(hi, 4.5)
    n = runs * points
    dt = 1.0 / fps
    # true points: uniform in area over the ring, in the robot frame of frame 0
    r = np.sqrt(rng.uniform((lo + 0.05) ** 2, (hi - 0.3) ** 2, n))
    a = rng.uniform(-np.pi, np.pi, n)
    world = np.stack([r * np.cos(a), r * np.sin(a)], axis=1)
    step = np.array([speed_m_s * dt, 0.0, turn_rad_s * dt])  # the robot's true motion per frame

    def measure(p_true: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        uv = camera.project(p_true) + rng.normal(0.0, pixel_sigma, (n, 2))
        fp = camera.floor_point(uv)
        z = fp.points_robot_m
        if jacobian_noise:
            R = floor_covariance(camera, np.nan_to_num(z), uv, pixel_sigma=pixel_sigma, radial_sigma_px=0.0)
        else:
            R = np.tile(iso_sigma_m**2 * np.eye(2), (n, 1, 1))
        return z, R, fp.valid

    truth = world.copy()
    z, R, ok = measure(truth)
    state = GaussianState(np.nan_to_num(z), np.where(ok[:, None, None], R, np.eye(2)))
    alive = ok.copy()
    nees_steps, nis_all = [], []
    for _ in range(steps):
        # true motion, and the odometry's noisy report of it
        truth = apply_eq12(truth, relative_motion(np.zeros(3), step))
        sxy, sth = odo.step_sigmas(step)
        noisy = step + np.array([*rng.normal(0.0, sxy, 2), rng.normal(0.0, sth)])
        motion = relative_motion(np.zeros(3), noisy)
        F, G = eq12_jacobians(state.x, motion)
        Q = np.einsum("nij,jk,nlk->nil", G, odo.motion_covariance(motion), G)
        state = predict(state, F, Q, B=np.eye(2), u=motion[:2])
        z, R, ok = measure(truth)
        alive &= ok
        state, res = update(state, np.where(alive[:, None], z, 0.0), np.eye(2), R, mask=alive)
        e = nees(truth, state.x, state.P)
        nees_steps.append(np.where(alive, e, np.nan))
        nis_all.append(np.where(alive, res.d2, np.nan))
    E = np.array(nees_steps)  # (steps, n)
    nees_res = average_test(E.T, dof=2, confidence=confidence, axis=0)  # per step, over runs x points
    nis_res = average_test(np.array(nis_all), dof=2, confidence=confidence, axis=(0, 1))
    edges = np.arange(0.0, 5.0, 1.0)
    by_range = {
        float(e0): float(np.nanmean(E[:, (r >= e0) & (r < e0 + 1.0)]))
        for e0 in edges
        if np.any((r >= e0) & (r < e0 + 1.0))
    }
    return ConsistencyRun(nees=nees_res, nis=nis_res, nees_by_range=by_range)
