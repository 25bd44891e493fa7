"""Random but sensible worlds: what a real room varies from one recording to the next.

Each builder draws from an explicit generator, within ranges a real deployment sees: the camera's
mirror centre a few pixels off and its focal length within 10 percent, floor and wall colours,
light direction and strength, exposure, pixel noise, clutter, clothing, walking speeds, small
odometry biases. Methods cannot be tuned to one picture.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from probdet.camera import HyperbolicMirror
from probdet.io.camera_file import load_camera
from probdet.io.models import load_odometry_model, models_dir
from probdet.odometry import OdometryNoise
from probdet.sim.actors import Person
from probdet.sim.motion import Route
from probdet.sim.palettes import CLOTHES_BGR, FLOORS_BGR, SKIN_BGR, TROUSERS_BGR, WALLS_BGR
from probdet.sim.render import bake_contact_shadows
from probdet.sim.scene import Box, Cylinder, Light, Room, Scene, StaticObstacle
from probdet.sim.texture import FloorSpec, make_floor_texture, make_wall_texture

__all__ = [
    "random_camera",
    "random_floor",
    "random_room",
    "random_light",
    "make_scene",
    "place_clutter",
    "random_person",
    "random_odometry",
    "polyline_samples",
]

_BOXES = ((60, 110, 160), (70, 130, 180), (50, 80, 120), (180, 80, 40), (40, 150, 190), (150, 150, 150), (40, 60, 160))


def _jitter(rng: np.random.Generator, colour: tuple[float, ...], amount: float) -> tuple[float, float, float]:
    c = np.clip(np.asarray(colour, dtype=float) + rng.uniform(-amount, amount, 3), 0, 255)
    return (float(round(c[0])), float(round(c[1])), float(round(c[2])))


def random_camera(rng: np.random.Generator, base: HyperbolicMirror | None = None) -> HyperbolicMirror:
    """``base`` (the default camera when None) with its mirror centre up to 3 px off and its focal
    length within 10 %."""
    if base is None:
        base = load_camera(models_dir() / "cameras" / "default.yaml")
    return base.with_params(
        cx=round(base.cx + rng.uniform(-3, 3), 2),
        cy=round(base.cy + rng.uniform(-3, 3), 2),
        f=round(base.f * rng.uniform(0.9, 1.1), 2),
    )


def random_floor(rng: np.random.Generator, *, pattern: str | None = None) -> FloorSpec:
    """A floor: one or two similar colours of tiles or carpet (``checker``: two distinct colours)."""
    pattern = pattern or str(rng.choice(["tiles", "tiles", "carpet"]))
    base = _jitter(rng, FLOORS_BGR[int(rng.integers(len(FLOORS_BGR)))], 12)
    if pattern == "checker":
        other = FLOORS_BGR[int(rng.integers(len(FLOORS_BGR)))]
        dark = np.asarray(other, dtype=float) * rng.uniform(0.45, 0.6)
        colours: tuple = (base, _jitter(rng, tuple(dark), 6))
    elif rng.random() < 0.5:
        k = rng.uniform(0.92, 0.96)
        colours = (base, _jitter(rng, tuple(np.asarray(base) * k), 3))
    else:
        colours = (base,)
    grout = tuple(float(v) for v in np.round(np.asarray(base) * rng.uniform(0.75, 0.88)))
    return FloorSpec(
        pattern=pattern,
        colours_bgr=colours,
        tile_m=float(rng.uniform(0.3, 0.6)),
        grout_bgr=grout,
        tile_jitter=float(rng.uniform(0.02, 0.05)),
        blotch=float(rng.uniform(0.03, 0.07)),
        speckle=float(rng.uniform(4.0, 7.0)),
    )


def random_room(
    rng: np.random.Generator, *, x: tuple[float, float] = (-3.5, 8.0), y: tuple[float, float] = (-3.5, 3.5)
) -> Room:
    """A room around the robot's start (world origin); each wall up to 0.5 m farther than given."""
    return Room(
        x0=x[0] - float(rng.uniform(0, 0.5)),
        x1=x[1] + float(rng.uniform(0, 0.5)),
        y0=y[0] - float(rng.uniform(0, 0.5)),
        y1=y[1] + float(rng.uniform(0, 0.5)),
        wall_height_m=float(rng.uniform(2.4, 3.0)),
    )


