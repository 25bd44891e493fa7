"""Drawing kernels of the renderer: cylinders, boxes, walls and contact shadows.

Each kernel intersects the rays of one image block analytically, keeps the nearest hit in the
depth buffer (distance along the unit ray [m]) and writes the shaded colour into the colour
buffer of the supersampled grid. :func:`probdet.sim.render.render_frame` is their only caller.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from probdet.sim.rays import RayTable, image_bbox
from probdet.sim.scene import Box, Cylinder, Scene
from probdet.sim.texture import FloorTexture

__all__ = ["draw_cylinder", "draw_box", "draw_walls", "draw_shadow", "bake_contact_shadows", "SHADOW_STRENGTH"]


def _shade(albedo: np.ndarray, factor: np.ndarray) -> np.ndarray:
    return np.clip(albedo * factor[:, None] + 0.5, 0, 255).astype(np.uint8)


def draw_cylinder(
    rays: RayTable,
    cyl: Cylinder,
    c_rel: tuple[float, float],
    light_rel: np.ndarray,
    light: tuple[float, float],
    depth: np.ndarray,
    colour: np.ndarray,
) -> None:
    """Draw a vertical cylinder (side and, when below the focus, top cap) into the block of its
    image bounding box; ``c_rel`` is its axis in the robot frame relative to the mirror axis [m],
    ``light_rel`` the unit light direction in the robot frame, ``light`` (ambient, diffuse)
    relative to the floor's lighting."""
    box = image_bbox(rays, c_rel, cyl.radius, cyl.z0, cyl.z1)
    if box is None:
        return
    j0, j1, i0, i1 = box
    dx, dy, dz = (a[j0:j1, i0:i1] for a in (rays.dx, rays.dy, rays.dz))
    A = rays.axy2[j0:j1, i0:i1]
    cx, cy = c_rel
    h = rays.h
    r = cyl.radius
    B = dx * cx + dy * cy
    C = cx * cx + cy * cy - r * r
    with np.errstate(invalid="ignore", divide="ignore"):
        t = (B - np.sqrt(B * B - A * C)) / A
        z = h + t * dz
        side = (z >= cyl.z0) & (z <= cyl.z1) & (t > 0)
        t_hit = np.where(side, t, np.inf)
        if cyl.z1 < h:  # the top cap is seen from above
            tc = (cyl.z1 - h) / dz
            qx = tc * dx - cx
            qy = tc * dy - cy
            cap = (qx * qx + qy * qy <= r * r) & (tc > 0)
            t_hit = np.where(cap, tc, t_hit)
        else:
            cap = None
    dblk = depth[j0:j1, i0:i1]
    closer = t_hit < dblk
    if not closer.any():
        return
    dblk[closer] = t_hit[closer]
    tt = t_hit[closer]
    nx = (tt * dx[closer] - cx) / r
    ny = (tt * dy[closer] - cy) / r
    ambient, diffuse = light
    factor = ambient + diffuse * np.maximum(nx * light_rel[0] + ny * light_rel[1], 0.0)
    if cap is not None:
        on_cap = cap[closer]
        factor = np.where(on_cap, ambient + diffuse * max(light_rel[2], 0.0), factor)
    albedo = np.broadcast_to(np.asarray(cyl.colour_bgr, dtype=np.float32), (len(tt), 3))
    if cyl.lower_bgr is not None:
        zz = h + tt * dz[closer]
        albedo = np.where((zz < cyl.z_split)[:, None], np.asarray(cyl.lower_bgr, dtype=np.float32), albedo)
        if cyl.lower_floor_lit:  # the band is lit as the floor beside it (factor 1)
            factor = np.where(zz < cyl.z_split, 1.0, factor)
    colour[j0:j1, i0:i1][closer] = _shade(albedo, factor.astype(np.float32))


