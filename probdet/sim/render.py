"""Ray-cast renderer of omnidirectional frames through the hyperbolic mirror.

The rays of every image sample are computed once per camera (:func:`~probdet.sim.rays.make_rays`,
exact through the unified model) on a grid ``supersample`` times finer than the image. Per frame
(:func:`render_frame`) the floor is a texture lookup of the fixed floor hit points moved by the
robot's pose (one affine ``cv2.transform`` and one ``cv2.remap`` per mip level, blended by the
floor footprint of each sample), walls are intersected for the rays whose floor hit lies outside
the room, and every cylinder and box is intersected analytically inside its own image bounding
box (:mod:`probdet.sim.shapes`); the nearest hit wins. Moving shapes cast shadows on the floor
(:mod:`probdet.sim.cast_shadows`) and a glossy floor reflects the lamps (:mod:`probdet.sim.gloss`)
when the scene has them. Samples are averaged to pixels, blurred slightly, scaled by the exposure
gain and vignetting, and get Gaussian pixel noise; outside the usable annulus the image is black.
With an exposure the frame is the mean of the scene at several instants (motion blur).
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from probdet.sim.cast_shadows import draw_cast_shadows, shadow_darkening
from probdet.sim.gloss import add_highlights, floor_view
from probdet.sim.rays import RayTable, image_bbox, lift_to_sphere, make_rays
from probdet.sim.scene import Box, Cylinder, Scene
from probdet.sim.shapes import bake_contact_shadows, draw_box, draw_cylinder, draw_shadow, draw_walls

__all__ = [
    "RayTable",
    "make_rays",
    "render_frame",
    "floor_lookup",
    "image_bbox",
    "lift_to_sphere",
    "bake_contact_shadows",
]


def floor_lookup(rays: RayTable, scene: Scene, pose_world: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Where the robot at ``pose_world`` sees the floor texture: the first stage of every render.

    Returns the pose (3,) as floats, the mirror focus in the world frame ``focus_w`` (2,) [m], and
    ``mapxy`` (H*k, W*k, 2) float32: each supersample's floor point in texel coordinates of
    ``scene.floor`` (for :func:`cv2.remap`).
    """
    pose = np.asarray(pose_world, dtype=float)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    cam = rays.camera
    focus_w = cam.mount_world(pose)
    tex = scene.floor
    res = tex.resolution_m
    M = np.array(
        [
            [c / res, -s / res, (pose[0] - tex.origin_m[0]) / res - 0.5],
            [s / res, c / res, (pose[1] - tex.origin_m[1]) / res - 0.5],
        ],
        dtype=np.float64,
    )
    return pose, focus_w, cv2.transform(rays.floor_robot, M)


def render_frame(
    rays: RayTable,
    scene: Scene,
    pose_world: np.ndarray,
    t_s: float,
    *,
    gain_bgr: np.ndarray,
    noise_sigma: float,
    rng: np.random.Generator,
    blur_px: float = 0.5,
    shadows: bool = True,
    exposure: tuple[np.ndarray, np.ndarray] | None = None,
) -> np.ndarray:
    """Render one frame seen by the robot at ``pose_world`` at time ``t_s``.

    Parameters
    ----------
    rays : RayTable
        From :func:`make_rays` for the robot's camera.
    scene : Scene
        The world; actors are drawn at ``t_s`` [s].
    pose_world : ndarray, shape (3,)
        True robot pose (x [m], y [m], theta [rad]) in the world frame.
    gain_bgr : ndarray, shape (3,)
        Exposure gain per channel (global illumination) [1].
    noise_sigma : float
        1-sigma Gaussian pixel noise [grey levels].
    rng : numpy.random.Generator
        Source of the pixel noise.
    blur_px : float
        1-sigma Gaussian lens blur [px] applied before the noise (0: none).
    shadows : bool
        Draw soft contact shadows around the actors' feet and wheels (static obstacles' shadows
        are part of the floor texture: :func:`bake_contact_shadows`), and the actors' cast shadows
        when the scene has them.
    exposure : (ndarray (K, 3), ndarray (K,)) or None
        Motion blur: the robot's poses and the times spread over the exposure; the frame is the
        mean of the scene seen at each (``pose_world`` and ``t_s`` are then not used).

    Returns
    -------
    ndarray, shape (H, W, 3), uint8
        BGR image; exactly 0 outside the usable annulus.
    """
    if exposure is None:
        small = _radiance(rays, scene, pose_world, t_s, blur_px=blur_px, shadows=shadows)
    else:
        poses, times = exposure
        small = _radiance(rays, scene, poses[0], float(times[0]), blur_px=blur_px, shadows=shadows)
        for pose_k, t_k in zip(poses[1:], times[1:], strict=True):
            small += _radiance(rays, scene, pose_k, float(t_k), blur_px=blur_px, shadows=shadows)
        small *= np.float32(1.0 / len(times))
    img = small * np.asarray(gain_bgr, dtype=np.float32)
    if noise_sigma > 0:
        img += np.float32(noise_sigma) * rng.standard_normal(img.shape, dtype=np.float32)
    img *= rays.inside
    return np.clip(img + 0.5, 0, 255).astype(np.uint8)


