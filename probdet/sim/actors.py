"""Moving actors built from cylinders: people with a leg-swinging gait, and another robot.

A person is two legs (with shoes), hips and torso, two arms and a head. The legs swing
with the distance walked: one step per half gait cycle, the foot moving fore and aft by up to half
a step, the swinging foot lifted off the floor (a little when walking, a lot when running), so the
boundary between a running person and the floor is as ragged as paper Section 4.4.2 describes.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from probdet.errors import InputError
from probdet.sim.motion import Route
from probdet.sim.scene import BGR, Cylinder, ObjectKind, Primitive

__all__ = ["Person", "OtherRobot"]


@dataclass(frozen=True, slots=True)
class Person:
    """A person following ``route``; footprint radius ``radius`` [m] for ground truth.

    Examples
    --------
    >>> from probdet.sim.motion import Waypoint
    >>> p = Person("p1", Route((Waypoint(2.0, 0.0), Waypoint(0.0, 2.0))))
    >>> len(p.primitives(0.5))
    8
    """

    object_id: str
    route: Route
    height_m: float = 1.72
    shirt_bgr: BGR = (150.0, 60.0, 40.0)
    trousers_bgr: BGR = (60.0, 45.0, 35.0)
    shoes_bgr: BGR = (25.0, 25.0, 30.0)
    skin_bgr: BGR = (120.0, 150.0, 200.0)
    hair_bgr: BGR = (30.0, 35.0, 45.0)
    torso_radius_m: float = 0.17
    leg_radius_m: float = 0.065
    kind: ObjectKind = "person"

    def __post_init__(self) -> None:
        if not 1.0 < self.height_m < 2.2:
            raise InputError(f"height must be in (1.0, 2.2) m, got {self.height_m}", where="field 'height_m'")

    @property
    def radius(self) -> float:
        """Footprint radius [m]: the torso, or the farthest a foot swings at the route's top speed."""
        v = max((w.speed_m_s for w in self.route.waypoints[1:]), default=0.0)
        return max(self.torso_radius_m + 0.03, 0.8 * self._amplitude(v) + self.leg_radius_m)

    @staticmethod
    def _step_m(v: float) -> float:
        return 0.45 + 0.25 * v  # step length: 0.75 m walking at 1.2 m/s, 1.2 m running at 3 m/s

    @classmethod
    def _amplitude(cls, v: float) -> float:
        return min(0.5 * cls._step_m(v), 0.45) * min(1.0, v / 0.8)

    def footprint(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World footprint centres (N, 2) [m] and speeds (N,) [m/s] at times ``t_s`` (N,) [s]."""
        st = self.route.state(np.asarray(t_s, dtype=float))
        return st.xy, st.speed

    def _gait(self, t_s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray, float, float, float]:
        """Centre (2,), forward and left unit vectors (2,), gait phase [rad], swing amplitude and
        swing-foot lift [m] at ``t_s``."""
        st = self.route.state(np.array([t_s]))
        hd = float(st.heading[0])
        v = float(st.speed[0])
        fwd = np.array([np.cos(hd), np.sin(hd)])
        phase = float(np.pi * st.distance[0] / self._step_m(v))
        amp = self._amplitude(v)
        lift = (0.03 + 0.08 * max(0.0, v - 1.5)) if v > 0.05 else 0.0
        return st.xy[0], fwd, np.array([-fwd[1], fwd[0]]), phase, amp, lift

    def legs(self, t_s: float) -> tuple[Cylinder, Cylinder]:
        """The two legs (with shoes) at time ``t_s`` [s], world frame: what touches the floor."""
        c, fwd, left, phase, amp, lift_max = self._gait(t_s)
        hip = 0.47 * self.height_m
        out = []
        for side in (1.0, -1.0):
            foot = c + 0.8 * amp * side * np.sin(phase) * fwd + side * 0.09 * left
            lift = lift_max * max(0.0, side * np.cos(phase))
            out.append(
                Cylinder(
                    x=float(foot[0]),
                    y=float(foot[1]),
                    radius=self.leg_radius_m,
                    z0=lift,
                    z1=hip + 0.02,
                    colour_bgr=self.trousers_bgr,
                    lower_bgr=self.shoes_bgr,
                    z_split=lift + 0.08,
                )
            )
        return out[0], out[1]

    def primitives(self, t_s: float) -> tuple[Primitive, ...]:
        """The person's cylinders at time ``t_s`` [s], world frame: legs first, then arms and body."""
        c, fwd, left, phase, amp, _ = self._gait(t_s)
        x, y = float(c[0]), float(c[1])
        H = self.height_m
        out: list[Primitive] = list(self.legs(t_s))
        for side in (1.0, -1.0):
            arm = c - 0.6 * amp * side * np.sin(phase) * fwd + side * (self.torso_radius_m + 0.045) * left
            out.append(
                Cylinder(
                    x=float(arm[0]),
                    y=float(arm[1]),
                    radius=0.042,
                    z0=0.44 * H,
                    z1=0.8 * H,
                    colour_bgr=self.shirt_bgr,
                    lower_bgr=self.skin_bgr,
                    z_split=0.5 * H,
                )
            )
        out.append(
            Cylinder(
                x=x,
                y=y,
                radius=self.torso_radius_m,
                z0=0.47 * H,
                z1=0.82 * H,
                colour_bgr=self.shirt_bgr,
                lower_bgr=self.trousers_bgr,
                z_split=0.55 * H,
            )
        )
        out.append(Cylinder(x=x, y=y, radius=0.06, z0=0.82 * H, z1=0.87 * H, colour_bgr=self.skin_bgr))
        out.append(
            Cylinder(
                x=x,
                y=y,
                radius=0.095,
                z0=0.87 * H,
                z1=H,
                colour_bgr=self.hair_bgr,
                lower_bgr=self.skin_bgr,
                z_split=0.95 * H,
            )
        )
        out.append(
            Cylinder(
                x=x,
                y=y,
                radius=self.torso_radius_m + 0.005,
                z0=0.55 * H - 0.03,
                z1=0.55 * H,
                colour_bgr=(40.0, 40.0, 40.0),
            )
        )  # belt
        return tuple(out)


@dataclass(frozen=True, slots=True)
class OtherRobot:
    """Another mobile robot (paper Table 2): bumper, cylindrical body and a head."""

    object_id: str
    route: Route
    body_radius_m: float = 0.25
    body_height_m: float = 0.65
    body_bgr: BGR = (200.0, 200.0, 195.0)
    head_bgr: BGR = (60.0, 110.0, 200.0)
    bumper_bgr: BGR = (35.0, 35.0, 35.0)
    kind: ObjectKind = "robot"

    def __post_init__(self) -> None:
        if not 0.05 < self.body_radius_m < 1.0:
            raise InputError(
                f"body radius must be in (0.05, 1.0) m, got {self.body_radius_m}", where="field 'body_radius_m'"
            )

    @property
    def radius(self) -> float:
        """Footprint radius [m] (the bumper)."""
        return self.body_radius_m + 0.01

    def footprint(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World footprint centres (N, 2) [m] and speeds (N,) [m/s] at times ``t_s`` (N,) [s]."""
        st = self.route.state(np.asarray(t_s, dtype=float))
        return st.xy, st.speed

    def primitives(self, t_s: float) -> tuple[Primitive, ...]:
        """The robot's cylinders at time ``t_s`` [s], world frame."""
        st = self.route.state(np.array([t_s]))
        x, y = (float(v) for v in st.xy[0])
        r = self.body_radius_m
        h = self.body_height_m
        return (
            Cylinder(x=x, y=y, radius=r + 0.01, z0=0.0, z1=0.09, colour_bgr=self.bumper_bgr),
            Cylinder(x=x, y=y, radius=r, z0=0.09, z1=h, colour_bgr=self.body_bgr, lower_bgr=self.head_bgr, z_split=0.2),
            Cylinder(x=x, y=y, radius=0.6 * r, z0=h, z1=h + 0.3, colour_bgr=self.head_bgr),
        )
