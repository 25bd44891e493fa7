"""Odometry: pose deltas between frames (the (dX, dY, dTheta) of paper eq. 12) and the noise model.

A static floor point seen at ``p_old`` in the robot frame at ``t - dt`` is, at ``t``,
``p_new = R(dTheta) p_old + (dX, dY)`` (eq. 12). With odometry poses (x, y, theta) of the robot in
its odometry frame at the two times, ``dTheta = theta_old - theta_new`` and
``(dX, dY) = R(-theta_new) (t_old - t_new)``: the inverse of the robot's own motion.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from probdet.errors import InputError, check_format, check_shape
from probdet.geometry import rot2, wrap_angle_rad

__all__ = [
    "relative_motion",
    "apply_eq12",
    "eq12_jacobians",
    "OdometryNoise",
    "ODOMETRY_FORMAT",
    "OdometryLimits",
    "MotionViolation",
    "implausible_motion",
]

ODOMETRY_FORMAT = "probdet-odometry/1"


def relative_motion(pose_old: np.ndarray, pose_new: np.ndarray) -> np.ndarray:
    """(dX [m], dY [m], dTheta [rad]) of eq. 12 from two odometry poses (x, y, theta), shape (3,).

    Examples
    --------
    >>> relative_motion(np.array([0.0, 0.0, 0.0]), np.array([0.1, 0.0, 0.0]))  # drove 10 cm forward
    array([-0.1,  0. ,  0. ])
    """
    x0, y0, th0 = (float(v) for v in pose_old)
    x1, y1, th1 = (float(v) for v in pose_new)
    c, s = math.cos(th1), math.sin(th1)
    dx, dy = x0 - x1, y0 - y1  # R(-theta_new) (t_old - t_new), three numbers: plain floats
    return np.array([c * dx + s * dy, -s * dx + c * dy, float(wrap_angle_rad(th0 - th1))])


def robot_step(pose_old: np.ndarray, pose_new: np.ndarray) -> np.ndarray:
    """The robot's own motion (forward [m], left [m], turn [rad]) in its frame at the old pose, (3,)."""
    p0 = np.asarray(pose_old, dtype=float)
    p1 = np.asarray(pose_new, dtype=float)
    d = rot2(-p0[2]) @ (p1[:2] - p0[:2])
    return np.array([d[0], d[1], float(wrap_angle_rad(p1[2] - p0[2]))])


def apply_eq12(points_robot_m: np.ndarray, motion: np.ndarray) -> np.ndarray:
    """Predicted positions of static points, paper eq. 12.

    Parameters
    ----------
    points_robot_m : ndarray, shape (N, 2)
        Points in the robot frame at t - dt [m].
    motion : ndarray, shape (3,)
        (dX, dY, dTheta) from :func:`relative_motion`.

    Returns
    -------
    ndarray, shape (N, 2)
        The points in the robot frame at t [m].
    """
    dx, dy, dth = (float(v) for v in motion)
    c, s = math.cos(dth), math.sin(dth)
    p = np.asarray(points_robot_m, dtype=float)
    return np.stack([c * p[..., 0] - s * p[..., 1] + dx, s * p[..., 0] + c * p[..., 1] + dy], axis=-1)