def random_light(rng: np.random.Generator) -> Light:
    """A directional light 50-75 degrees above the horizon from any azimuth."""
    az = rng.uniform(-np.pi, np.pi)
    el = np.radians(rng.uniform(50, 75))
    d = (float(np.cos(el) * np.cos(az)), float(np.cos(el) * np.sin(az)), float(np.sin(el)))
    return Light(direction=d, ambient=float(rng.uniform(0.55, 0.7)), diffuse=float(rng.uniform(0.35, 0.5)))


def random_odometry(rng: np.random.Generator, model: str = "default", *, jitter: bool = True) -> OdometryNoise:
    """The named odometry model, with a small random scale and heading bias when ``jitter``."""
    noise = load_odometry_model(model)
    if not jitter:
        return noise
    return replace(
        noise,
        scale_error=float(noise.scale_error + rng.normal(0.0, 0.004)),
        heading_drift_rad_per_m=float(noise.heading_drift_rad_per_m + rng.normal(0.0, 0.004)),
    )


def polyline_samples(points_m: np.ndarray, step_m: float = 0.05) -> np.ndarray:
    """Points (K, 2) every ``step_m`` [m] along the polyline through ``points_m`` (P, 2)."""
    p = np.asarray(points_m, dtype=float).reshape(-1, 2)
    out = [p[:1]]
    for a, b in zip(p[:-1], p[1:], strict=True):
        n = max(1, int(np.ceil(np.hypot(*(b - a)) / step_m)))
        out.append(a + (b - a) * (np.arange(1, n + 1) / n)[:, None])
    return np.concatenate(out)


def _obstacle(rng: np.random.Generator, oid: str, x: float, y: float, kind: str) -> StaticObstacle:
    col = _jitter(rng, _BOXES[int(rng.integers(len(_BOXES)))], 15)
    yaw = float(rng.uniform(-np.pi, np.pi))
    if kind == "box":
        hx, hy = float(rng.uniform(0.15, 0.35)), float(rng.uniform(0.15, 0.35))
        b = Box(x=x, y=y, yaw=yaw, half_x=hx, half_y=hy, z0=0.0, z1=float(rng.uniform(0.3, 0.9)), colour_bgr=col)
        return StaticObstacle(oid, "box", x, y, b.radius, (b,))
    if kind == "shelf":
        b = Box(
            x=x,
            y=y,
            yaw=yaw,
            half_x=0.2,
            half_y=float(rng.uniform(0.4, 0.7)),
            z0=0.0,
            z1=float(rng.uniform(1.5, 2.0)),
            colour_bgr=col,
        )
        return StaticObstacle(oid, "box", x, y, b.radius, (b,))
    if kind == "pillar":
        r = float(rng.uniform(0.15, 0.3))
        return StaticObstacle(oid, "other", x, y, r, (Cylinder(x, y, r, 0.0, 2.4, col),))
    if kind == "bin":
        r = float(rng.uniform(0.14, 0.22))
        return StaticObstacle(oid, "other", x, y, r, (Cylinder(x, y, r, 0.0, float(rng.uniform(0.45, 0.7)), col),))
    # table: four legs and a top
    hx, hy = float(rng.uniform(0.3, 0.5)), float(rng.uniform(0.3, 0.5))
    c, s = np.cos(yaw), np.sin(yaw)
    legs = []
    for sx, sy in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
        lx = x + c * sx * (hx - 0.04) - s * sy * (hy - 0.04)
        ly = y + s * sx * (hx - 0.04) + c * sy * (hy - 0.04)
        legs.append(Cylinder(float(lx), float(ly), 0.025, 0.0, 0.7, (50.0, 50.0, 55.0)))
    top = Box(x=x, y=y, yaw=yaw, half_x=hx, half_y=hy, z0=0.7, z1=0.74, colour_bgr=col)
    return StaticObstacle(oid, "other", x, y, top.radius, (*legs, top))