def draw_box(
    rays: RayTable,
    bx: Box,
    c_rel: tuple[float, float],
    yaw_rel: float,
    light_rel: np.ndarray,
    light: tuple[float, float],
    depth: np.ndarray,
    colour: np.ndarray,
) -> None:
    """Draw a yaw-rotated box (slab intersection) into the block of its image bounding box;
    ``yaw_rel`` is its yaw in the robot frame [rad]; other arguments as :func:`draw_cylinder`."""
    box = image_bbox(rays, c_rel, bx.radius, bx.z0, bx.z1)
    if box is None:
        return
    j0, j1, i0, i1 = box
    dx, dy, dz = (a[j0:j1, i0:i1] for a in (rays.dx, rays.dy, rays.dz))
    h = rays.h
    cyw, syw = math.cos(yaw_rel), math.sin(yaw_rel)
    cx, cy = c_rel
    obx = -(cyw * cx + syw * cy)  # ray origin (the focus) in the box frame
    oby = -(-syw * cx + cyw * cy)
    dbx = cyw * dx + syw * dy
    dby = -syw * dx + cyw * dy
    with np.errstate(invalid="ignore", divide="ignore"):
        ax = (-bx.half_x - obx) / dbx
        bxx = (bx.half_x - obx) / dbx
        ay = (-bx.half_y - oby) / dby
        by = (bx.half_y - oby) / dby
        az = (bx.z0 - h) / dz
        bz = (bx.z1 - h) / dz
        tminx, tmaxx = np.minimum(ax, bxx), np.maximum(ax, bxx)
        tminy, tmaxy = np.minimum(ay, by), np.maximum(ay, by)
        tminz, tmaxz = np.minimum(az, bz), np.maximum(az, bz)
        tnear = np.maximum(np.maximum(tminx, tminy), tminz)
        tfar = np.minimum(np.minimum(tmaxx, tmaxy), tmaxz)
        hit = (tnear <= tfar) & (tnear > 0)
    dblk = depth[j0:j1, i0:i1]
    closer = hit & (tnear < dblk)
    if not closer.any():
        return
    tn = tnear[closer]
    dblk[closer] = tn
    fx = tminx[closer] >= np.maximum(tminy[closer], tminz[closer])
    fy = ~fx & (tminy[closer] >= tminz[closer])
    # outward normal of the entered face, robot frame
    sx = -np.sign(dbx[closer])
    sy = -np.sign(dby[closer])
    nbx = np.where(fx, sx, 0.0)
    nby = np.where(fy, sy, 0.0)
    nx = cyw * nbx - syw * nby
    ny = syw * nbx + cyw * nby
    nz = np.where(fx | fy, 0.0, 1.0)
    ambient, diffuse = light
    factor = ambient + diffuse * np.maximum(nx * light_rel[0] + ny * light_rel[1] + nz * light_rel[2], 0.0)
    if bx.floor_lit:  # lit as the floor beside it (factor 1)
        factor = np.ones_like(factor)
    albedo = np.broadcast_to(np.asarray(bx.colour_bgr, dtype=np.float32), (len(tn), 3))
    colour[j0:j1, i0:i1][closer] = _shade(albedo, factor.astype(np.float32))


SHADOW_STRENGTH = 0.3  # darkening of the floor at the foot of an object [1]


def _shadow_width_m(prim: Cylinder | Box) -> float:
    size = prim.radius if isinstance(prim, Cylinder) else min(prim.half_x, prim.half_y)
    return 0.5 * size + 0.05


def _footprint_gap(prim: Cylinder | Box, qx: np.ndarray, qy: np.ndarray, yaw: float) -> np.ndarray:
    """Distance [m] from floor points (qx, qy) relative to the footprint centre to the footprint
    (a circle, or a rectangle rotated by ``yaw`` in the same frame); 0 inside (any shape)."""
    if isinstance(prim, Cylinder):
        return np.maximum(np.hypot(qx, qy) - prim.radius, 0.0)
    cy_, sy_ = math.cos(yaw), math.sin(yaw)
    bx_ = np.abs(cy_ * qx + sy_ * qy) - prim.half_x
    by_ = np.abs(-sy_ * qx + cy_ * qy) - prim.half_y
    return np.hypot(np.maximum(bx_, 0.0), np.maximum(by_, 0.0))


