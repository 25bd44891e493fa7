"""The true floor boundary per ray lies where the renderer's geometry puts the foot of a solid or wall."""

from __future__ import annotations

import numpy as np

from probdet.floor import RayGrid
from probdet.sim.render import make_rays
from probdet.sim.scene import Box, Light, Room, Scene, StaticObstacle
from probdet.sim.texture import FloorSpec, WallTexture, make_floor_texture
from probdet.sim.truth_boundary import floor_seen, true_boundary_radius


def test_true_boundary_at_a_box_face_and_a_wall_foot(camera):
    room = Room(-5.0, 5.0, -5.0, 3.0)
    tex = make_floor_texture(FloorSpec(), (-5.05, 5.05, -5.05, 3.05), np.random.default_rng(0))
    wall = WallTexture(np.full((125, 200, 3), 90, np.uint8), 0.02)
    box = Box(x=1.5, y=0.0, yaw=0.0, half_x=0.2, half_y=0.6, z0=0.0, z1=0.8, colour_bgr=(40.0, 60.0, 160.0))
    scene = Scene(
        room=room,
        floor=tex,
        walls=(wall,) * 4,
        light=Light(),
        ceiling_bgr=(200.0, 200.0, 200.0),
        obstacles=(StaticObstacle("o1", "box", 1.5, 0.0, box.radius, (box,)),),
        actors=(),
    )
    rays = make_rays(camera)
    grid = RayGrid.build(camera)
    seen = floor_seen(rays, scene, np.zeros(3), 0.0)
    assert seen.min() >= 0.0 and seen.max() <= 1.0
    truth = true_boundary_radius(seen, grid)
    mount = np.array([camera.mount_x, camera.mount_y])

    def radius(xy):
        uv = camera.project(np.asarray([xy], dtype=float))[0]
        return float(np.hypot(uv[0] - camera.cx, uv[1] - camera.cy))

    k0 = int(np.argmin(np.abs(grid.angle_rad)))  # straight ahead: the box's near face at x = 1.3 m
    assert abs(truth[k0] - radius(np.array([1.3, 0.0]))) <= 1.5
    k90 = int(np.argmin(np.abs(grid.angle_rad - np.pi / 2)))  # left: the wall foot at y = 3 m
    foot = mount + [0.0, 3.0 - camera.mount_y]
    assert abs(truth[k90] - radius(foot)) <= 1.5
    assert np.isnan(truth).sum() < grid.angle_rad.size  # most rays meet a wall inside the annulus