def place_clutter(
    rng: np.random.Generator,
    room: Room,
    n: int,
    keep_out: list[tuple[np.ndarray, float]],
    *,
    kinds: tuple[str, ...] = ("box", "box", "shelf", "pillar", "bin", "table"),
    prefix: str = "o",
    max_tries: int = 4000,
) -> tuple[StaticObstacle, ...]:
    """Up to ``n`` static obstacles in ``room``, clear of each other and of ``keep_out``.

    ``keep_out`` holds (points (K, 2) world [m], clearance [m]) pairs: no obstacle footprint comes
    within the clearance of any of those points (routes, the free-space rectangle).
    """
    placed: list[StaticObstacle] = []
    for _ in range(max_tries):
        if len(placed) >= n:
            break
        kind = str(rng.choice(kinds))
        x = float(rng.uniform(room.x0 + 0.4, room.x1 - 0.4))
        y = float(rng.uniform(room.y0 + 0.4, room.y1 - 0.4))
        ob = _obstacle(rng, f"{prefix}{len(placed) + 1}", x, y, kind)
        if not room.contains(np.array([[x, y]]), margin_m=ob.radius + 0.05)[0]:
            continue
        ok = all(np.min(np.hypot(*(pts - [x, y]).T)) > clear + ob.radius for pts, clear in keep_out)
        ok = ok and all(np.hypot(o.x - x, o.y - y) > o.radius + ob.radius + 0.15 for o in placed)
        if ok:
            placed.append(ob)
    return tuple(placed)


def random_person(rng: np.random.Generator, oid: str, route: Route) -> Person:
    """A person of random height and clothing on ``route``."""
    return Person(
        object_id=oid,
        route=route,
        height_m=float(rng.uniform(1.55, 1.9)),
        shirt_bgr=_jitter(rng, CLOTHES_BGR[int(rng.integers(len(CLOTHES_BGR)))], 20),
        trousers_bgr=_jitter(rng, TROUSERS_BGR[int(rng.integers(len(TROUSERS_BGR)))], 15),
        shoes_bgr=_jitter(rng, (30.0, 30.0, 35.0), 20),
        skin_bgr=_jitter(rng, SKIN_BGR[int(rng.integers(len(SKIN_BGR)))], 10),
        torso_radius_m=float(rng.uniform(0.15, 0.2)),
        leg_radius_m=float(rng.uniform(0.055, 0.075)),
    )


def make_scene(
    rng: np.random.Generator,
    room: Room,
    floor: FloorSpec,
    obstacles: tuple[StaticObstacle, ...],
    actors: tuple,
    *,
    light: Light | None = None,
) -> Scene:
    """Textures for ``room`` and ``floor`` (with the obstacles' contact shadows), random wall colours
    and light; the assembled scene."""
    tex = make_floor_texture(floor, (room.x0 - 0.05, room.x1 + 0.05, room.y0 - 0.05, room.y1 + 0.05), rng)
    tex = bake_contact_shadows(tex, [p for o in obstacles for p in o.primitives])
    order = rng.permutation(len(WALLS_BGR))
    walls = tuple(
        make_wall_texture(length, room.wall_height_m, _jitter(rng, WALLS_BGR[order[k]], 10), rng)
        for k, length in enumerate((room.y1 - room.y0, room.y1 - room.y0, room.x1 - room.x0, room.x1 - room.x0))
    )
    return Scene(
        room=room,
        floor=tex,
        walls=walls,
        light=light or random_light(rng),
        ceiling_bgr=_jitter(rng, (225.0, 225.0, 225.0), 10),
        obstacles=obstacles,
        actors=actors,
    )