def bake_contact_shadows(
    floor: FloorTexture, prims: list[Cylinder | Box], *, strength: float = SHADOW_STRENGTH
) -> FloorTexture:
    """The floor texture with soft contact shadows of static shapes painted in (world frame).

    Static obstacles never move, so their shadows belong to the floor; :func:`render_frame` draws
    only the moving actors' shadows per frame. Shapes not touching the floor cast none. At the
    footprint's edge the floor is darkened by the fraction ``strength`` [1], falling off
    exponentially over about half the shape's size.
    """
    fine = floor.fine.astype(np.float32)
    res = floor.resolution_m
    x0, y0 = floor.origin_m
    h, w = fine.shape[:2]
    for prim in prims:
        if prim.z0 >= 0.05:
            continue
        reach = prim.radius + 3.0 * _shadow_width_m(prim)
        i0, i1 = max(int((prim.x - reach - x0) / res), 0), min(int((prim.x + reach - x0) / res) + 1, w)
        j0, j1 = max(int((prim.y - reach - y0) / res), 0), min(int((prim.y + reach - y0) / res) + 1, h)
        if i0 >= i1 or j0 >= j1:
            continue
        qx = x0 + (np.arange(i0, i1) + 0.5) * res - prim.x
        qy = y0 + (np.arange(j0, j1) + 0.5) * res - prim.y
        gap = _footprint_gap(prim, qx[None, :], qy[:, None], getattr(prim, "yaw", 0.0))
        fine[j0:j1, i0:i1] *= (1.0 - strength * np.exp(-gap / _shadow_width_m(prim)))[..., None]
    fine_u8 = np.clip(fine + 0.5, 0, 255).astype(np.uint8)
    coarse = cv2.GaussianBlur(fine_u8, (0, 0), sigmaX=2.5, borderType=cv2.BORDER_REFLECT)
    return FloorTexture(fine=fine_u8, coarse=coarse, origin_m=floor.origin_m, resolution_m=res)


def draw_shadow(
    rays: RayTable,
    prim: Cylinder | Box,
    c_rel: tuple[float, float],
    yaw_rel: float,
    depth: np.ndarray,
    colour: np.ndarray,
) -> None:
    """Darken the floor around a moving footprint (soft contact shadow / ambient occlusion)."""
    width_m = _shadow_width_m(prim)
    box = image_bbox(rays, c_rel, prim.radius + 3.0 * width_m, 0.0, 0.0)
    if box is None:
        return
    j0, j1, i0, i1 = box
    fr = rays.floor_robot[j0:j1, i0:i1]
    cam = rays.camera
    gap = _footprint_gap(prim, fr[..., 0] - cam.mount_x - c_rel[0], fr[..., 1] - cam.mount_y - c_rel[1], yaw_rel)
    on_floor = depth[j0:j1, i0:i1] >= rays.t_floor[j0:j1, i0:i1]
    sel = on_floor & (gap < 3.0 * width_m)
    if sel.any():
        k = 1.0 - SHADOW_STRENGTH * np.exp(-gap[sel] / width_m)
        blk = colour[j0:j1, i0:i1]
        blk[sel] = (blk[sel].astype(np.float32) * k[:, None] + 0.5).astype(np.uint8)


