"""Per-camera rays through the hyperbolic mirror, and the image region a solid can cover.

Every image sample is back-projected to a ray from the mirror focus with the unified model
(:meth:`HyperbolicMirror.unified`): a pixel (u, v) lifts to the unit-sphere point
``s = (lam m_x, lam m_y, lam - xi)`` with ``m = ((u - cx), (v - cy)) / gamma`` and
``lam = (xi + sqrt(1 + (1 - xi^2) |m|^2)) / (1 + |m|^2)``; the unified frame is (X, Y, c - Z) of
the mirror, so in the robot frame (z up) the ray leaves the focus, at height ``h = c - Z`` above
the floor, along ``(s_x, s_y, -s_z)``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from probdet.camera import HyperbolicMirror
from probdet.errors import InputError

__all__ = ["RayTable", "lift_to_sphere", "make_rays", "image_bbox"]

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


def make_rays(
    camera: HyperbolicMirror,
    *,
    width: int | None = None,
    height: int | None = None,
    supersample: int = 2,
    vignetting: float = 0.12,
) -> RayTable:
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
    t_hit = np.where(np.isfinite(t_floor), t_floor, _FAR_M)  # rays that miss the floor: far away
    fx = t_hit * d[..., 0]
    fy = t_hit * d[..., 1]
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
        camera=camera,
        width=W,
        height=H,
        supersample=s,
        dx=np.ascontiguousarray(d[..., 0], dtype=f32),
        dy=np.ascontiguousarray(d[..., 1], dtype=f32),
        dz=np.ascontiguousarray(d[..., 2], dtype=f32),
        axy2=np.ascontiguousarray(d[..., 0] ** 2 + d[..., 1] ** 2, dtype=f32),
        t_floor=t_floor.astype(f32),
        floor_robot=np.ascontiguousarray(floor_robot, dtype=f32),
        fine_w=(1.0 - coarse_w).astype(f32),
        coarse_w=coarse_w.astype(f32),
        inside_ss=inside_ss.astype(np.uint8)[..., None],
        inside=((cover > 0) * vig).astype(f32)[..., None],
    )


def _image_radius(camera: HyperbolicMirror, rho_m: float, z_m: float) -> float:
    """Image radius [px] of a point at horizontal distance ``rho_m`` from the axis, height ``z_m``."""
    uc = camera.unified()
    down = camera.h - z_m
    n = math.hypot(rho_m, down)
    den = down / n + uc.xi if n > 0 else 1.0
    return uc.gamma * (rho_m / n) / den if den > 1e-9 else math.inf


def image_bbox(
    rays: RayTable, c_rel: tuple[float, float], radius_m: float, z0: float, z1: float
) -> tuple[int, int, int, int] | None:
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
