"""The true floor boundary of a simulated frame: where, along each ray, the floor stops being seen.

Used only by the experiments' metrics (boundary placement of the paper and simple methods,
experiments/paper_boundary.py); nothing here is written into a sequence directory, so no detector
can read it. The geometry is the renderer's (:func:`probdet.sim.render.render_frame`): the depth
buffer starts at the floor and walls and solids overwrite it where they are nearer.
"""

from __future__ import annotations

import math

import numpy as np

from probdet.floor import RayGrid
from probdet.sim.rays import RayTable
from probdet.sim.render import floor_lookup
from probdet.sim.scene import Cylinder, Scene
from probdet.sim.shapes import draw_box, draw_cylinder, draw_walls

__all__ = ["floor_seen", "true_boundary_radius"]


def floor_seen(rays: RayTable, scene: Scene, pose_world: np.ndarray, t_s: float) -> np.ndarray:
    """Fraction (H, W) float32 of each pixel's samples inside the usable annulus that see the floor;
    1 for pixels wholly outside it (so that the annulus' edges are no boundary).

    ``pose_world`` (3,) is the robot's true pose, ``t_s`` [s] the time at which actors are placed.
    """
    pose, focus_w, mapxy = floor_lookup(rays, scene, pose_world)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    depth = rays.t_floor.copy()
    colour = np.zeros(depth.shape + (3,), dtype=np.uint8)  # not used: only depth matters
    light_w = scene.light.unit()
    draw_walls(rays, scene, pose, focus_w, mapxy, depth, colour, light_w)
    light_rel = np.array([c * light_w[0] + s * light_w[1], -s * light_w[0] + c * light_w[1], light_w[2]])
    for prim in scene.primitives(t_s):
        px, py = prim.x - focus_w[0], prim.y - focus_w[1]
        c_rel = (c * px + s * py, -s * px + c * py)
        if isinstance(prim, Cylinder):
            draw_cylinder(rays, prim, c_rel, light_rel, (1.0, 0.0), depth, colour)
        else:
            draw_box(rays, prim, c_rel, prim.yaw - pose[2], light_rel, (1.0, 0.0), depth, colour)
    inside = rays.inside_ss[..., 0].astype(np.float32)
    floor = (depth >= rays.t_floor).astype(np.float32) * inside
    k = rays.supersample
    n_in = inside.reshape(rays.height, k, rays.width, k).sum(axis=(1, 3))
    n_floor = floor.reshape(rays.height, k, rays.width, k).sum(axis=(1, 3))
    return np.where(n_in > 0, n_floor / np.maximum(n_in, 1.0), 1.0).astype(np.float32)


def true_boundary_radius(seen: np.ndarray, grid: RayGrid) -> np.ndarray:
    """Image radius (R,) [px] of the first sample along each ray of ``grid`` where less than half
    of the pixel sees the floor (the true floor boundary); NaN where the floor reaches the rim."""
    along = grid.sample(seen.astype(np.float32))  # (R, S), bilinear
    off = along < 0.5
    first = np.argmax(off, axis=1)
    hit = off[np.arange(off.shape[0]), first]
    return np.where(hit, grid.radius_px[first], np.nan)
