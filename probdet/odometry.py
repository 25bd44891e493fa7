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

from probdet.errors import InputError, check_format
from probdet.geometry import rot2, wrap_angle_rad

__all__ = ["relative_motion", "apply_eq12", "eq12_jacobians", "OdometryNoise", "ODOMETRY_FORMAT"]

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
        return (self.trans_frac * d + self.trans_floor_m,
                self.rot_frac * abs(float(step[2])) + self.rot_per_m * d + self.rot_floor_rad)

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
            if k not in fields and k != "format":
                raise InputError(f"unknown field; known fields are {sorted(fields)}", where=f"field '{k}'")
        return cls(**{k: v for k, v in data.items() if k != "format"})

    def to_mapping(self) -> dict[str, Any]:
        """The ``probdet-odometry/1`` mapping of this model."""
        return {"format": ODOMETRY_FORMAT, **{k: float(getattr(self, k)) for k in self.__dataclass_fields__}}
