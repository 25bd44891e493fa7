"""Routes of the robot and of the actors, and wheel odometry corrupted by :class:`OdometryNoise`.

The robot's route is a list of segments (straight drive, arc turn, rotation in place, wait) that
becomes a commanded (v, omega) profile and is integrated on a fine time grid. Each segment ramps
its speed up and down linearly over ``smoothing_s``, as a real base accelerates, and lasts that
much longer, so it still covers exactly its distance and angle; the robot comes to rest between
segments, so they compose exactly. Actors follow polylines of waypoints at a
speed per leg with optional pauses. Poses are (x [m], y [m], theta [rad]) in the world frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from probdet.errors import InputError
from probdet.geometry import rot2, wrap_angle_rad
from probdet.odometry import OdometryNoise

__all__ = ["Drive", "Arc", "Rotate", "Wait", "RobotRoute", "Waypoint", "Route", "RouteState", "simulate_odometry"]


def _positive(v: float, name: str) -> None:
    if not (np.isfinite(v) and v > 0):
        raise InputError(f"must be > 0, got {v}", where=f"field '{name}'")


@dataclass(frozen=True, slots=True)
class Drive:
    """Drive straight ``distance_m`` [m] (negative: backwards) at ``speed_m_s`` [m/s]."""

    distance_m: float
    speed_m_s: float = 0.4

    def __post_init__(self) -> None:
        _positive(self.speed_m_s, "speed_m_s")

    def command(self) -> tuple[float, float, float]:
        """(duration [s], v [m/s], omega [rad/s])."""
        return abs(self.distance_m) / self.speed_m_s, float(np.sign(self.distance_m)) * self.speed_m_s, 0.0


@dataclass(frozen=True, slots=True)
class Arc:
    """Turn by ``angle_rad`` (counter-clockwise positive) on a circle of ``radius_m`` at ``speed_m_s``."""

    angle_rad: float
    radius_m: float
    speed_m_s: float = 0.4

    def __post_init__(self) -> None:
        _positive(self.radius_m, "radius_m")
        _positive(self.speed_m_s, "speed_m_s")

    def command(self) -> tuple[float, float, float]:
        """(duration [s], v [m/s], omega [rad/s])."""
        dur = abs(self.angle_rad) * self.radius_m / self.speed_m_s
        return dur, self.speed_m_s, float(np.sign(self.angle_rad)) * self.speed_m_s / self.radius_m


@dataclass(frozen=True, slots=True)
class Rotate:
    """Rotate in place by ``angle_rad`` (counter-clockwise positive) at ``rate_rad_s``."""

    angle_rad: float
    rate_rad_s: float = 0.5

    def __post_init__(self) -> None:
        _positive(self.rate_rad_s, "rate_rad_s")

    def command(self) -> tuple[float, float, float]:
        """(duration [s], v [m/s], omega [rad/s])."""
        return abs(self.angle_rad) / self.rate_rad_s, 0.0, float(np.sign(self.angle_rad)) * self.rate_rad_s


@dataclass(frozen=True, slots=True)
class Wait:
    """Stand still for ``duration_s`` [s]."""

    duration_s: float

    def __post_init__(self) -> None:
        if not self.duration_s >= 0:
            raise InputError(f"must be >= 0, got {self.duration_s}", where="field 'duration_s'")

    def command(self) -> tuple[float, float, float]:
        """(duration [s], v [m/s], omega [rad/s])."""
        return self.duration_s, 0.0, 0.0


Segment = Drive | Arc | Rotate | Wait


def _ramp_integral(t: np.ndarray, t0: float, dur: float, tau: float) -> np.ndarray:
    """Integral from -inf to ``t`` of a unit trapezoid: up over [t0, t0 + tau], down over
    [t0 + dur, t0 + dur + tau] (area ``dur``); a box on [t0, t0 + dur] when ``tau`` is 0."""
    if tau <= 0:
        return np.clip(t - t0, 0.0, dur)

    def g(x: np.ndarray) -> np.ndarray:  # integral of clip(s, 0, tau) from 0 to x
        xc = np.clip(x, 0.0, tau)
        return 0.5 * xc * xc + tau * np.maximum(x - tau, 0.0)

    return (g(t - t0) - g(t - t0 - dur)) / tau


@dataclass(frozen=True, slots=True)
class RobotRoute:
    """The observing robot's route from ``start_pose`` (world x [m], y [m], theta [rad]).

    Examples
    --------
    >>> route = RobotRoute(segments=(Drive(1.0, 0.5),), smoothing_s=0.0)
    >>> np.round(route.poses(np.array([0.0, 1.0, 5.0])), 6).tolist()
    [[0.0, 0.0, 0.0], [0.5, 0.0, 0.0], [1.0, 0.0, 0.0]]
    """

    segments: tuple[Segment, ...]
    start_pose: tuple[float, float, float] = (0.0, 0.0, 0.0)
    smoothing_s: float = 0.3  # duration of each segment's linear speed-up and slow-down ramps [s]
    dt_s: float = 1.0 / 600.0  # integration step [s]

    def __post_init__(self) -> None:
        if not self.smoothing_s >= 0:
            raise InputError(f"must be >= 0, got {self.smoothing_s}", where="field 'smoothing_s'")
        _positive(self.dt_s, "dt_s")

    def duration_s(self) -> float:
        """Time until the route (each segment with its ramps) is finished [s]."""
        return sum(s.command()[0] + self.smoothing_s for s in self.segments)

    def poses(self, t_s: np.ndarray) -> np.ndarray:
        """True world poses (N, 3) at times ``t_s`` (N,) [s]; the robot stays put after its route."""
        t_s = np.asarray(t_s, dtype=float)
        t_end = max(self.duration_s(), float(t_s.max(initial=0.0))) + 2 * self.dt_s
        n = int(np.ceil(t_end / self.dt_s)) + 1
        grid = np.arange(n) * self.dt_s
        v = np.zeros(n)  # exact mean command over each grid interval [grid_i, grid_i + dt)
        w = np.zeros(n)
        t0 = 0.0
        tau = self.smoothing_s
        for seg in self.segments:
            dur, vs, ws = seg.command()
            frac = (_ramp_integral(grid + self.dt_s, t0, dur, tau) - _ramp_integral(grid, t0, dur, tau)) / self.dt_s
            v += vs * frac
            w += ws * frac
            t0 += dur + tau
        x0, y0, th0 = self.start_pose
        # constant (v, omega) over each interval, integrated with the midpoint heading
        dth = w[:-1] * self.dt_s
        th = th0 + np.concatenate([[0.0], np.cumsum(dth)])
        th_mid = th[:-1] + 0.5 * dth
        x = x0 + np.concatenate([[0.0], np.cumsum(v[:-1] * np.cos(th_mid) * self.dt_s)])
        y = y0 + np.concatenate([[0.0], np.cumsum(v[:-1] * np.sin(th_mid) * self.dt_s)])
        out = np.stack([np.interp(t_s, grid, x), np.interp(t_s, grid, y), np.interp(t_s, grid, th)], axis=1)
        out[:, 2] = wrap_angle_rad(out[:, 2])
        return out


@dataclass(frozen=True, slots=True)
class Waypoint:
    """A point of an actor's route: reached at ``speed_m_s`` from the previous one, then ``pause_s``."""

    x: float  # world [m]
    y: float
    speed_m_s: float = 1.2  # speed on the leg that ends here (ignored for the first point) [m/s]
    pause_s: float = 0.0  # wait here before going on [s]

    def __post_init__(self) -> None:
        _positive(self.speed_m_s, "speed_m_s")
        if not self.pause_s >= 0:
            raise InputError(f"must be >= 0, got {self.pause_s}", where="field 'pause_s'")


