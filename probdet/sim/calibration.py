"""The calibration scene of paper Fig. 3a: cross-stripes on the floor, seen by the robot's camera.

Dark stripes run along X and Y every ``spacing_m`` on a plain light floor, in the robot frame of
a robot standing at the origin. The true pixels of the stripe crossings come from eq. 10 (the
camera's :meth:`~probdet.camera.HyperbolicMirror.project`); only crossings inside the usable
annulus are kept. ``probdet calibrate points.csv`` can then be run end to end.
"""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from probdet.camera import HyperbolicMirror
from probdet.errors import InputError
from probdet.io.atomic import atomic_write_bytes
from probdet.io.camera_file import save_camera
from probdet.io.tables import write_csv_rows
from probdet.sim.render import make_rays, render_frame
from probdet.sim.scene import Light, Room, Scene
from probdet.sim.simulation import streams
from probdet.sim.texture import FloorSpec, FloorTexture, make_floor_texture, make_wall_texture
from probdet.sim.world import random_camera

__all__ = ["cross_points", "calibration_scene", "render_calibration", "write_calibration_scene"]


def cross_points(camera: HyperbolicMirror, spacing_m: float = 0.5, *, margin_px: float = 3.0) -> np.ndarray:
    """Stripe crossings (K, 4) as (X [m], Y [m], u [px], v [px]) that fall inside the usable annulus.

    Examples
    --------
    >>> cam = HyperbolicMirror(b=0.0234, c=0.0365, f=320.0, Z=-1.0, cx=160.0, cy=120.0,
    ...                        r_min_px=20.0, r_max_px=115.0)
    >>> pts = cross_points(cam)
    >>> bool(np.allclose(cam.project(pts[:, :2]), pts[:, 2:]))
    True
    """
    if not spacing_m > 0:
        raise InputError(f"must be > 0 m, got {spacing_m}", where="field 'spacing_m'")
    _, far = camera.floor_ring_m()
    n = int(np.ceil(min(far, 20.0) / spacing_m)) + 1
    g = np.arange(-n, n + 1) * spacing_m
    XY = np.stack(np.meshgrid(g, g), axis=-1).reshape(-1, 2)
    uv = camera.project(XY)
    r = np.hypot(uv[:, 0] - camera.cx, uv[:, 1] - camera.cy)
    with np.errstate(invalid="ignore"):
        keep = (r >= camera.r_min_px + margin_px) & (r <= camera.r_max_px - margin_px)
    return np.column_stack([XY[keep], uv[keep]])


def calibration_scene(rng: np.random.Generator, *, spacing_m: float = 0.5, stripe_m: float = 0.04) -> Scene:
    """A large empty room whose plain floor carries dark cross-stripes centred on the origin."""
    room = Room(-7.0, 7.0, -7.0, 7.0, wall_height_m=2.6)
    base = tuple(float(v) for v in rng.uniform(185, 215, 3).round())
    spec = FloorSpec(pattern="carpet", colours_bgr=(base,), blotch=0.03, speckle=3.0)
    tex = make_floor_texture(spec, (room.x0, room.x1, room.y0, room.y1), rng)
    res = tex.resolution_m
    xs = tex.origin_m[0] + (np.arange(tex.fine.shape[1]) + 0.5) * res
    ys = tex.origin_m[1] + (np.arange(tex.fine.shape[0]) + 0.5) * res

    def on_stripe(c: np.ndarray) -> np.ndarray:
        return np.abs(c - np.round(c / spacing_m) * spacing_m) < stripe_m / 2

    mask = on_stripe(ys)[:, None] | on_stripe(xs)[None, :]
    fine = tex.fine.copy()
    fine[mask] = np.asarray((40, 40, 45), dtype=np.uint8)
    fine = cv2.GaussianBlur(fine, (0, 0), 0.7)
    floor = FloorTexture(fine=fine, coarse=cv2.GaussianBlur(fine, (0, 0), 2.5), origin_m=tex.origin_m, resolution_m=res)
    walls = tuple(make_wall_texture(14.0, 2.6, (200.0, 205.0, 210.0), rng) for _ in range(4))
    return Scene(
        room=room, floor=floor, walls=walls, light=Light(), ceiling_bgr=(230.0, 230.0, 230.0), obstacles=(), actors=()
    )


def render_calibration(seed: int) -> tuple[HyperbolicMirror, np.ndarray, np.ndarray]:
    """(true camera, image (H, W, 3) uint8 BGR, cross points (K, 4) X, Y, u, v) for ``seed``."""
    rs = streams("calibration", seed)
    camera = random_camera(rs["camera"])
    scene = calibration_scene(rs["layout"])
    img = render_frame(
        make_rays(camera), scene, np.zeros(3), 0.0, gain_bgr=np.ones(3), noise_sigma=2.0, rng=rs["pixels"]
    )
    return camera, img, cross_points(camera)


def write_calibration_scene(seed: int, output: str | Path) -> Path:
    """Write ``image.png``, ``points.csv`` (X,Y,u,v) and the true ``camera.yaml`` into ``output``."""
    out = Path(output)
    camera, img, pts = render_calibration(seed)
    ok, enc = cv2.imencode(".png", img)
    if not ok:
        raise RuntimeError("PNG encoding failed")
    atomic_write_bytes(out / "image.png", np.asarray(enc).tobytes())
    write_csv_rows(out / "points.csv", ["X", "Y", "u", "v"], [[float(v) for v in row] for row in pts])
    save_camera(camera, out / "camera.yaml", comment=f"true camera of the simulated calibration scene (seed {seed})")
    return out