def _radiance(
    rays: RayTable, scene: Scene, pose_world: np.ndarray, t_s: float, *, blur_px: float, shadows: bool
) -> np.ndarray:
    """The scene at one instant, (H, W, 3) float32 at pixel resolution, before gain and noise."""
    pose, focus_w, mapxy = floor_lookup(rays, scene, pose_world)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    tex = scene.floor
    fine = cv2.remap(tex.fine, mapxy, None, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    coarse = cv2.remap(tex.coarse, mapxy, None, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    colour = cv2.blendLinear(fine, coarse, rays.fine_w, rays.coarse_w)
    depth = rays.t_floor.copy()
    light_w = scene.light.unit()
    draw_walls(rays, scene, pose, focus_w, mapxy, depth, colour, light_w)
    floor_factor = scene.light.ambient + scene.light.diffuse * max(light_w[2], 0.0)
    light = (scene.light.ambient / floor_factor, scene.light.diffuse / floor_factor)
    light_rel = np.array([c * light_w[0] + s * light_w[1], -s * light_w[0] + c * light_w[1], light_w[2]])
    static = [p for o in scene.obstacles for p in o.primitives]
    prims = static + [p for a in scene.actors for p in a.primitives(t_s)]
    rel = []
    for n, prim in enumerate(prims):
        px, py = prim.x - focus_w[0], prim.y - focus_w[1]
        rel.append((c * px + s * py, -s * px + c * py))
        if shadows and n >= len(static) and prim.z0 < 0.05:
            yaw_rel = prim.yaw - pose[2] if isinstance(prim, Box) else 0.0
            draw_shadow(rays, prim, rel[-1], yaw_rel, depth, colour)
    if shadows and scene.cast_shadow_strength > 0.0:
        dark = shadow_darkening(scene.light, scene.cast_shadow_strength)
        draw_cast_shadows(rays, prims[len(static) :], rel[len(static) :], light_rel, dark, depth, colour)
    for prim, c_rel in zip(prims, rel, strict=True):
        if isinstance(prim, Cylinder):
            draw_cylinder(rays, prim, c_rel, light_rel, light, depth, colour)
        else:
            draw_box(rays, prim, c_rel, prim.yaw - pose[2], light_rel, light, depth, colour)
    colour *= rays.inside_ss
    size = (rays.width, rays.height)
    small = cv2.resize(colour, size, interpolation=cv2.INTER_AREA)
    if scene.gloss is None:  # blurred as 8-bit, as the scenes without gloss always were
        if blur_px > 0:
            small = cv2.GaussianBlur(small, (0, 0), blur_px)
        return small.astype(np.float32)
    lit = small.astype(np.float32)
    on_floor = (depth >= rays.t_floor).astype(np.float32) * rays.inside_ss[..., 0]
    xy, share = floor_view(rays.floor_robot, on_floor, size)
    cam = rays.camera
    add_highlights(lit, xy, share, scene.gloss, pose, (cam.mount_x, cam.mount_y, rays.h))
    return cv2.GaussianBlur(lit, (0, 0), blur_px) if blur_px > 0 else lit