def eq12_jacobians(points_robot_m: np.ndarray, motion: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Jacobians of eq. 12 with respect to the point and to (dX, dY, dTheta).

    Returns
    -------
    F : ndarray, shape (2, 2)
        d p_new / d p_old = R(dTheta) (shared by all points).
    G : ndarray, shape (N, 2, 3)
        d p_new / d (dX, dY, dTheta): ``[I | R'(dTheta) p_old]``.
    """
    p = np.asarray(points_robot_m, dtype=float)
    th = float(motion[2])
    c, s = np.cos(th), np.sin(th)
    F = np.array([[c, -s], [s, c]])
    dR = np.array([[-s, -c], [c, -s]])
    G = np.zeros((p.shape[0], 2, 3))
    G[:, 0, 0] = 1.0
    G[:, 1, 1] = 1.0
    G[:, :, 2] = p @ dR.T
    return F, G


@dataclass(frozen=True, slots=True)
class OdometryNoise:
    """Wheel-odometry error model (``models/odometry/*.yaml``, ``format: probdet-odometry/1``).

    Bias terms corrupt the simulator's odometry systematically; sigma terms are per-step
    random errors. A step of length ``d`` [m] and turn ``a`` [rad] gets 1-sigma errors
    ``sigma_xy = trans_frac * d + trans_floor_m`` along and across the step and
    ``sigma_theta = rot_frac * |a| + rot_per_m * d + rot_floor_rad``.
    """

    scale_error: float = 0.0  # multiplicative distance bias [1] (0.03 = wheels report 3 % too far)
    heading_drift_rad_per_m: float = 0.0  # heading bias per metre driven [rad/m]
    trans_frac: float = 0.02  # translation noise per metre driven [m/m]
    trans_floor_m: float = 0.0005  # translation noise per step, even at rest [m]
    rot_frac: float = 0.02  # rotation noise per radian turned [rad/rad]
    rot_per_m: float = 0.01  # rotation noise per metre driven [rad/m]
    rot_floor_rad: float = 0.0005  # rotation noise per step [rad]

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not np.isfinite(v):
                raise InputError(f"must be a finite number, got {v!r}", where=f"field '{name}'")
            if name != "heading_drift_rad_per_m" and name != "scale_error" and v < 0:
                raise InputError(f"must be >= 0, got {v}", where=f"field '{name}'")
        if self.scale_error <= -1:
            raise InputError(f"must be > -1, got {self.scale_error}", where="field 'scale_error'")

    def step_sigmas(self, step: np.ndarray) -> tuple[float, float]:
        """(sigma_xy [m], sigma_theta [rad]) for one robot step (forward, left, turn) of shape (3,)."""
        d = float(np.hypot(step[0], step[1]))
        return (
            self.trans_frac * d + self.trans_floor_m,
            self.rot_frac * abs(float(step[2])) + self.rot_per_m * d + self.rot_floor_rad,
        )

    def motion_covariance(self, motion: np.ndarray) -> np.ndarray:
        """Covariance (3, 3) of (dX, dY, dTheta) of eq. 12 for one step ``motion``.

        The robot-step errors are isotropic in translation, so their covariance is the same in
        the new robot frame: ``diag(sxy^2, sxy^2, sth^2)``; the translation part of eq. 12 also
        depends on the turn, ``(dX, dY) = -R(dTheta) t_step``, which adds ``t x`` cross terms.
        """
        m = np.asarray(motion, dtype=float)
        sxy, sth = self.step_sigmas(m)
        # (dX, dY) = -R(-theta_step) t_step with theta_step = -dTheta; d/d theta_step couples them
        dxy_dth = np.array([m[1], -m[0]])
        Q = np.zeros((3, 3))
        Q[:2, :2] = sxy * sxy * np.eye(2) + sth * sth * np.outer(dxy_dth, dxy_dth)
        Q[2, 2] = sth * sth
        Q[:2, 2] = Q[2, :2] = -sth * sth * dxy_dth
        return Q

    @classmethod
    def from_mapping(cls, data: Any) -> OdometryNoise:
        """Noise model from a ``probdet-odometry/1`` mapping; unknown keys are refused."""
        if not isinstance(data, dict):
            raise InputError("an odometry model must be a mapping")
        if "format" in data:
            check_format(data["format"], ODOMETRY_FORMAT)
        fields = set(cls.__dataclass_fields__)
        for k in data:
            if k not in fields and k not in ("format", "limits"):
                raise InputError(f"unknown field; known fields are {sorted(fields | {'limits'})}", where=f"field '{k}'")
        return cls(**{k: v for k, v in data.items() if k not in ("format", "limits")})

    def to_mapping(self) -> dict[str, Any]:
        """The ``probdet-odometry/1`` mapping of this model."""
        return {"format": ODOMETRY_FORMAT, **{k: float(getattr(self, k)) for k in self.__dataclass_fields__}}


# ---------------------------------------------------------------- physical plausibility
RATE_WINDOW_S = 0.03  # speed and yaw rate over the shortest span of samples at least this long [s]
ACCEL_WINDOW_S = 0.2  # acceleration from mean velocities over spans at least this long [s]
_SUSTAINED = 3  # a unit error shows in this many spans at least; fewer is a jump


@dataclass(frozen=True, slots=True)
class OdometryLimits:
    """What a ground robot's odometry can physically report (``limits:`` of ``models/odometry/*.yaml``).

    Odometry beyond these is refused as a unit or logging error rather than used: theta in degrees
    at 3 degrees per frame reads as 90 rad/s. The defaults suit an indoor ground robot with margin
    (a fast service robot drives at 1-2 m/s and turns at 1-3 rad/s; wheels on a floor cannot
    transmit much more than 1 g).
    """

    speed_m_s: float = 3.0  # largest plausible speed over the floor [m/s]
    yaw_rate_rad_s: float = 6.0  # largest plausible turn rate [rad/s]
    accel_m_s2: float = 10.0  # largest plausible change of velocity [m/s^2] (about 1 g)

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v <= 0:
                raise InputError(f"must be a positive finite number, got {v!r}", where=f"field 'limits.{name}'")

    @classmethod
    def from_mapping(cls, data: Any) -> OdometryLimits:
        """Limits from the ``limits:`` mapping of an odometry model (missing keys take the defaults)."""
        if data is None:
            return cls()
        if not isinstance(data, dict):
            raise InputError("must be a mapping {speed_m_s, yaw_rate_rad_s, accel_m_s2}", where="field 'limits'")
        fields = set(cls.__dataclass_fields__)
        for k in data:
            if k not in fields:
                raise InputError(f"unknown field; known fields are {sorted(fields)}", where=f"field 'limits.{k}'")
        return cls(**data)


@dataclass(frozen=True, slots=True)
class MotionViolation:
    """The first sample where odometry exceeds an :class:`OdometryLimits` bound.

    ``index`` is the sample (0-based) at the end of the offending span; ``problem`` is one line
    with the value, the limit, the times and the probable cause.
    """

    index: int
    quantity: str  # "speed", "yaw rate" or "acceleration"
    value: float
    limit: float
    problem: str


def _span_end(t_s: np.ndarray, min_s: float) -> np.ndarray:
    """For each sample i, the first sample j with t[j] >= t[i] + min_s (N where there is none)."""
    return np.searchsorted(t_s, t_s + min_s * (1.0 - 1e-9), side="left")


def _rates(t_s: np.ndarray, xy: np.ndarray, theta: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Speed [m/s] and |yaw rate| [rad/s] over spans >= RATE_WINDOW_S, each span's start and end sample."""
    n = len(t_s)
    j = _span_end(t_s, RATE_WINDOW_S)
    ok = j < n
    i = np.flatnonzero(ok)
    j = j[ok]
    dt = t_s[j] - t_s[i]
    speed = np.hypot(*(xy[j] - xy[i]).T) / dt
    yaw = np.abs(theta[j] - theta[i]) / dt
    return speed, yaw, i, j


def implausible_motion(t_s: np.ndarray, pose: np.ndarray, limits: OdometryLimits) -> MotionViolation | None:
    """The first place where odometry is physically impossible for the robot, or None.

    Parameters
    ----------
    t_s : ndarray, shape (N,)
        Sample times [s], strictly increasing.
    pose : ndarray, shape (N, 3)
        (x [m], y [m], theta [rad]) in the odometry frame, finite.
    limits : OdometryLimits

    Returns
    -------
    MotionViolation or None
        Speed and yaw rate are measured over the shortest span of samples lasting at least
        ``RATE_WINDOW_S`` (one frame at 30 fps; several samples of faster odometry, so that
        time-stamp jitter does not count), theta unwrapped; acceleration from the mean velocities
        of consecutive spans of at least ``ACCEL_WINDOW_S`` (per-step pose noise would dominate
        shorter ones). The probable cause is named when one explains the numbers: theta in
        degrees, x and y in centimetres or millimetres (when at least three spans exceed the limit
        and the rescaled values are all plausible), or else a jump of the pose.

    Examples
    --------
    >>> t = np.arange(10) / 30.0
    >>> pose = np.column_stack([0.01 * np.arange(10), np.zeros(10), 3.0 * np.arange(10)])  # 3 "degrees" a frame
    >>> v = implausible_motion(t, pose, OdometryLimits())
    >>> v.index, v.quantity, "theta looks like degrees" in v.problem
    (1, 'yaw rate', True)
    >>> implausible_motion(t, pose * [1, 1, np.pi / 180], OdometryLimits()) is None
    True
    """
    t = np.asarray(t_s, dtype=float)
    p = np.asarray(pose, dtype=float)
    check_shape(p, f"({len(t)}, 3)", name="pose")
    if not (np.all(np.isfinite(t)) and np.all(np.isfinite(p))):
        raise ValueError("t_s and pose must be finite")
    if np.any(np.diff(t) <= 0):
        raise ValueError("t_s must be strictly increasing")
    if len(t) < 2:
        return None
    xy = p[:, :2]
    theta = np.unwrap(p[:, 2])
    speed, yaw, start, end = _rates(t, xy, theta)
    bad_speed = np.flatnonzero(speed > limits.speed_m_s)
    bad_yaw = np.flatnonzero(yaw > limits.yaw_rate_rad_s)
    first = [(int(end[b[0]]), q) for b, q in ((bad_speed, "speed"), (bad_yaw, "yaw rate")) if len(b)]
    if first:
        index, quantity = min(first)
        k = int(np.flatnonzero(end == index)[0])
        span = f"between t = {t[start[k]]:g} and {t[index]:g} s"
        if quantity == "yaw rate":
            value, limit = float(yaw[k]), limits.yaw_rate_rad_s
            deg_yaw = _rates(t, xy, np.unwrap(np.deg2rad(p[:, 2])))[1]
            cause = (
                "theta looks like degrees (read as degrees every turn rate is plausible; theta must be in radians)"
                if len(bad_yaw) >= _SUSTAINED and np.all(deg_yaw <= limits.yaw_rate_rad_s)
                else "theta jumps (a reset of the odometry, or a glitch)"
            )
            what = f"yaw rate {value:.3g} rad/s {span} exceeds the limit of {limit:g} rad/s"
        else:
            value, limit = float(speed[k]), limits.speed_m_s
            cause = "the pose jumps (a reset of the odometry, or a glitch)"
            for scale, unit in ((100.0, "centimetres"), (1000.0, "millimetres")):
                if len(bad_speed) >= _SUSTAINED and np.all(_rates(t, xy / scale, theta)[0] <= limits.speed_m_s):
                    cause = f"x and y look like {unit} (they must be in metres)"
                    break
            what = f"speed {value:.3g} m/s {span} exceeds the limit of {limit:g} m/s"
        return MotionViolation(index=index, quantity=quantity, value=value, limit=limit, problem=f"{what}: {cause}")
    j = _span_end(t, ACCEL_WINDOW_S)
    i = np.flatnonzero(j < len(t))
    j = j[i]
    if len(i) < 2:
        return None
    vel = (xy[j] - xy[i]) / (t[j] - t[i])[:, None]
    centre = 0.5 * (t[i] + t[j])
    # pair each span with the one that starts where it ends (both exist when that span is complete)
    nxt = np.searchsorted(i, j)
    pair = (nxt < len(i)) & (i[np.minimum(nxt, len(i) - 1)] == j)
    a_idx = np.flatnonzero(pair)
    if not len(a_idx):
        return None
    b_idx = nxt[a_idx]
    accel = np.hypot(*(vel[b_idx] - vel[a_idx]).T) / (centre[b_idx] - centre[a_idx])
    bad = np.flatnonzero(accel > limits.accel_m_s2)
    if not len(bad):
        return None
    a, b = int(a_idx[bad[0]]), int(b_idx[bad[0]])
    value = float(accel[bad[0]])
    index = int(j[a])
    problem = (
        f"acceleration {value:.3g} m/s^2 around t = {t[index]:g} s (mean speed {np.hypot(*vel[a]):.3g} then "
        f"{np.hypot(*vel[b]):.3g} m/s) exceeds the limit of {limits.accel_m_s2:g} m/s^2: the pose jumps "
        "or the time stamps are wrong"
    )
    return MotionViolation(index=index, quantity="acceleration", value=value, limit=limits.accel_m_s2, problem=problem)
