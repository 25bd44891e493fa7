"""The simulated world: a room with a textured floor, static obstacles and moving actors.

World frame: x, y on the floor, z up, floor at z = 0 [m]. Everything the renderer draws is one of
two primitives, a vertical :class:`Cylinder` or a yaw-rotated :class:`Box`; a person or a robot
is a handful of them (see :mod:`probdet.sim.actors`). Colours are BGR in [0, 255] (OpenCV order).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np

from probdet.errors import InputError
from probdet.sim.gloss import Gloss
from probdet.sim.texture import FloorTexture, WallTexture

__all__ = ["Cylinder", "Box", "Primitive", "Room", "Light", "StaticObstacle", "Actor", "Scene", "ObjectKind"]

ObjectKind = Literal["person", "robot", "box", "other"]
BGR = tuple[float, float, float]


@dataclass(frozen=True, slots=True)
class Cylinder:
    """A vertical cylinder in world coordinates [m]; below ``z_split`` it is ``lower_bgr``.

    Examples
    --------
    >>> Cylinder(x=1.0, y=0.0, radius=0.1, z0=0.0, z1=0.8, colour_bgr=(50, 60, 70)).z1
    0.8
    """

    x: float  # axis position [m]
    y: float
    radius: float  # [m]
    z0: float  # bottom height [m]
    z1: float  # top height [m]
    colour_bgr: BGR
    lower_bgr: BGR | None = None  # colour below z_split (shoes, skirting, bumper)
    z_split: float = 0.0  # [m]
    lower_floor_lit: bool = False  # the part below z_split is lit as the floor (a base band's foot)

    def __post_init__(self) -> None:
        if not self.radius > 0.0:
            raise InputError(f"radius must be > 0 m, got {self.radius}", where="field 'radius'")
        if not self.z1 > self.z0 >= 0.0:
            raise InputError(f"need 0 <= z0 < z1, got z0={self.z0}, z1={self.z1}", where="field 'z1'")


@dataclass(frozen=True, slots=True)
class Box:
    """A box standing on (or floating above) the floor, rotated by ``yaw`` about z [m, rad]."""

    x: float  # centre [m]
    y: float
    yaw: float  # rotation about z [rad], counter-clockwise
    half_x: float  # half extent along the box's own x [m]
    half_y: float  # half extent along its own y [m]
    z0: float  # bottom height [m]
    z1: float  # top height [m]
    colour_bgr: BGR
    floor_lit: bool = False  # lit as the floor, whatever the face (a base band at the floor)

    def __post_init__(self) -> None:
        if not (self.half_x > 0.0 and self.half_y > 0.0):
            raise InputError(f"half extents must be > 0 m, got {self.half_x}, {self.half_y}", where="field 'half_x'")
        if not self.z1 > self.z0 >= 0.0:
            raise InputError(f"need 0 <= z0 < z1, got z0={self.z0}, z1={self.z1}", where="field 'z1'")

    @property
    def radius(self) -> float:
        """Radius of the circumscribed footprint circle [m]."""
        return float(np.hypot(self.half_x, self.half_y))


Primitive = Cylinder | Box


@dataclass(frozen=True, slots=True)
class Room:
    """An axis-aligned rectangular room [m]; walls of height ``wall_height_m``."""

    x0: float
    x1: float
    y0: float
    y1: float
    wall_height_m: float = 2.5

    def __post_init__(self) -> None:
        if not (self.x1 > self.x0 and self.y1 > self.y0 and self.wall_height_m > 0):
            raise InputError(f"empty room x [{self.x0}, {self.x1}], y [{self.y0}, {self.y1}]", where="field 'room'")

    def contains(self, xy_world_m: np.ndarray, margin_m: float = 0.0) -> np.ndarray:
        """(N,) bool: which of the (N, 2) world points lie inside, ``margin_m`` from the walls."""
        p = np.asarray(xy_world_m, dtype=float).reshape(-1, 2)
        return (
            (p[:, 0] > self.x0 + margin_m)
            & (p[:, 0] < self.x1 - margin_m)
            & (p[:, 1] > self.y0 + margin_m)
            & (p[:, 1] < self.y1 - margin_m)
        )


@dataclass(frozen=True, slots=True)
class Light:
    """Ambient plus one directional light; shading is ``albedo (ambient + diffuse max(0, n.L))``."""

    direction: tuple[float, float, float] = (0.4, 0.3, 0.87)  # toward the light, world frame
    ambient: float = 0.62  # [1]
    diffuse: float = 0.45  # [1]

    def __post_init__(self) -> None:
        if not np.linalg.norm(self.direction) > 0:
            raise InputError("light direction must be non-zero", where="field 'direction'")
        if not (self.ambient >= 0 and self.diffuse >= 0):
            raise InputError("ambient and diffuse must be >= 0", where="field 'ambient'")

    def unit(self) -> np.ndarray:
        """Unit vector toward the light, shape (3,), world frame."""
        d = np.asarray(self.direction, dtype=float)
        return d / np.linalg.norm(d)


@dataclass(frozen=True, slots=True)
class StaticObstacle:
    """A static object: what ground truth reports (centre, footprint radius, kind) and its shape."""

    object_id: str
    kind: ObjectKind
    x: float  # footprint centre, world [m]
    y: float
    radius: float  # circumscribed footprint radius [m]
    primitives: tuple[Primitive, ...]


class Actor(Protocol):
    """Anything that moves: a person or another robot (see :mod:`probdet.sim.actors`)."""

    object_id: str
    kind: ObjectKind
    radius: float  # footprint radius [m]

    def footprint(self, t_s: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """World footprint centres (N, 2) [m] and speeds (N,) [m/s] at times ``t_s`` (N,)."""
        ...

    def primitives(self, t_s: float) -> tuple[Primitive, ...]:
        """The shapes to draw at time ``t_s`` [s]."""
        ...


@dataclass(frozen=True, slots=True, eq=False)
class Scene:
    """Everything in the world except the observing robot.

    ``walls`` are the faces at x = x0, x = x1, y = y0, y = y1, in that order; each texture's
    column runs along the wall in +y (x walls) or +x (y walls) from the room corner.
    """

    room: Room
    floor: FloorTexture
    walls: tuple[WallTexture, WallTexture, WallTexture, WallTexture]
    light: Light
    ceiling_bgr: BGR
    obstacles: tuple[StaticObstacle, ...]
    actors: tuple[Actor, ...]
    gloss: Gloss | None = None  # a glossy floor's lamp reflections (probdet.sim.gloss)
    cast_shadow_strength: float = 0.0  # shadows cast by the light, 0 (none) to 1 (one sharp light) [1]

    def primitives(self, t_s: float) -> list[Primitive]:
        """All shapes to draw at time ``t_s`` [s], world frame."""
        out: list[Primitive] = [p for o in self.obstacles for p in o.primitives]
        for a in self.actors:
            out.extend(a.primitives(t_s))
        return out
