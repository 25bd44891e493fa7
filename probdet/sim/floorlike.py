"""Scene features that put an obstacle's lowest part close to the floor's colour (paper Section 3.2.2).

The paper's dynamic threshold matters where a high starting threshold "detects the boundary that
is a little larger than the true boundary": where the lowest part of an obstacle lies within the
starting sigma of the floor colours. These functions build the physical causes, each one small and
separate, each with its own size and its colour distance to the floor (the contrast):

* :func:`paint_skirting` - a skirting board of given height and colour along a wall's base;
* :func:`add_base_band` - a plinth / kick plate of given height and colour at the foot of a static
  obstacle (furniture bases in the floor's colour);
* :func:`slow_light_drift` - a slow global change of the light over the whole sequence, so that the
  floor's colour drifts away from the colours learnt in the first frame;
* :func:`colour_at_distance` - the colour at a given Euclidean BGR distance from the floor's colour.

Contact shadows at obstacle bases are :func:`probdet.sim.shapes.bake_contact_shadows` (every scene
has them; its ``strength`` sets how dark). All default off: no existing scenario calls these.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from probdet.errors import InputError
from probdet.sim.scene import Box, Cylinder, StaticObstacle
from probdet.sim.simulation import IlluminationChange
from probdet.sim.texture import FloorSpec, WallTexture

__all__ = ["floor_mean_bgr", "colour_at_distance", "paint_skirting", "add_base_band", "slow_light_drift"]

BGR = tuple[float, float, float]


def floor_mean_bgr(spec: FloorSpec) -> np.ndarray:
    """The floor's mean albedo (3,) BGR [grey levels]: the mean of its base colours."""
    return np.mean(np.asarray(spec.colours_bgr, dtype=float), axis=0)


def colour_at_distance(base_bgr: np.ndarray, contrast: float, rng: np.random.Generator) -> BGR:
    """A colour at Euclidean BGR distance ``contrast`` [grey levels] from ``base_bgr`` (3,).

    The direction is uniform on the sphere (a shade and hue shift of the floor); a direction that
    would leave [0, 255] is redrawn (up to 64 times), so the distance is exact, not clipped.
    """
    if not (np.isfinite(contrast) and contrast >= 0):
        raise InputError(f"must be >= 0 grey levels, got {contrast}", where="field 'contrast'")
    base = np.asarray(base_bgr, dtype=float)
    for _ in range(64):
        d = rng.standard_normal(3)
        c = base + contrast * d / max(float(np.linalg.norm(d)), 1e-12)
        if np.all((c >= 0.0) & (c <= 255.0)):
            return (float(c[0]), float(c[1]), float(c[2]))
    raise InputError(f"no colour {contrast} grey levels from {tuple(base)} fits in [0, 255]", where="field 'contrast'")


def paint_skirting(
    wall: WallTexture, colour_bgr: BGR, height_m: float, *, noise: float = 2.0, rng: np.random.Generator | None = None
) -> WallTexture:
    """``wall`` with its lowest ``height_m`` [m] painted ``colour_bgr`` (plus ``noise`` 1-sigma grey
    levels of paint grain when ``rng`` is given): a skirting board along the wall's base.

    The board is lit as the floor in front of it (``WallTexture.floor_lit_m``), like the base bands of
    :func:`add_base_band`, so its rendered distance to the floor is its colour distance.
    """
    if not height_m > 0:
        raise InputError(f"must be > 0 m, got {height_m}", where="field 'skirting_height_m'")
    img = wall.image.copy()
    rows = max(1, min(img.shape[0], int(round(height_m / wall.resolution_m))))
    band = np.broadcast_to(np.asarray(colour_bgr, dtype=np.float32), (rows, img.shape[1], 3)).copy()
    if rng is not None and noise > 0:
        band += noise * rng.standard_normal((rows, img.shape[1], 1)).astype(np.float32)
    img[:rows] = np.clip(band + 0.5, 0, 255).astype(np.uint8)
    return WallTexture(image=img, resolution_m=wall.resolution_m, floor_lit_m=rows * wall.resolution_m)


def add_base_band(obstacle: StaticObstacle, colour_bgr: BGR, height_m: float) -> StaticObstacle:
    """``obstacle`` with the lowest ``height_m`` [m] of each shape standing on the floor in ``colour_bgr``.

    A box becomes two stacked boxes (the band and the rest, same footprint); a cylinder gets the
    band as its ``lower_bgr`` below ``z_split``. Shapes not on the floor (a table top) are kept.
    The band is lit as the floor beside it (the light that reaches the floor at its foot reaches
    it), so its rendered distance to the floor is its albedo distance, ``contrast`` of
    :func:`colour_at_distance`, on every face.
    """
    if not height_m > 0:
        raise InputError(f"must be > 0 m, got {height_m}", where="field 'base_height_m'")
    prims: list = []
    for p in obstacle.primitives:
        if p.z0 > 1e-9 or p.z1 <= height_m:
            prims.append(p)
        elif isinstance(p, Box):
            prims.append(replace(p, z1=p.z0 + height_m, colour_bgr=colour_bgr, floor_lit=True))
            prims.append(replace(p, z0=p.z0 + height_m))
        elif isinstance(p, Cylinder):
            prims.append(replace(p, lower_bgr=colour_bgr, z_split=p.z0 + height_m, lower_floor_lit=True))
        else:  # pragma: no cover - the scene has two primitives only
            prims.append(p)
    return replace(obstacle, primitives=tuple(prims))


def slow_light_drift(duration_s: float, factor: float) -> IlluminationChange:
    """The light's gain going smoothly from 1 to ``factor`` over the whole ``duration_s`` [s]."""
    if not (duration_s > 0 and factor > 0):
        raise InputError("needs duration_s > 0 and factor > 0", where="field 'light_drift'")
    return IlluminationChange(t_start_s=0.0, duration_s=float(duration_s), factor_bgr=(factor, factor, factor))
