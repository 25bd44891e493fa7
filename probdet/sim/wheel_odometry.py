"""Differential-drive wheel odometry with calibration errors: wheel radii, wheel base, slip.

A real base integrates its two wheels' travel. When the wheels' true radii differ from the
calibrated ones (both by ``wheel_radius_error``, the left relative to the right by
``left_right_difference``) and the calibrated wheel base is off by ``wheel_base_error``, the
reported steps are mis-scaled: distance by about ``1 + wheel_radius_error``, rotation by about
``(1 + wheel_radius_error) / (1 + wheel_base_error)``, and a straight drive turns by
``left_right_difference`` times the distance over the wheel base. During a slip burst the wheels
report ``1 + extra`` times their travel. Per-step Gaussian noise of
:class:`~probdet.odometry.OdometryNoise` comes on top.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from probdet.geometry import rot2, wrap_angle_rad
from probdet.odometry import OdometryNoise

__all__ = ["WheelErrors", "simulate_wheel_odometry"]


@dataclass(frozen=True, slots=True)
class WheelErrors:
    """Calibration errors of a differential drive (all relative, [1]) and an optional slip burst."""

    wheel_radius_error: float = 0.0  # both wheels report this much more travel than they made
    wheel_base_error: float = 0.0  # calibrated wheel base = true base (1 + this)
    left_right_difference: float = 0.0  # left wheel radius error minus right's
    wheel_base_m: float = 0.4  # true wheel base [m]
    slip_start_s: float | None = None  # slip burst start [s]
    slip_duration_s: float = 0.0  # [s]
    slip_extra: float = 0.0  # the wheels over-report their travel by this during the burst


def simulate_wheel_odometry(
    true_poses: np.ndarray, t_s: np.ndarray, wheels: WheelErrors, noise: OdometryNoise, rng: np.random.Generator
) -> np.ndarray:
    """Odometry (N, 3) from true world poses (N, 3) at times ``t_s`` (N,) [s] through ``wheels``.

    Each frame step's true wheel travels ``s_l, s_r = d -+ B/2 a`` (forward ``d``, turn ``a``, base
    ``B``) are reported as ``s_l (1 + e_r + e_lr/2) (1 + slip)`` and ``s_r (1 + e_r - e_lr/2) (1 + slip)``;
    the reported step is ``d' = (s_l' + s_r') / 2``, ``a' = (s_r' - s_l') / (B (1 + e_b))``, its
    lateral part scaled like its forward part; then ``noise``'s per-step sigmas (its bias terms
    are added too) perturb it, and the steps are chained from (0, 0, 0).

    Examples
    --------
    >>> truth = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.2, 0.0, 0.0]])
    >>> quiet = OdometryNoise(trans_frac=0.0, trans_floor_m=0.0, rot_frac=0.0, rot_per_m=0.0, rot_floor_rad=0.0)
    >>> odo = simulate_wheel_odometry(truth, np.arange(3) / 30, WheelErrors(wheel_radius_error=0.03), quiet,
    ...                               np.random.default_rng(0))
    >>> np.round(odo[:, 0], 6).tolist()
    [0.0, 0.103, 0.206]
    """
    P = np.asarray(true_poses, dtype=float)
    t = np.asarray(t_s, dtype=float)
    steps = np.empty((max(len(P) - 1, 0), 3))
    steps[:, :2] = np.einsum("nij,nj->ni", rot2(-P[:-1, 2]), P[1:, :2] - P[:-1, :2])
    steps[:, 2] = wrap_angle_rad(P[1:, 2] - P[:-1, 2])
    B = wheels.wheel_base_m
    d = np.sign(steps[:, 0]) * np.hypot(steps[:, 0], steps[:, 1])
    slip = np.zeros(len(steps))
    if wheels.slip_start_s is not None:
        tm = 0.5 * (t[:-1] + t[1:])
        slip = np.where(
            (tm >= wheels.slip_start_s) & (tm < wheels.slip_start_s + wheels.slip_duration_s), wheels.slip_extra, 0.0
        )
    sl = (d - 0.5 * B * steps[:, 2]) * (1 + wheels.wheel_radius_error + 0.5 * wheels.left_right_difference) * (1 + slip)
    sr = (d + 0.5 * B * steps[:, 2]) * (1 + wheels.wheel_radius_error - 0.5 * wheels.left_right_difference) * (1 + slip)
    d_rep = 0.5 * (sl + sr)
    with np.errstate(divide="ignore", invalid="ignore"):
        k = np.where(np.abs(d) > 1e-12, d_rep / d, 1.0)
    rep = np.empty_like(steps)
    rep[:, :2] = steps[:, :2] * k[:, None]
    rep[:, 2] = (sr - sl) / (B * (1 + wheels.wheel_base_error))
    dist = np.abs(d_rep)
    sig_xy = noise.trans_frac * dist + noise.trans_floor_m
    sig_th = noise.rot_frac * np.abs(rep[:, 2]) + noise.rot_per_m * dist + noise.rot_floor_rad
    z = rng.standard_normal((len(steps), 3))
    rep[:, :2] = rep[:, :2] * (1.0 + noise.scale_error) + sig_xy[:, None] * z[:, :2]
    rep[:, 2] += noise.heading_drift_rad_per_m * dist + sig_th * z[:, 2]
    th = np.concatenate([[0.0], np.cumsum(rep[:, 2])])
    trans = np.einsum("nij,nj->ni", rot2(th[:-1]), rep[:, :2])
    xy = np.concatenate([np.zeros((1, 2)), np.cumsum(trans, axis=0)])
    return np.column_stack([xy, wrap_angle_rad(th)])
