"""Shadows cast on the floor by the scene's directional light: static ones baked, moving ones per frame.

A vertical solid between heights ``z0`` and ``z1`` standing on footprint centre ``p`` shades the
floor points ``q = p + f - z s`` for ``z`` in ``[z0, z1]`` and ``f`` in its footprint, where
``s = (l_x, l_y) / l_z`` is the light's horizontal offset per metre of height (``l`` the unit vector
toward the light). So the shadow is the footprint swept along the segment from ``p - z0 s`` to
``p - z1 s``: a capsule (the footprint taken as a disc). Its edge is soft over a penumbra that
grows with the height of the occluding part. In the shadow the floor receives the ambient light
only, so it is darkened to ``ambient / (ambient + diffuse l_z)`` of its lit brightness, scaled by
``strength`` (1: a single sharp light; lower for rooms with several or diffuse lights).

A person's shadow is a dark patch joined to their feet that moves with them: a floor-boundary
detector meets it as floor that changes colour, and, where it is taken for the person's base, as
a boundary point beyond the true contact.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from probdet.sim.rays import RayTable, image_bbox
from probdet.sim.scene import Box, Cylinder, Light
from probdet.sim.texture import FloorTexture

__all__ = ["shadow_darkening", "capsule", "bake_cast_shadows", "draw_cast_shadows"]

_PENUMBRA_M = (0.02, 0.05)  # penumbra width = a + b * height of the occluder's top [m]


def shadow_darkening(light: Light, strength: float) -> float:
    """Fraction of the lit floor brightness a full shadow removes [1] (0: no shadow).

    Examples
    --------
    >>> round(shadow_darkening(Light(direction=(0.0, 0.0, 1.0), ambient=0.6, diffuse=0.4), 1.0), 3)
    0.4
    """
    lz = max(float(light.unit()[2]), 1e-3)
    return float(strength) * light.diffuse * lz / (light.ambient + light.diffuse * lz)


def capsule(prim: Cylinder | Box, light_dir: np.ndarray) -> tuple[np.ndarray, np.ndarray, float, float]:
    """The shadow capsule of ``prim``: start and end (2,) relative to the footprint centre [m], its
    radius [m] and penumbra width [m], for the unit vector ``light_dir`` (3,) toward the light in
    the same frame."""
    lz = max(float(light_dir[2]), 0.05)
    s = np.asarray(light_dir[:2], dtype=float) / lz
    radius = prim.radius if isinstance(prim, Cylinder) else math.sqrt(prim.half_x * prim.half_y)
    return -prim.z0 * s, -prim.z1 * s, float(radius), _PENUMBRA_M[0] + _PENUMBRA_M[1] * prim.z1


def _occlusion(qx: np.ndarray, qy: np.ndarray, a: np.ndarray, b: np.ndarray, r: float, pen: float) -> np.ndarray:
    """How much of the light the capsule a-b of radius r hides at floor points (qx, qy) [1]."""
    ab = b - a
    den = max(float(ab @ ab), 1e-12)
    u = np.clip(((qx - a[0]) * ab[0] + (qy - a[1]) * ab[1]) / den, 0.0, 1.0)
    gap = np.hypot(qx - a[0] - u * ab[0], qy - a[1] - u * ab[1]) - r
    x = np.clip(0.5 - gap / pen, 0.0, 1.0)
    return (x * x * (3.0 - 2.0 * x)).astype(np.float32)  # smoothstep across the penumbra


def bake_cast_shadows(floor: FloorTexture, prims: list[Cylinder | Box], light: Light, strength: float) -> FloorTexture:
    """The floor texture with the static shapes' cast shadows painted in.

    Parameters
    ----------
    floor : FloorTexture
        The floor in world coordinates (texels of ``floor.resolution_m`` [m]).
    prims : list of Cylinder or Box
        The static shapes, world frame [m].
    light : Light
        The scene's directional light (world frame).
    strength : float
        Share of the direct light a full shadow removes, 0-1 [1] (:func:`shadow_darkening`).

    Returns
    -------
    FloorTexture
        A new texture (fine and coarse levels); ``floor`` itself when nothing casts a shadow.
    """
    dark = shadow_darkening(light, strength)
    if dark <= 0.0 or not prims:
        return floor
    res = floor.resolution_m
    x0, y0 = floor.origin_m
    h, w = floor.fine.shape[:2]
    occ = np.zeros((h, w), dtype=np.float32)
    l_dir = light.unit()
    for prim in prims:  # one capsule per shape, each vectorised over its texels
        a, b, r, pen = capsule(prim, l_dir)
        lo = np.minimum(a, b) - r - pen + (prim.x, prim.y)
        hi = np.maximum(a, b) + r + pen + (prim.x, prim.y)
        i0, i1 = max(int((lo[0] - x0) / res), 0), min(int((hi[0] - x0) / res) + 1, w)
        j0, j1 = max(int((lo[1] - y0) / res), 0), min(int((hi[1] - y0) / res) + 1, h)
        if i0 >= i1 or j0 >= j1:
            continue
        qx = (x0 + (np.arange(i0, i1) + 0.5) * res - prim.x)[None, :]
        qy = (y0 + (np.arange(j0, j1) + 0.5) * res - prim.y)[:, None]
        np.maximum(occ[j0:j1, i0:i1], _occlusion(qx, qy, a, b, r, pen), out=occ[j0:j1, i0:i1])
    fine = floor.fine.astype(np.float32) * (1.0 - dark * occ)[..., None]
    fine_u8 = np.clip(fine + 0.5, 0, 255).astype(np.uint8)
    coarse = cv2.GaussianBlur(fine_u8, (0, 0), sigmaX=2.5, borderType=cv2.BORDER_REFLECT)
    return FloorTexture(fine=fine_u8, coarse=coarse, origin_m=floor.origin_m, resolution_m=res)


def draw_cast_shadows(
    rays: RayTable,
    prims: list[Cylinder | Box],
    rel: list[tuple[float, float]],
    light_rel: np.ndarray,
    darkening: float,
    depth: np.ndarray,
    colour: np.ndarray,
) -> None:
    """Darken the floor in the moving shapes' cast shadows, in place, on the supersampled grid.

    Parameters
    ----------
    rays : RayTable
    prims : list of Cylinder or Box
        The moving shapes.
    rel : list of (float, float)
        Each shape's footprint centre relative to the mirror axis, robot frame [m].
    light_rel : ndarray, shape (3,)
        Unit vector toward the light in the robot frame.
    darkening : float
        :func:`shadow_darkening` of the scene [1].
    depth, colour : ndarray
        The frame's depth (H2, W2) [m] and colour (H2, W2, 3) uint8 so far; only samples whose
        nearest hit is the floor are darkened.
    """
    if darkening <= 0.0 or not prims:
        return
    cam = rays.camera
    occ: np.ndarray | None = None
    for prim, c_rel in zip(prims, rel, strict=True):  # a few shapes per actor, each vectorised
        a, b, r, pen = capsule(prim, light_rel)
        mid = (0.5 * (a + b) + c_rel).tolist()
        box = image_bbox(rays, (mid[0], mid[1]), 0.5 * float(np.hypot(*(b - a))) + r + pen, 0.0, 0.0)
        if box is None:
            continue
        j0, j1, i0, i1 = box
        fr = rays.floor_robot[j0:j1, i0:i1]
        qx = fr[..., 0] - cam.mount_x - c_rel[0]
        qy = fr[..., 1] - cam.mount_y - c_rel[1]
        if occ is None:
            occ = np.zeros(depth.shape, dtype=np.float32)
        np.maximum(occ[j0:j1, i0:i1], _occlusion(qx, qy, a, b, r, pen), out=occ[j0:j1, i0:i1])
    if occ is None:
        return
    sel = (occ > 0.0) & (depth >= rays.t_floor)
    k = 1.0 - darkening * occ[sel]
    colour[sel] = (colour[sel].astype(np.float32) * k[:, None] + 0.5).astype(np.uint8)