def _bilinear_texel(img: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Colours (K, 3) float32 of texture ``img`` (h, w, 3) at texel coordinates ``x`` (along) and ``y``
    (up), (K,) each, texel centres at integer + 0.5, interpolated between the four nearest texels
    (the edges clamped). A nearest-texel lookup would alias where a pixel covers about one texel:
    the pattern then crawls across the wall as the robot moves."""
    h, w = img.shape[:2]
    xf = np.clip(x - 0.5, 0.0, w - 1.0)
    yf = np.clip(y - 0.5, 0.0, h - 1.0)
    x0 = np.minimum(xf.astype(np.int64), max(w - 2, 0))  # the last cell's left texel at the far edge
    y0 = np.minimum(yf.astype(np.int64), max(h - 2, 0))
    x1, y1 = np.minimum(x0 + 1, w - 1), np.minimum(y0 + 1, h - 1)
    fx = (xf - x0).astype(np.float32)[:, None]
    fy = (yf - y0).astype(np.float32)[:, None]
    f32 = np.float32
    top = img[y0, x0].astype(f32) * (1 - fx) + img[y0, x1].astype(f32) * fx
    bot = img[y1, x0].astype(f32) * (1 - fx) + img[y1, x1].astype(f32) * fx
    return top * (1 - fy) + bot * fy


def draw_walls(
    rays: RayTable,
    scene: Scene,
    pose: np.ndarray,
    focus_w: np.ndarray,
    mapxy: np.ndarray,
    depth: np.ndarray,
    colour: np.ndarray,
    light_w: np.ndarray,
) -> None:
    """Draw the room's walls (and ceiling) for the samples whose floor hit lies outside the room;
    ``mapxy`` (H2, W2, 2) holds the samples' floor hits in floor-texture cells."""
    room = scene.room
    tex = scene.floor
    res = tex.resolution_m
    ox, oy = tex.origin_m
    lo_x, hi_x = (room.x0 - ox) / res - 0.5, (room.x1 - ox) / res - 0.5
    lo_y, hi_y = (room.y0 - oy) / res - 0.5, (room.y1 - oy) / res - 0.5
    mx, my = mapxy[..., 0], mapxy[..., 1]
    outside = (mx < lo_x) | (mx > hi_x) | (my < lo_y) | (my > hi_y)
    outside &= rays.inside_ss[..., 0].astype(bool)
    idx = np.flatnonzero(outside)
    if idx.size == 0:
        return
    dx, dy, dz = rays.dx.ravel()[idx], rays.dy.ravel()[idx], rays.dz.ravel()[idx]
    c, s = math.cos(pose[2]), math.sin(pose[2])
    wx = c * dx - s * dy
    wy = s * dx + c * dy
    fx, fy = focus_w
    with np.errstate(divide="ignore", invalid="ignore"):
        tx = np.where(wx > 0, (room.x1 - fx) / wx, (room.x0 - fx) / wx)
        ty = np.where(wy > 0, (room.y1 - fy) / wy, (room.y0 - fy) / wy)
    xwall = tx < ty
    t = np.where(xwall, tx, ty)
    # a ray parallel to both walls' normals (wx = wy = 0: straight down) has no wall hit; its
    # pixel is floor, drawn elsewhere, so its wall coordinates only need to be finite here
    t = np.nan_to_num(t, nan=0.0, posinf=0.0, neginf=0.0)
    z = rays.h + t * dz
    wall = np.where(xwall, np.where(wx < 0, 0, 1), np.where(wy < 0, 2, 3))
    along = np.where(xwall, fy + t * wy - room.y0, fx + t * wx - room.x0)
    out = np.empty((idx.size, 3), dtype=np.uint8)
    normals = np.array([[1.0, 0, 0], [-1.0, 0, 0], [0, 1.0, 0], [0, -1.0, 0]])
    floor_factor = scene.light.ambient + scene.light.diffuse * max(light_w[2], 0.0)
    factors = (scene.light.ambient + scene.light.diffuse * np.maximum(normals @ light_w, 0.0)) / floor_factor
    for k in range(4):
        sel = wall == k
        wt = scene.walls[k]
        img = wt.image
        f = factors[k] if wt.floor_lit_m <= 0 else np.where(z[sel] < wt.floor_lit_m, 1.0, factors[k])[:, None]
        out[sel] = np.clip(
            _bilinear_texel(img, along[sel] / wt.resolution_m, z[sel] / wt.resolution_m) * f + 0.5, 0, 255
        ).astype(np.uint8)
    ceiling = z > room.wall_height_m
    if ceiling.any():
        out[ceiling] = np.asarray(scene.ceiling_bgr, dtype=np.uint8)
        with np.errstate(divide="ignore"):
            t = np.where(ceiling, (room.wall_height_m - rays.h) / dz, t)
    depth.ravel()[idx] = t
    colour.reshape(-1, 3)[idx] = out