@dataclass(frozen=True, slots=True)
class RouteState:
    """An actor's state at N times: xy (N, 2) world [m], heading (N,) [rad], distance (N,) [m]
    walked since the start, speed (N,) [m/s]."""

    xy: np.ndarray
    heading: np.ndarray
    distance: np.ndarray
    speed: np.ndarray


@dataclass(frozen=True, slots=True)
class Route:
    """A polyline route; the actor waits at the first waypoint until ``start_s`` [s].

    Examples
    --------
    >>> r = Route((Waypoint(0.0, 0.0), Waypoint(2.0, 0.0, speed_m_s=1.0)), start_s=1.0)
    >>> st = r.state(np.array([0.0, 2.0, 5.0]))
    >>> st.xy[:, 0].tolist(), st.speed.tolist()
    ([0.0, 1.0, 2.0], [0.0, 1.0, 0.0])
    """

    waypoints: tuple[Waypoint, ...]
    start_s: float = 0.0

    def __post_init__(self) -> None:
        if len(self.waypoints) < 1:
            raise InputError("a route needs at least one waypoint", where="field 'waypoints'")

    def _knots(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Time knots (K,), positions (K, 2), cumulative distance (K,), heading of the leg (K,)."""
        wp = self.waypoints
        t = [self.start_s]
        xy = [(wp[0].x, wp[0].y)]
        dist = [0.0]
        first = np.arctan2(wp[1].y - wp[0].y, wp[1].x - wp[0].x) if len(wp) > 1 else 0.0
        head = [first]
        if wp[0].pause_s > 0:
            t.append(t[-1] + wp[0].pause_s)
            xy.append(xy[-1])
            dist.append(dist[-1])
            head.append(first)
        for a, b in zip(wp[:-1], wp[1:], strict=True):
            seg = float(np.hypot(b.x - a.x, b.y - a.y))
            hd = float(np.arctan2(b.y - a.y, b.x - a.x)) if seg > 0 else head[-1]
            t.append(t[-1] + seg / b.speed_m_s)
            xy.append((b.x, b.y))
            dist.append(dist[-1] + seg)
            head.append(hd)
            if b.pause_s > 0:
                t.append(t[-1] + b.pause_s)
                xy.append((b.x, b.y))
                dist.append(dist[-1])
                head.append(hd)
        return np.asarray(t), np.asarray(xy, dtype=float), np.asarray(dist), np.asarray(head)

    def duration_s(self) -> float:
        """Time at which the actor reaches its last waypoint (and its last pause ends) [s]."""
        return float(self._knots()[0][-1])

    def state(self, t_s: np.ndarray) -> RouteState:
        """Position, heading, distance walked and speed at times ``t_s`` (N,) [s]."""
        t_s = np.atleast_1d(np.asarray(t_s, dtype=float))
        kt, kxy, kd, kh = self._knots()
        xy = np.stack([np.interp(t_s, kt, kxy[:, 0]), np.interp(t_s, kt, kxy[:, 1])], axis=1)
        dist = np.interp(t_s, kt, kd)
        if len(kt) < 2:
            return RouteState(xy=xy, heading=np.full(len(t_s), kh[0]), distance=dist, speed=np.zeros(len(t_s)))
        i = np.clip(np.searchsorted(kt, t_s, side="right") - 1, 0, len(kt) - 2)  # leg index
        dt = kt[i + 1] - kt[i]
        with np.errstate(divide="ignore", invalid="ignore"):
            sp = np.where(dt > 0, (kd[i + 1] - kd[i]) / dt, 0.0)
        inside = (t_s >= kt[0]) & (t_s < kt[-1])
        speed = np.where(inside, sp, 0.0)
        heading = np.where(t_s < kt[0], kh[0], kh[i + 1])
        heading = np.where(t_s >= kt[-1], kh[-1], heading)
        return RouteState(xy=xy, heading=heading, distance=dist, speed=speed)


def simulate_odometry(true_poses: np.ndarray, noise: OdometryNoise, rng: np.random.Generator) -> np.ndarray:
    """Wheel odometry (N, 3) from true world poses (N, 3): each step corrupted by ``noise``.

    Each frame-to-frame robot step (forward, left, turn) in the old robot frame is scaled by
    ``1 + scale_error``, its turn biased by ``heading_drift_rad_per_m`` per metre, and perturbed by
    zero-mean Gaussian noise with :meth:`OdometryNoise.step_sigmas`; the steps are then chained from
    the origin of the odometry frame (the robot's pose in frame 0 is (0, 0, 0)).

    Examples
    --------
    >>> truth = np.array([[0.0, 0.0, 0.0], [0.1, 0.0, 0.0], [0.2, 0.0, 0.0]])
    >>> quiet = OdometryNoise(scale_error=0.1, trans_frac=0.0, trans_floor_m=0.0, rot_frac=0.0,
    ...                       rot_per_m=0.0, rot_floor_rad=0.0)
    >>> np.round(simulate_odometry(truth, quiet, np.random.default_rng(0))[:, 0], 6).tolist()
    [0.0, 0.11, 0.22]
    """
    P = np.asarray(true_poses, dtype=float)
    n = len(P)
    steps = np.empty((max(n - 1, 0), 3))  # robot_step of consecutive poses, batched
    steps[:, :2] = np.einsum("nij,nj->ni", rot2(-P[:-1, 2]), P[1:, :2] - P[:-1, :2])
    steps[:, 2] = wrap_angle_rad(P[1:, 2] - P[:-1, 2])
    d = np.hypot(steps[:, 0], steps[:, 1])
    sig_xy = noise.trans_frac * d + noise.trans_floor_m  # OdometryNoise.step_sigmas, batched
    sig_th = noise.rot_frac * np.abs(steps[:, 2]) + noise.rot_per_m * d + noise.rot_floor_rad
    z = rng.standard_normal((len(steps), 3))
    noisy = np.empty_like(steps)
    noisy[:, :2] = steps[:, :2] * (1.0 + noise.scale_error) + sig_xy[:, None] * z[:, :2]
    noisy[:, 2] = steps[:, 2] + noise.heading_drift_rad_per_m * d + sig_th * z[:, 2]
    th = np.concatenate([[0.0], np.cumsum(noisy[:, 2])])
    trans = np.einsum("nij,nj->ni", rot2(th[:-1]), noisy[:, :2])
    xy = np.concatenate([np.zeros((1, 2)), np.cumsum(trans, axis=0)])
    return np.column_stack([xy, wrap_angle_rad(th)])
