"""Ray-cast renderer of omnidirectional frames through the hyperbolic mirror.

Every image sample inside the usable annulus is back-projected through the mirror to a ray from
the mirror focus. The unified model (:meth:`HyperbolicMirror.unified`) gives that ray exactly: a
pixel (u, v) lifts to the unit-sphere point ``s = (lam m_x, lam m_y, lam - xi)`` with
``m = ((u - cx), (v - cy)) / gamma`` and ``lam = (xi + sqrt(1 + (1 - xi^2) |m|^2)) / (1 + |m|^2)``;
the unified frame is (X, Y, c - Z) of the mirror, so in the robot frame (z up) the ray leaves the
focus, at height ``h = c - Z`` above the floor, along ``(s_x, s_y, -s_z)``.

The rays are computed once per camera (:func:`make_rays`) on a grid ``supersample`` times finer
than the image. Per frame (:func:`render_frame`) the floor is a texture lookup of the fixed floor
hit points moved by the robot's pose (one affine ``cv2.transform`` and ``cv2.remap`` per mip level),
walls are intersected for the rays whose floor hit lies outside the room, and every cylinder and
box is intersected analytically inside its own image bounding box; the nearest hit wins. Samples
are averaged to pixels (``supersample`` x ``supersample``), scaled by the exposure gain, and get
Gaussian pixel noise; outside the annulus the image is black.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from probdet.camera import HyperbolicMirror
from probdet.errors import InputError
from probdet.sim.scene import Box, Cylinder, Scene

__all__ = ["RayTable", "make_rays", "render_frame", "image_bbox"]

_FAR_M = 60.0  # floor points beyond this [m] are clamped (they are behind the walls)


@dataclass(frozen=True, slots=True, eq=False)
class RayTable:
    """Per-camera rays on the supersampled grid (H2 = supersample H, W2 = supersample W).

    Sample (row j, column i) sits at pixel ``((i + 0.5) / s - 0.5, (j + 0.5) / s - 0.5)``.

    Attributes
    ----------
    dx, dy, dz : ndarray, shape (H2, W2), float32
        Unit ray direction in the robot frame (z up), from the mirror focus.
    axy2 : ndarray, shape (H2, W2), float32
        ``dx^2 + dy^2``.
    t_floor : ndarray, shape (H2, W2), float32
        Distance along the ray to the floor [m]; inf where the ray does not go down.
    floor_robot : ndarray, shape (H2, W2, 2), float32
        Floor hit (X, Y) in the robot frame [m], clamped to ``_FAR_M``.
    fine_w, coarse_w : ndarray, shape (H2, W2), float32
        Blend weights of the fine and coarse floor textures (sum 1).
    inside_ss : ndarray, shape (H2, W2, 1), uint8
        1 for samples inside the usable annulus.
    inside : ndarray, shape (H, W, 1), float32
        Vignetting gain (1 at the centre, ``1 - vignetting`` at ``r_max_px``) for pixels with at
        least one sample inside the annulus, 0 elsewhere.
    """

    camera: HyperbolicMirror
    width: int
    height: int
    supersample: int
    dx: np.ndarray
    dy: np.ndarray
    dz: np.ndarray
    axy2: np.ndarray
    t_floor: np.ndarray
    floor_robot: np.ndarray
    fine_w: np.ndarray
    coarse_w: np.ndarray
    inside_ss: np.ndarray
    inside: np.ndarray

    @property
    def h(self) -> float:
        """Height of the mirror focus above the floor [m]."""
        return self.camera.h


def lift_to_sphere(pixels_uv: np.ndarray, camera: HyperbolicMirror) -> np.ndarray:
    """Unit rays (N, 3) in the robot frame (z up) from the mirror focus, for pixels (N, 2) [px].

    Exact inverse of the unified model, so :meth:`HyperbolicMirror.project` of any point on the
    ray returns the pixel.

    Examples
    --------
    >>> from probdet.camera import HyperbolicMirror
    >>> cam = HyperbolicMirror(b=0.0234, c=0.0365, f=320.0, Z=-1.0, cx=160.0, cy=120.0,
    ...                        r_min_px=20.0, r_max_px=115.0)
    >>> d = lift_to_sphere(np.array([[200.0, 120.0]]), cam)[0]
    >>> p = np.array([0.0, 0.0, cam.h]) + (cam.h / -d[2]) * d       # floor hit, robot frame
    >>> np.allclose(cam.project(p[None, :2]), [[200.0, 120.0]], atol=1e-9)
    True
    """
    uc = camera.unified()
    uv = np.asarray(pixels_uv, dtype=float)
    mx = (uv[:, 0] - uc.cx) / uc.gamma
    my = (uv[:, 1] - uc.cy) / uc.gamma
    r2 = mx * mx + my * my
    lam = (uc.xi + np.sqrt(1.0 + (1.0 - uc.xi * uc.xi) * r2)) / (1.0 + r2)
    return np.stack([lam * mx, lam * my, -(lam - uc.xi)], axis=1)


def make_rays(camera: HyperbolicMirror, *, width: int | None = None, height: int | None = None,
              supersample: int = 2, vignetting: float = 0.12) -> RayTable:
    """Precompute the rays of ``camera`` for images of ``width`` x ``height`` px.

    ``width`` and ``height`` default to the camera's; ``supersample`` samples per pixel and axis;
    ``vignetting`` is the relative brightness loss at the annulus rim (quadratic in radius).
    """
    W = width if width is not None else camera.width
    H = height if height is not None else camera.height
    if W is None or H is None:
        raise InputError("the camera has no width/height; pass them", where="field 'width'")
    if not (isinstance(supersample, int) and supersample >= 1):
        raise InputError(f"must be an integer >= 1, got {supersample!r}", where="field 'supersample'")
    s = supersample
    H2, W2 = H * s, W * s
    u = (np.arange(W2) + 0.5) / s - 0.5
    v = (np.arange(H2) + 0.5) / s - 0.5
    uu, vv = np.meshgrid(u, v)
    d = lift_to_sphere(np.stack([uu.ravel(), vv.ravel()], axis=1), camera).reshape(H2, W2, 3)
    h = camera.h
    with np.errstate(divide="ignore"):
        t_floor = np.where(d[..., 2] < 0.0, h / -d[..., 2], np.inf)
    fx = np.where(np.isfinite(t_floor), t_floor * d[..., 0], _FAR_M * d[..., 0])
    fy = np.where(np.isfinite(t_floor), t_floor * d[..., 1], _FAR_M * d[..., 1])
    rng_m = np.hypot(fx, fy)
    k = np.where(rng_m > _FAR_M, _FAR_M / np.maximum(rng_m, 1e-12), 1.0)
    floor_robot = np.stack([fx * k + camera.mount_x, fy * k + camera.mount_y], axis=-1)
    # floor footprint of one sample -> blend toward the blurred texture where it is coarse
    radial, tangential = camera.metres_per_pixel(np.minimum(rng_m, _FAR_M))
    foot_m = np.sqrt(radial * tangential) / s
    res = 0.01
    coarse_w = np.clip((foot_m - res) / (2.5 * res), 0.0, 1.0)
    r_px = np.hypot(uu - camera.cx, vv - camera.cy)
    inside_ss = (r_px >= camera.r_min_px) & (r_px <= camera.r_max_px)
    cover = inside_ss.reshape(H, s, W, s).mean(axis=(1, 3))
    pu, pv = np.meshgrid(np.arange(W), np.arange(H))
    vig = 1.0 - vignetting * (np.hypot(pu - camera.cx, pv - camera.cy) / camera.r_max_px) ** 2
    f32 = np.float32
    return RayTable(
        camera=camera, width=W, height=H, supersample=s,
        dx=np.ascontiguousarray(d[..., 0], dtype=f32), dy=np.ascontiguousarray(d[..., 1], dtype=f32),
        dz=np.ascontiguousarray(d[..., 2], dtype=f32),
        axy2=np.ascontiguousarray(d[..., 0] ** 2 + d[..., 1] ** 2, dtype=f32),
        t_floor=t_floor.astype(f32), floor_robot=np.ascontiguousarray(floor_robot, dtype=f32),
        fine_w=(1.0 - coarse_w).astype(f32), coarse_w=coarse_w.astype(f32),
        inside_ss=inside_ss.astype(np.uint8)[..., None], inside=((cover > 0) * vig).astype(f32)[..., None])


def _image_radius(camera: HyperbolicMirror, rho_m: float, z_m: float) -> float:
    """Image radius [px] of a point at horizontal distance ``rho_m`` from the axis, height ``z_m``."""
    uc = camera.unified()
    down = camera.h - z_m
    n = math.hypot(rho_m, down)
    den = down / n + uc.xi if n > 0 else 1.0
    return uc.gamma * (rho_m / n) / den if den > 1e-9 else math.inf


def image_bbox(rays: RayTable, c_rel: tuple[float, float], radius_m: float, z0: float,
               z1: float) -> tuple[int, int, int, int] | None:
    """Supersampled-grid bounding box (j0, j1, i0, i1) of a vertical solid, or None when unseen.

    The solid lies within ``radius_m`` of ``c_rel`` (robot frame relative to the mirror axis [m])
    and between heights ``z0`` and ``z1`` [m]; its image lies inside the annular sector spanned
    by its azimuths and by the image radii of its nearest-lowest and farthest-highest points.
    """
    cam = rays.camera
    D = math.hypot(*c_rel)
    rho_lo = max(D - radius_m, 0.0)
    r_lo = max(_image_radius(cam, rho_lo, z0), cam.r_min_px) - 1.0
    r_hi = min(_image_radius(cam, D + radius_m, min(z1, cam.h - 1e-6)), cam.r_max_px) + 1.0
    if r_lo > r_hi:
        return None
    if D <= radius_m * 1.0001:
        phis = np.linspace(-math.pi, math.pi, 9)
    else:
        phi_c = math.atan2(c_rel[1], c_rel[0])
        half = math.asin(radius_m / D)
        ends = np.array([phi_c - half, phi_c + half])
        axes = np.arange(-4, 5) * (math.pi / 2)
        axes = axes[(axes > ends[0]) & (axes < ends[1])]
        phis = np.concatenate([ends, axes])
    rr = np.array([r_lo, r_hi])[:, None]
    us = cam.cx + rr * np.cos(phis)[None, :]
    vs = cam.cy + rr * np.sin(phis)[None, :]
    s = rays.supersample
    i0 = max(int(math.floor((us.min() + 0.5) * s - 0.5)) - 1, 0)
    i1 = min(int(math.ceil((us.max() + 0.5) * s - 0.5)) + 2, rays.width * s)
    j0 = max(int(math.floor((vs.min() + 0.5) * s - 0.5)) - 1, 0)
    j1 = min(int(math.ceil((vs.max() + 0.5) * s - 0.5)) + 2, rays.height * s)
    if i0 >= i1 or j0 >= j1:
        return None
    return j0, j1, i0, i1


def _shade(albedo: np.ndarray, factor: np.ndarray) -> np.ndarray:
    return np.clip(albedo * factor[:, None] + 0.5, 0, 255).astype(np.uint8)


def _draw_cylinder(rays: RayTable, cyl: Cylinder, c_rel: tuple[float, float], light_rel: np.ndarray,
                   light: tuple[float, float], depth: np.ndarray, colour: np.ndarray) -> None:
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
    colour[j0:j1, i0:i1][closer] = _shade(albedo, factor.astype(np.float32))


def _draw_box(rays: RayTable, bx: Box, c_rel: tuple[float, float], yaw_rel: float,
              light_rel: np.ndarray, light: tuple[float, float], depth: np.ndarray,
              colour: np.ndarray) -> None:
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
    albedo = np.broadcast_to(np.asarray(bx.colour_bgr, dtype=np.float32), (len(tn), 3))
    colour[j0:j1, i0:i1][closer] = _shade(albedo, factor.astype(np.float32))


def _draw_shadow(rays: RayTable, prim: Cylinder | Box, c_rel: tuple[float, float], yaw_rel: float,
                 depth: np.ndarray, colour: np.ndarray, *, strength: float = 0.3) -> None:
    """Darken the floor around a footprint (soft contact shadow / ambient occlusion)."""
    size = prim.radius if isinstance(prim, Cylinder) else min(prim.half_x, prim.half_y)
    width_m = 0.5 * size + 0.05
    box = image_bbox(rays, c_rel, prim.radius + 3.0 * width_m, 0.0, 0.0)
    if box is None:
        return
    j0, j1, i0, i1 = box
    fr = rays.floor_robot[j0:j1, i0:i1]
    cam = rays.camera
    qx = fr[..., 0] - cam.mount_x - c_rel[0]
    qy = fr[..., 1] - cam.mount_y - c_rel[1]
    if isinstance(prim, Cylinder):
        gap = np.hypot(qx, qy) - prim.radius
    else:  # distance to the rectangle, in the box frame
        cy_, sy_ = math.cos(yaw_rel), math.sin(yaw_rel)
        bx_ = np.abs(cy_ * qx + sy_ * qy) - prim.half_x
        by_ = np.abs(-sy_ * qx + cy_ * qy) - prim.half_y
        gap = np.hypot(np.maximum(bx_, 0.0), np.maximum(by_, 0.0))
    on_floor = depth[j0:j1, i0:i1] >= rays.t_floor[j0:j1, i0:i1]
    sel = on_floor & (gap < 3.0 * width_m)
    if sel.any():
        k = 1.0 - strength * np.exp(-np.maximum(gap[sel], 0.0) / width_m)
        blk = colour[j0:j1, i0:i1]
        blk[sel] = (blk[sel].astype(np.float32) * k[:, None] + 0.5).astype(np.uint8)


def _draw_walls(rays: RayTable, scene: Scene, pose: np.ndarray, focus_w: np.ndarray, mapxy: np.ndarray,
                depth: np.ndarray, colour: np.ndarray, light_w: np.ndarray) -> None:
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
        col = np.clip((along[sel] / wt.resolution_m).astype(np.int64), 0, img.shape[1] - 1)
        row = np.clip((z[sel] / wt.resolution_m).astype(np.int64), 0, img.shape[0] - 1)
        out[sel] = np.clip(img[row, col].astype(np.float32) * factors[k] + 0.5, 0, 255).astype(np.uint8)
    ceiling = z > room.wall_height_m
    if ceiling.any():
        out[ceiling] = np.asarray(scene.ceiling_bgr, dtype=np.uint8)
        with np.errstate(divide="ignore"):
            t = np.where(ceiling, (room.wall_height_m - rays.h) / dz, t)
    depth.ravel()[idx] = t
    colour.reshape(-1, 3)[idx] = out


def render_frame(rays: RayTable, scene: Scene, pose_world: np.ndarray, t_s: float, *,
                 gain_bgr: np.ndarray, noise_sigma: float, rng: np.random.Generator,
                 blur_px: float = 0.5, shadows: bool = True) -> np.ndarray:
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
        Draw soft contact shadows around everything standing on the floor.

    Returns
    -------
    ndarray, shape (H, W, 3), uint8
        BGR image; exactly 0 outside the usable annulus.
    """
    pose = np.asarray(pose_world, dtype=float)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    cam = rays.camera
    focus_w = pose[:2] + np.array([c * cam.mount_x - s * cam.mount_y, s * cam.mount_x + c * cam.mount_y])
    tex = scene.floor
    res = tex.resolution_m
    M = np.array([[c / res, -s / res, (pose[0] - tex.origin_m[0]) / res - 0.5],
                  [s / res, c / res, (pose[1] - tex.origin_m[1]) / res - 0.5]], dtype=np.float64)
    mapxy = cv2.transform(rays.floor_robot, M)
    fine = cv2.remap(tex.fine, mapxy, None, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    coarse = cv2.remap(tex.coarse, mapxy, None, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    colour = cv2.blendLinear(fine, coarse, rays.fine_w, rays.coarse_w)
    depth = rays.t_floor.copy()
    light_w = scene.light.unit()
    _draw_walls(rays, scene, pose, focus_w, mapxy, depth, colour, light_w)
    floor_factor = scene.light.ambient + scene.light.diffuse * max(light_w[2], 0.0)
    light = (scene.light.ambient / floor_factor, scene.light.diffuse / floor_factor)
    light_rel = np.array([c * light_w[0] + s * light_w[1], -s * light_w[0] + c * light_w[1], light_w[2]])
    prims = scene.primitives(t_s)
    rel = []
    for prim in prims:
        px, py = prim.x - focus_w[0], prim.y - focus_w[1]
        rel.append((c * px + s * py, -s * px + c * py))
        if shadows and prim.z0 < 0.05:
            yaw_rel = prim.yaw - pose[2] if isinstance(prim, Box) else 0.0
            _draw_shadow(rays, prim, rel[-1], yaw_rel, depth, colour)
    for prim, c_rel in zip(prims, rel, strict=True):
        if isinstance(prim, Cylinder):
            _draw_cylinder(rays, prim, c_rel, light_rel, light, depth, colour)
        else:
            _draw_box(rays, prim, c_rel, prim.yaw - pose[2], light_rel, light, depth, colour)
    colour *= rays.inside_ss
    small = cv2.resize(colour, (rays.width, rays.height), interpolation=cv2.INTER_AREA)
    if blur_px > 0:
        small = cv2.GaussianBlur(small, (0, 0), blur_px)
    img = small.astype(np.float32) * np.asarray(gain_bgr, dtype=np.float32)
    if noise_sigma > 0:
        img += np.float32(noise_sigma) * rng.standard_normal(img.shape, dtype=np.float32)
    img *= rays.inside
    return np.clip(img + 0.5, 0, 255).astype(np.uint8)
