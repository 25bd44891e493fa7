"""The built-in scenario suite: the paper's experiments (Sections 4.3, 4.4) and harder cases.

Every scenario is a function of its seed alone: the seed picks the camera (mirror centre, focal
length), the room, floor and wall colours, light, clutter, clothing, speeds and odometry bias
within sensible ranges. The robot always starts at the world origin facing +x with the
``free_space`` rectangle (robot frame) free of objects, for floor-colour learning.

``SCENARIOS`` maps a name to a :class:`Scenario`; calling one, ``SCENARIOS[name](seed, output)``,
writes the sequence directory and returns its path (the same shape as the interaction scenarios).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from probdet.errors import InputError
from probdet.floor import FreeSpace
from probdet.sim.actors import OtherRobot
from probdet.sim.floorlike import add_base_band, colour_at_distance, floor_mean_bgr, paint_skirting, slow_light_drift
from probdet.sim.motion import Arc, Drive, RobotRoute, Rotate, Route, Waypoint
from probdet.sim.simulation import IlluminationChange, SensorSpec, Simulation, streams, write_simulation
from probdet.sim.world import (
    make_scene,
    place_clutter,
    polyline_samples,
    random_camera,
    random_floor,
    random_odometry,
    random_person,
    random_room,
)

__all__ = ["Scenario", "SCENARIOS", "CONTRAST_SCENARIOS", "FREE_SPACE", "FPS", "DURATION_S", "paper_conditions"]

FREE_SPACE = FreeSpace(x=(-0.5, 0.5), y=(-1.0, 1.0))
FPS = 30.0
DURATION_S = 8.0


@dataclass(frozen=True, slots=True)
class Scenario:
    """A named, seeded scenario: ``build(seed)`` gives the :class:`Simulation`; calling writes it."""

    name: str
    description: str
    build: Callable[[int], Simulation]

    def __call__(self, seed: int, output: str | Path, *, duration_s: float | None = None) -> Path:
        """Render the scenario for ``seed`` into the sequence directory ``output``; return it.

        ``duration_s`` cuts the sequence short (at least one frame).
        """
        sim = self.build(seed)
        if duration_s is not None:
            if not duration_s > 0:
                raise InputError(f"must be > 0 s, got {duration_s}", where="field 'duration_s'")
            sim = replace(sim, n_frames=max(1, min(sim.n_frames, int(round(duration_s * sim.fps)))))
        return write_simulation(sim, output)


def _free_space_points() -> np.ndarray:
    xs = np.linspace(FREE_SPACE.x[0], FREE_SPACE.x[1], 21)
    ys = np.linspace(FREE_SPACE.y[0], FREE_SPACE.y[1], 41)
    return np.stack(np.meshgrid(xs, ys), axis=-1).reshape(-1, 2)


def _assemble(
    name: str,
    seed: int,
    rng: np.random.Generator,
    robot: RobotRoute,
    actors: tuple,
    *,
    floor: str | None = None,
    n_clutter: int = 7,
    path_clearance: float = 0.7,
    odometry: str = "default",
    jitter_odometry: bool = True,
    change: IlluminationChange | None = None,
    room_x: tuple[float, float] = (-3.5, 8.0),
    room_y: tuple[float, float] = (-3.1, 3.1),
    plain_floor: list | None = None,
) -> Simulation:
    rs = streams(name, seed)
    camera = random_camera(rs["camera"])
    room = random_room(rng, x=room_x, y=room_y)
    t = np.arange(int(DURATION_S * FPS)) / FPS
    keep = [(robot.poses(t)[:, :2], path_clearance), (_free_space_points(), 0.1)]
    for a in actors:
        keep.append((polyline_samples(np.array([[w.x, w.y] for w in a.route.waypoints])), a.radius + 0.35))
    obstacles = place_clutter(rng, room, n_clutter, keep)
    spec = random_floor(rng, pattern=floor)
    if plain_floor is not None:  # one base colour ("the color of the floor is not complex"); the spec is handed back
        spec = replace(spec, colours_bgr=spec.colours_bgr[:1])
        plain_floor.append(spec)
    scene = make_scene(rng, room, spec, obstacles, actors)
    wb = rng.uniform(0.97, 1.03, 3) * rng.uniform(0.88, 1.12)
    sensor = SensorSpec(
        gain_bgr=(float(wb[0]), float(wb[1]), float(wb[2])), noise_sigma=float(rng.uniform(1.5, 3.0)), change=change
    )
    return Simulation(
        name=name,
        seed=seed,
        description=SCENARIOS[name].description,
        fps=FPS,
        n_frames=len(t),
        camera=camera,
        scene=scene,
        robot=robot,
        odometry=random_odometry(rng, odometry, jitter=jitter_odometry),
        sensor=sensor,
        free_space=FREE_SPACE,
    )


def _drive(rng: np.random.Generator) -> tuple[RobotRoute, float]:
    """A straight drive at 0.3-0.5 m/s for the whole sequence; returns the route and its speed."""
    v = float(rng.uniform(0.3, 0.5))
    return RobotRoute((Drive(v * (DURATION_S + 1.0), v),)), v


def _route_a(rng: np.random.Generator, speed: float, *, back: bool = False) -> Route:
    """Straight toward the robot and past it, at a lateral offset of 0.8-1.1 m (more when running)."""
    y = float(rng.choice([-1.0, 1.0]) * (rng.uniform(0.8, 1.1) + (0.1 if speed > 2.0 else 0.0)))
    wps = [Waypoint(6.5, y), Waypoint(-3.0, y, speed_m_s=speed, pause_s=float(rng.uniform(0.5, 1.0)))]
    if back:
        wps.append(Waypoint(6.5, y, speed_m_s=speed))
    return Route(tuple(wps), start_s=float(rng.uniform(0.3, 1.0)))


def _route_b(
    rng: np.random.Generator, speed: float, crossings: int, robot_v: float, half_width_m: float = 2.5
) -> Route:
    """Across the robot's path (perpendicular to it), back and forth ``crossings`` times, each
    crossing 1.6-2.6 m ahead of where the robot (driving at ``robot_v``) is at that moment; between
    crossings the person walks along the side to the next crossing point."""
    side = float(rng.choice([-1.0, 1.0]))
    start = float(rng.uniform(0.2, 0.8))
    leg_s = 2.0 * half_width_m / speed
    t = start
    x = robot_v * (t + 0.5 * leg_s) + float(rng.uniform(1.6, 2.6))
    y = side * half_width_m
    wps = [Waypoint(x, y)]
    for k in range(crossings):
        if k > 0:  # along the side to the next crossing point
            x_next = max(x + 0.3, robot_v * (t + 0.5 * leg_s) + float(rng.uniform(1.6, 2.6)))
            t += (x_next - x) / speed
            x = x_next
            wps.append(Waypoint(x, y, speed_m_s=speed))
        y = -y
        pause = float(rng.uniform(0.2, 0.6))
        wps.append(Waypoint(x, y, speed_m_s=speed, pause_s=pause))
        t += leg_s + pause
    return Route(tuple(wps), start_s=start)


def _table2_pass_robot(seed: int) -> Simulation:
    rng = streams("table2_pass_robot", seed)["layout"]
    robot, v = _drive(rng)
    y = float(rng.choice([-1.0, 1.0]) * rng.uniform(0.8, 1.2))
    other = OtherRobot(
        "r1",
        Route((Waypoint(float(rng.uniform(5.0, 6.0)), y), Waypoint(-3.0, y, speed_m_s=float(rng.uniform(0.3, 0.5))))),
        body_radius_m=float(rng.uniform(0.2, 0.3)),
        body_height_m=float(rng.uniform(0.5, 0.8)),
    )
    return _assemble("table2_pass_robot", seed, rng, robot, (other,))


def _p1(seed: int) -> Simulation:
    rng = streams("p1", seed)["layout"]
    robot, v = _drive(rng)
    person = random_person(rng, "p1", _route_a(rng, float(rng.uniform(1.1, 1.3))))
    return _assemble("p1", seed, rng, robot, (person,))


def _p2(seed: int) -> Simulation:
    rng = streams("p2", seed)["layout"]
    robot, v = _drive(rng)
    person = random_person(rng, "p1", _route_b(rng, float(rng.uniform(1.1, 1.3)), 2, v))
    return _assemble("p2", seed, rng, robot, (person,))


def _p3(seed: int) -> Simulation:
    rng = streams("p3", seed)["layout"]
    robot, v = _drive(rng)
    person = random_person(rng, "p1", _route_a(rng, float(rng.uniform(2.7, 3.3)), back=True))
    return _assemble("p3", seed, rng, robot, (person,))


def _p4(seed: int) -> Simulation:
    rng = streams("p4", seed)["layout"]
    robot, v = _drive(rng)
    person = random_person(rng, "p1", _route_b(rng, float(rng.uniform(2.7, 3.3)), 4, v))
    return _assemble("p4", seed, rng, robot, (person,))


def _p5(seed: int) -> Simulation:
    rng = streams("p5", seed)["layout"]
    rate = float(rng.uniform(0.4, 0.6)) * float(rng.choice([-1.0, 1.0]))
    robot = RobotRoute((Rotate(abs(rate) * (DURATION_S + 1.0) * np.sign(rate), abs(rate)),))
    y = float(rng.choice([-1.0, 1.0]) * rng.uniform(0.8, 1.2))
    route = Route(
        (Waypoint(4.5, y), Waypoint(-3.0, y, speed_m_s=float(rng.uniform(1.1, 1.3)))),
        start_s=float(rng.uniform(0.3, 1.0)),
    )
    person = random_person(rng, "p1", route)
    return _assemble("p5", seed, rng, robot, (person,), path_clearance=1.1, room_x=(-4.0, 6.0))


def _two_people_crossing(seed: int) -> Simulation:
    rng = streams("two_people_crossing", seed)["layout"]
    robot, v = _drive(rng)
    sa, sb = float(rng.uniform(1.0, 1.4)), float(rng.uniform(1.0, 1.4))
    ta, tb = float(rng.uniform(0.5, 1.5)), float(rng.uniform(0.5, 1.5))
    t_mid = 0.5 * (ta + 2.5 / sa + tb + 2.5 / sb)  # both near the robot's path around then
    x = v * t_mid + float(rng.uniform(1.5, 2.2))
    dx = float(rng.uniform(0.6, 1.2))
    a = Route((Waypoint(x, -2.5), Waypoint(x + dx, 2.5, speed_m_s=sa)), start_s=ta)
    b = Route((Waypoint(x + dx, 2.5), Waypoint(x, -2.5, speed_m_s=sb)), start_s=tb)
    people = (random_person(rng, "p1", a), random_person(rng, "p2", b))
    return _assemble("two_people_crossing", seed, rng, robot, people)


def _illumination_change(seed: int) -> Simulation:
    rng = streams("illumination_change", seed)["layout"]
    robot, v = _drive(rng)
    person = random_person(rng, "p1", _route_a(rng, float(rng.uniform(1.1, 1.3))))
    k = float(rng.choice([0.6, 1.25])) * rng.uniform(0.95, 1.05, 3)
    change = IlluminationChange(
        t_start_s=float(rng.uniform(3.5, 4.5)),
        duration_s=float(rng.uniform(0.3, 0.8)),
        factor_bgr=(float(k[0]), float(k[1]), float(k[2])),
    )
    return _assemble("illumination_change", seed, rng, robot, (person,), change=change)


def _dense_clutter(seed: int) -> Simulation:
    rng = streams("dense_clutter", seed)["layout"]
    robot, v = _drive(rng)
    person = random_person(rng, "p1", _route_b(rng, float(rng.uniform(1.1, 1.3)), 2, v))
    return _assemble("dense_clutter", seed, rng, robot, (person,), n_clutter=18, path_clearance=0.55)


def _two_colour_floor(seed: int) -> Simulation:
    rng = streams("two_colour_floor", seed)["layout"]
    robot, v = _drive(rng)
    person = random_person(rng, "p1", _route_a(rng, float(rng.uniform(1.1, 1.3))))
    return _assemble("two_colour_floor", seed, rng, robot, (person,), floor="checker")


def _odometry_scale_3pct(seed: int) -> Simulation:
    rng = streams("odometry_scale_3pct", seed)["layout"]
    robot, v = _drive(rng)
    person = random_person(rng, "p1", _route_b(rng, float(rng.uniform(1.1, 1.3)), 2, v))
    return _assemble("odometry_scale_3pct", seed, rng, robot, (person,), odometry="scale3pct", jitter_odometry=False)


PAPER_CONTRAST = (14.0, 24.0)  # obstacle-base / skirting to floor colour distance drawn per seed [grey levels]


def paper_conditions(seed: int, *, contrast: float | None = None) -> Simulation:
    """``table2_paper_conditions`` for ``seed``, its base-to-floor colour distance set to ``contrast``
    [grey levels] (None: the seed's own draw from :data:`PAPER_CONTRAST`).

    Table 2 (another robot passes 0.8-1.2 m away while the robot drives straight) in a lab-sized
    room with a plain one-colour floor ("the color of the floor is not complex"), skirting boards and
    furniture bases whose colour lies ``contrast`` from the floor's, the usual contact shadows, and a
    light drifting by up to 6 % over the run. Every draw is made whatever ``contrast`` is, so a
    contrast sweep keeps the layout, routes and pixel noise of the seed.
    """
    name = "table2_paper_conditions"
    rng = streams(name, seed)["layout"]
    robot, v = _drive(rng)
    y = float(rng.choice([-1.0, 1.0]) * rng.uniform(0.8, 1.2))
    other = OtherRobot(
        "r1",
        Route((Waypoint(float(rng.uniform(4.2, 4.8)), y), Waypoint(-2.0, y, speed_m_s=float(rng.uniform(0.3, 0.5))))),
        body_radius_m=float(rng.uniform(0.2, 0.3)),
        body_height_m=float(rng.uniform(0.5, 0.8)),
    )
    drawn = float(rng.uniform(*PAPER_CONTRAST))
    c = drawn if contrast is None else float(contrast)
    drift = slow_light_drift(DURATION_S, float(rng.choice([-1.0, 1.0]) * rng.uniform(0.03, 0.06) + 1.0))
    floors: list = []
    sim = _assemble(
        name,
        seed,
        rng,
        robot,
        (other,),
        n_clutter=6,
        change=drift,
        room_x=(-2.5, 5.0),
        room_y=(-2.2, 2.2),
        plain_floor=floors,
    )
    sim_floor = floors[0]
    scene = sim.scene
    floor_bgr = floor_mean_bgr(sim_floor)
    skirting = colour_at_distance(floor_bgr, c, rng)
    h_skirt = float(rng.uniform(0.06, 0.1))
    walls = tuple(paint_skirting(w, skirting, h_skirt, rng=rng) for w in scene.walls)
    obstacles = tuple(
        add_base_band(o, colour_at_distance(floor_bgr, c, rng), float(rng.uniform(0.04, 0.08))) for o in scene.obstacles
    )
    return replace(sim, scene=replace(scene, walls=walls, obstacles=obstacles))


def _static_drive(seed: int) -> Simulation:
    rng = streams("static_drive", seed)["layout"]
    v = float(rng.uniform(0.3, 0.5))
    turn = float(rng.choice([-1.0, 1.0]) * np.pi / 2)
    robot = RobotRoute(
        (Drive(float(rng.uniform(1.2, 1.8)), v), Arc(turn, float(rng.uniform(0.8, 1.2)), v), Drive(3.0, v))
    )
    return _assemble("static_drive", seed, rng, robot, (), n_clutter=10, room_x=(-3.0, 6.5), room_y=(-4.0, 4.0))


SCENARIOS: dict[str, Scenario] = {
    s.name: s
    for s in (
        Scenario(
            "table2_pass_robot",
            "the robot and another robot drive past each other, 0.8-1.2 m apart (paper Section 4.3, Table 2)",
            _table2_pass_robot,
        ),
        Scenario(
            "p1",
            "pattern 1: a person walks on route A, straight toward and past the driving robot (paper Table 3)",
            _p1,
        ),
        Scenario(
            "p2", "pattern 2: a person walks on route B, crossing the driving robot's path twice (paper Table 3)", _p2
        ),
        Scenario("p3", "pattern 3: a person runs on route A, toward and past the robot and back (paper Table 3)", _p3),
        Scenario(
            "p4", "pattern 4: a person runs on route B, crossing the robot's path four times (paper Table 3)", _p4
        ),
        Scenario("p5", "pattern 5: the robot rotates in place while a person walks past (paper Table 3)", _p5),
        Scenario(
            "two_people_crossing",
            "two people cross each other's path in front of the driving robot",
            _two_people_crossing,
        ),
        Scenario(
            "illumination_change",
            "the light dims by 40 percent or brightens by 25 percent mid-run while a person walks on route A",
            _illumination_change,
        ),
        Scenario(
            "dense_clutter", "eighteen static obstacles close to the robot's path; a person crosses it", _dense_clutter
        ),
        Scenario(
            "two_colour_floor", "a floor of two distinct tile colours; a person walks on route A", _two_colour_floor
        ),
        Scenario(
            "odometry_scale_3pct",
            "wheels report 3 percent too far (models/odometry/scale3pct.yaml); a person crosses the robot's path",
            _odometry_scale_3pct,
        ),
        Scenario(
            "table2_paper_conditions",
            "Table 2 under the paper's conditions: another robot passes 0.8-1.2 m "
            "away in a lab-sized room with a plain floor, skirting boards and furniture bases 14-24 grey levels "
            "from the floor colour, and a slowly drifting light (issue 20)",
            paper_conditions,
        ),
        Scenario(
            "static_drive",
            "the robot drives, turns and drives on among static clutter; nothing moves (false-alarm test)",
            _static_drive,
        ),
    )
}


def _random(seed: int) -> Simulation:
    from probdet.sim.random_build import build_random

    return build_random(seed)


SCENARIOS["random"] = Scenario(
    "random",
    "a randomised room, camera, clutter, people, ego-motion, odometry errors "
    "and light per seed (docs/simulator.md; writes scenario.yaml)",
    _random,
)

# scenarios whose obstacle bases take a colour distance to the floor (the experiments' sim.contrast)
CONTRAST_SCENARIOS: dict[str, Callable[..., Simulation]] = {"table2_paper_conditions": paper_conditions}
