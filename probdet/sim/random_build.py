"""The randomised scene as a :class:`~probdet.sim.simulation.Simulation`, from its draw.

:func:`build_random` draws the factors (:func:`probdet.sim.random_draw.draw_factors`) and makes
the camera, textures (floor kind, brightness gradient, pools of light, wall and skirting colours),
static objects (boxes, cylinders, tables and chairs on legs), people and another robot, the
robot's route, wheel odometry errors and the sensor (white balance, gain ramp, flicker, noise).
Textures take their randomness from a stream of their own, so the draw alone fixes every factor.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from probdet.camera import HyperbolicMirror
from probdet.floor import FreeSpace
from probdet.io.models import load_odometry_model
from probdet.sim.actors import OtherRobot, Person
from probdet.sim.cast_shadows import bake_cast_shadows
from probdet.sim.gloss import Gloss
from probdet.sim.random_draw import DURATION_S, FPS, draw_factors, mover_route, route_segments
from probdet.sim.render import bake_contact_shadows
from probdet.sim.scene import Box, Cylinder, Room, Scene, StaticObstacle
from probdet.sim.simulation import IlluminationChange, SensorSpec, Simulation, streams
from probdet.sim.texture import FloorSpec, FloorTexture, WallTexture, make_floor_texture, make_wall_texture
from probdet.sim.wheel_odometry import WheelErrors
from probdet.sim.world import random_light

__all__ = ["build_random", "random_camera_from", "DESCRIPTION"]

DESCRIPTION = (
    "a randomised room, camera, clutter, people, ego-motion, odometry errors and light, drawn per seed "
    "from the ranges of docs/simulator.md (writes scenario.yaml)"
)
FREE_SPACE = FreeSpace(x=(-0.5, 0.5), y=(-1.0, 1.0))
_BODY_M = 0.32  # the robot's body: the annulus starts where the floor is this far from the axis


def random_camera_from(c: dict[str, Any]) -> HyperbolicMirror:
    """The camera of a draw's ``camera`` mapping (usable annulus from the robot's body to ``r_max_px``)."""
    Z = c["c"] - c["focus_height_m"]
    cam = HyperbolicMirror(
        b=c["b"],
        c=c["c"],
        f=c["focal_px"],
        Z=Z,
        cx=c["cx"],
        cy=c["cy"],
        r_min_px=1.0,
        r_max_px=c["r_max_px"],
        width=c["width"],
        height=c["height"],
    )
    r_min = math.ceil(float(cam.radius_px(np.array([_BODY_M]))[0]))
    return cam.with_params(r_min_px=float(r_min))


def _obstacle(k: int, s: dict[str, Any]) -> StaticObstacle:
    x, y, yaw, col = s["x"], s["y"], s["yaw"], tuple(s["colour_bgr"])
    hx, hy, h = s["half_x"], s["half_y"], s["height_m"]
    oid = f"o{k + 1}"
    if s["kind"] == "box":
        return StaticObstacle(oid, "box", x, y, s["radius_m"], (Box(x, y, yaw, hx, hy, 0.0, h, col),))
    if s["kind"] == "cylinder":
        return StaticObstacle(oid, "other", x, y, s["radius_m"], (Cylinder(x, y, hx, 0.0, h, col),))
    c, sn = math.cos(yaw), math.sin(yaw)
    table = s["kind"] == "table"
    leg_r = 0.025 if table else 0.018
    seat = 0.70 if table else 0.44
    prims: list = []
    for sx, sy in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
        lx = x + c * sx * (hx - 0.04) - sn * sy * (hy - 0.04)
        ly = y + sn * sx * (hx - 0.04) + c * sy * (hy - 0.04)
        prims.append(Cylinder(lx, ly, leg_r, 0.0, seat, col if not table else (50.0, 50.0, 55.0)))
    prims.append(Box(x, y, yaw, hx, hy, seat, seat + 0.04, col))
    if not table:  # the chair's back along its -x edge
        bx, by = x - c * (hx - 0.02), y - sn * (hx - 0.02)
        prims.append(Box(bx, by, yaw, 0.02, hy, seat + 0.04, h, col))
    return StaticObstacle(oid, "other", x, y, s["radius_m"], tuple(prims))


def _actor(k: int, m: dict[str, Any]) -> Any:
    route = mover_route(m)
    if m["kind"] == "robot":
        return OtherRobot(f"r{k + 1}", route, body_radius_m=m["body_radius_m"], body_height_m=m["body_height_m"])
    return Person(
        object_id=f"p{k + 1}",
        route=route,
        height_m=m["height_m"],
        shirt_bgr=tuple(m["shirt_bgr"]),
        trousers_bgr=tuple(m["trousers_bgr"]),
        shoes_bgr=tuple(m["shoes_bgr"]),
    )


def _lit_floor(tex: FloorTexture, room: dict[str, Any]) -> FloorTexture:
    """The floor texture times a brightness gradient across the room and pools of light (world-fixed)."""
    h, w = tex.fine.shape[:2]
    res = tex.resolution_m
    xs = tex.origin_m[0] + (np.arange(w) + 0.5) * res
    ys = tex.origin_m[1] + (np.arange(h) + 0.5) * res
    X, Y = np.meshgrid(xs.astype(np.float32), ys.astype(np.float32))
    a = room["gradient_dir_rad"]
    proj = math.cos(a) * X + math.sin(a) * Y
    span = max(float(proj.max() - proj.min()), 1e-6)
    gain = 1.0 + room["gradient"] * ((proj - proj.min()) / span - 0.5)
    for p in room["pools"]:
        gain += p["gain"] * np.exp(-((X - p["x"]) ** 2 + (Y - p["y"]) ** 2) / (2 * p["sigma_m"] ** 2))
    g = gain[..., None]

    def lit(img: np.ndarray) -> np.ndarray:
        return np.clip(img.astype(np.float32) * g + 0.5, 0, 255).astype(np.uint8)

    return FloorTexture(fine=lit(tex.fine), coarse=lit(tex.coarse), origin_m=tex.origin_m, resolution_m=res)


def _scene(rng: np.random.Generator, f: dict[str, Any], obstacles: tuple, actors: tuple) -> Scene:
    r = f["room"]
    room = Room(r["x0"], r["x1"], r["y0"], r["y1"], wall_height_m=r["wall_height_m"])
    base = tuple(float(v) for v in r["floor_bgr"])
    kind = r["floor_kind"]
    planks = kind == "planks"
    spec = FloorSpec(
        pattern="carpet" if kind == "carpet" else "planks" if planks else "tiles",
        colours_bgr=(base,),
        tile_m=r["tile_m"] / 3.0 if planks else r["tile_m"],  # boards 0.1-0.2 m wide
        grout_bgr=tuple(float(v) * 0.82 for v in base),
        grout_m=0.0 if kind == "plain" else 0.004 if planks else 0.012,
        tile_jitter=0.0 if kind == "plain" else 0.08 if planks else 0.04,
        blotch=0.04,
        speckle=r["speckle"],
    )
    tex = make_floor_texture(spec, (room.x0 - 0.05, room.x1 + 0.05, room.y0 - 0.05, room.y1 + 0.05), rng)
    g = r["gloss"]
    walls = []
    for k, length in enumerate((room.y1 - room.y0, room.y1 - room.y0, room.x1 - room.x0, room.x1 - room.x0)):
        wt = make_wall_texture(length, room.wall_height_m, tuple(float(v) for v in r["wall_bgr"][k]), rng)
        if r["skirting_bgr"] is not None:
            img = wt.image.copy()
            n = int(round(0.1 / wt.resolution_m))
            noise = 2.0 * rng.standard_normal(img[:n].shape[:2] + (1,))
            img[:n] = np.clip(np.asarray(r["skirting_bgr"], dtype=float) + noise + 0.5, 0, 255).astype(np.uint8)
            wt = WallTexture(image=img, resolution_m=wt.resolution_m)
        walls.append(wt)
    light = random_light(rng)  # drawn after the walls, as before the cast shadows needed it
    static = [p for o in obstacles for p in o.primitives]
    tex = bake_cast_shadows(bake_contact_shadows(tex, static), static, light, f["light"]["cast_shadow_strength"])
    tex = _lit_floor(tex, r)
    return Scene(
        room=room,
        floor=tex,
        walls=tuple(walls),
        light=light,
        ceiling_bgr=(225.0, 225.0, 225.0),
        obstacles=obstacles,
        actors=actors,
        gloss=None if g is None else Gloss(tuple(tuple(p) for p in g["lamps_m"]), g["strength"], g["spread_rad"]),
        cast_shadow_strength=f["light"]["cast_shadow_strength"],
    )


def build_random(seed: int, overrides: tuple[tuple[str, Any], ...] = ()) -> Simulation:
    """The randomised scene of ``seed`` with the factor ranges ``overrides`` (a ``sim.random:`` block).

    The simulation carries its draw (``factors``), which :func:`~probdet.sim.simulation.write_simulation`
    writes as ``scenario.yaml``.
    """
    f = draw_factors(seed, overrides)
    if overrides:
        from probdet.sim.random_ranges import ranges_to_mapping

        f["ranges"] = ranges_to_mapping(overrides)
    rng = streams("random", seed)["camera"]  # the textures' stream (the camera has no randomness left)
    obstacles = tuple(_obstacle(k, s) for k, s in enumerate(f["statics"]))
    actors = tuple(_actor(k, m) for k, m in enumerate(f["movers"]))
    o, li = f["odometry"], f["light"]
    slip = o["slip"] or {}
    wheels = WheelErrors(
        wheel_radius_error=o["wheel_radius_error"],
        wheel_base_error=o["wheel_base_error"],
        left_right_difference=o["left_right_difference"],
        slip_start_s=slip.get("t_start_s"),
        slip_duration_s=slip.get("duration_s", 0.0),
        slip_extra=slip.get("extra", 0.0),
    )
    base = load_odometry_model("default")
    k = o["noise_scale"]
    noise = type(base)(
        trans_frac=k * base.trans_frac,
        trans_floor_m=k * base.trans_floor_m,
        rot_frac=k * base.rot_frac,
        rot_per_m=k * base.rot_per_m,
        rot_floor_rad=k * base.rot_floor_rad,
    )
    ramp = li["gain_ramp"]
    change = None if ramp is None else IlluminationChange(ramp["t_start_s"], ramp["duration_s"], (ramp["factor"],) * 3)
    wb = li["white_balance"]
    sensor = SensorSpec(
        gain_bgr=(wb[0], wb[1], wb[2]),
        noise_sigma=li["noise_sigma"],
        change=change,
        flicker=(li["flicker_amplitude"], li["flicker_hz"], li["flicker_phase_rad"]),
        exposure_s=li["exposure_ms"] / 1000.0,
    )
    return Simulation(
        name="random",
        seed=seed,
        description=DESCRIPTION,
        fps=FPS,
        n_frames=int(DURATION_S * FPS),
        camera=random_camera_from(f["camera"]),
        scene=_scene(rng, f, obstacles, actors),
        robot=route_segments(f["ego"]["segments"]),
        odometry=noise,
        sensor=sensor,
        free_space=FREE_SPACE,
        wheels=wheels,
        factors=f,
    )
