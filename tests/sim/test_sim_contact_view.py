"""The line-of-sight trace to a mover's floor contact, against closed forms and against the renderer's rays."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from probdet.floor import RayGrid
from probdet.geometry import wrap_angle_rad
from probdet.sim.contact_view import contact_points, first_blocker, mover_contact_view
from probdet.sim.render import make_rays
from probdet.sim.scene import Box, Cylinder, Light, Room, Scene, StaticObstacle
from probdet.sim.texture import FloorSpec, WallTexture, make_floor_texture
from probdet.sim.truth_boundary import floor_seen, true_boundary_radius

GREY = (90.0, 90.0, 90.0)
START = np.array([0.0, 0.0, 1.0])


def _box(x=1.0, y=0.0, yaw=0.0, hx=0.05, hy=1.0, z1=2.0):
    return Box(x=x, y=y, yaw=yaw, half_x=hx, half_y=hy, z0=0.0, z1=z1, colour_bgr=GREY)


def test_a_box_blocks_exactly_when_its_top_reaches_the_line_of_sight():
    # from (0, 0, 1) m to the floor at (2, 0, 0) m the sight line is at z = 1 - x / 2: at the box's
    # far face (x = 1.05 m) it is 0.475 m above the floor, its lowest over the box
    end = np.array([[2.0, 0.0, 0.0]])
    assert first_blocker(START, end, [_box(z1=0.47)])[0] == -1
    assert first_blocker(START, end, [_box(z1=0.48)])[0] == 0
    # a box beyond the end does not block it, nor one beside the sight line
    assert first_blocker(START, end, [_box(x=2.5)])[0] == -1
    assert first_blocker(START, end, [_box(y=1.2, hy=0.1)])[0] == -1


def test_a_rotated_box_is_traced_in_its_own_axes():
    end = np.array([[2.0, 0.0, 0.0]])
    # 2 m long along its own x, 0.1 m wide: across the sight line when turned by 90 degrees ...
    bar = dict(x=1.0, y=0.6, hx=1.0, hy=0.05)
    assert first_blocker(START, end, [_box(yaw=np.pi / 2, **bar)])[0] == 0
    # ... and beside it (0.55-0.65 m to the left) when not turned
    assert first_blocker(START, end, [_box(yaw=0.0, **bar)])[0] == -1


def test_a_cylinder_blocks_when_the_sight_line_passes_within_its_radius_below_its_top():
    end = np.array([[2.0, 0.0, 0.0]])
    tall = dict(z0=0.0, z1=2.0, colour_bgr=GREY)
    assert first_blocker(START, end, [Cylinder(x=1.0, y=0.09, radius=0.1, **tall)])[0] == 0
    assert first_blocker(START, end, [Cylinder(x=1.0, y=0.11, radius=0.1, **tall)])[0] == -1

    # a table top 0.7-0.74 m high: the sight line is at that height over x = 0.52-0.6 m
    def top(x):
        return [Cylinder(x=x, y=0.0, radius=0.1, z0=0.7, z1=0.74, colour_bgr=GREY)]

    assert first_blocker(START, end, top(0.65))[0] == 0  # over x = 0.55-0.75 m: cut
    assert first_blocker(START, end, top(0.3))[0] == -1  # over x = 0.2-0.4 m: the sight line passes above
    assert first_blocker(START, end, top(0.9))[0] == -1  # over x = 0.8-1.0 m: it passes below


def test_the_nearest_blocker_is_named_and_a_segment_ignores_its_own_solid():
    ends = np.array([[2.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    prims = [_box(x=1.5), _box(x=0.8)]
    np.testing.assert_array_equal(first_blocker(START, ends, prims), [1, 1])
    np.testing.assert_array_equal(first_blocker(START, ends, prims, skip=np.array([1, -1])), [0, 1])
    # a sample on a solid's surface is not blocked by that solid
    leg = Cylinder(x=2.1, y=0.0, radius=0.1, z0=0.0, z1=0.8, colour_bgr=GREY)
    pts, owner = contact_points([leg], np.zeros(2))
    assert pts.shape == (5, 3) and (owner == 0).all()
    np.testing.assert_allclose(np.hypot(pts[:, 0] - 2.1, pts[:, 1]), 0.1, atol=1e-12)
    assert (pts[:, 0] <= 2.1).all()  # the half facing the viewpoint
    assert (first_blocker(START, pts, [leg]) == -1).all()


@dataclass(frozen=True)
class _Legs:
    """A stand-in mover: fixed cylinders."""

    object_id: str
    parts: tuple
    kind: str = "person"

    def primitives(self, t_s):
        return self.parts

    def footprint(self, t_s):
        return np.zeros((np.size(t_s), 2)), np.zeros(np.size(t_s))


ROOM = Room(-5.0, 5.0, -5.0, 5.0)
FLOOR = make_floor_texture(FloorSpec(), (-5.05, 5.05, -5.05, 5.05), np.random.default_rng(0))
WALL = WallTexture(np.full((125, 200, 3), 90, np.uint8), 0.02)


def _scene(obstacles, actors):
    obs = tuple(StaticObstacle(f"o{k}", "box", b.x, b.y, b.radius, (b,)) for k, b in enumerate(obstacles))
    return Scene(
        room=ROOM, floor=FLOOR, walls=(WALL,) * 4, light=Light(), ceiling_bgr=GREY, obstacles=obs, actors=actors
    )


def _leg(x, y):
    return Cylinder(x=x, y=y, radius=0.07, z0=0.0, z1=0.8, colour_bgr=GREY)


def test_contact_view_agrees_with_the_renderers_boundary(camera):
    """Over random placements of a leg and a box, the trace says 'seen' exactly when the leg moves the
    rendered floor boundary on some ray toward it (a box taller than the mirror hides all behind it)."""
    rng = np.random.default_rng(3125)
    rays, grid = make_rays(camera), RayGrid.build(camera)
    pose = np.zeros(3)
    agree, n_seen, n_hidden = 0, 0, 0
    for _ in range(30):
        d, phi = rng.uniform(1.2, 3.5), rng.uniform(-np.pi, np.pi)
        leg = _leg(d * np.cos(phi), d * np.sin(phi))
        db, dphi = rng.uniform(0.6, d - 0.4), rng.uniform(-0.25, 0.25)
        box = _box(x=db * np.cos(phi + dphi), y=db * np.sin(phi + dphi), yaw=phi, hx=0.1, hy=0.2, z1=1.5)
        scene = _scene([box], (_Legs("p1", (leg,)),))
        view = mover_contact_view(scene, camera, pose, 0.0, 0)
        if 0 < view.n_seen < view.n_samples:
            continue  # the box's edge cuts the contact: either answer is right
        all_, static = (true_boundary_radius(floor_seen(rays, s, pose, 0.0), grid) for s in (scene, _scene([box], ())))
        half = np.arcsin(0.07 / d)
        toward = np.abs(wrap_angle_rad(grid.angle_rad - phi)) <= half
        with np.errstate(invalid="ignore"):
            moved = (np.isfinite(all_) & ~(static - 1.0 <= all_))[toward].any()
        agree += int(moved == (view.cause == "seen"))
        n_seen += int(view.cause == "seen")
        n_hidden += int(view.cause == "static")
    assert n_seen >= 5 and n_hidden >= 5, (n_seen, n_hidden)
    assert agree == n_seen + n_hidden


def test_contact_over_a_low_box_is_seen_beyond_the_first_boundary(camera):
    rays, grid = make_rays(camera), RayGrid.build(camera)
    box = _box(x=1.2, y=0.0, hx=0.1, hy=0.4, z1=0.25)
    scene = _scene([box], (_Legs("p1", (_leg(3.0, 0.0),)),))
    view = mover_contact_view(scene, camera, np.zeros(3), 0.0, 0)
    # the sight line to (2.93, 0, 0) passes x = 1.3 m at z = h (1 - 1.3 / 2.93) > 0.5 m: over the box
    assert view.cause == "seen" and view.n_seen == view.n_samples
    all_ = true_boundary_radius(floor_seen(rays, scene, np.zeros(3), 0.0), grid)
    k0 = int(np.argmin(np.abs(grid.angle_rad)))
    r_box = np.hypot(*(camera.project(np.array([[1.1, 0.0]]))[0] - [camera.cx, camera.cy]))
    assert abs(all_[k0] - r_box) <= 1.5  # the first boundary straight ahead is the box's near face


def test_contacts_outside_the_annulus_and_behind_another_mover(camera):
    far = camera.floor_ring_m()[1] + 0.3
    scene = _scene([], (_Legs("p1", (_leg(far, 0.0),)),))
    assert mover_contact_view(scene, camera, np.zeros(3), 0.0, 0).cause == "annulus"
    body = Cylinder(x=1.0, y=0.0, radius=0.2, z0=0.0, z1=1.7, colour_bgr=GREY)
    scene = _scene([], (_Legs("p1", (_leg(2.5, 0.0),)), _Legs("p2", (body,))))
    assert mover_contact_view(scene, camera, np.zeros(3), 0.0, 0).cause == "mover"
    assert mover_contact_view(scene, camera, np.zeros(3), 0.0, 1).cause == "seen"
    # the robot turned by 90 degrees sees the same world from its own frame: still hidden
    assert mover_contact_view(scene, camera, np.array([0.0, 0.0, np.pi / 2]), 0.0, 0).cause == "mover"
