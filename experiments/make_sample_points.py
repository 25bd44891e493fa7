"""Make the shipped calibration sample: models/calibration/sample_points.csv and sample_grid.png.

The "true" camera is the default camera (models/cameras/default.yaml) as mounted on a robot
whose mirror focus sits 4.35 cm higher (h = 1.08 m), with a slightly shorter focal length
(f = 315 px) and the mirror axis 1.2 px right and 1.3 px up of the image centre; b and c are the
data sheet's. sample_points.csv holds every cross-point of a floor grid with 0.5 m spacing that
the usable annulus sees, with its pixel plus Gaussian noise of 0.5 px per axis (seed 20240611).
sample_grid.png is that floor, stripes 6 cm wide every 0.5 m, as this camera sees it (4 x 4
supersampled), for `probdet birdseye`.

    python experiments/make_sample_points.py
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from probdet.io.camera_file import load_camera
from probdet.io.images import write_image
from probdet.io.tables import format_float, write_csv_rows

ROOT = Path(__file__).resolve().parents[1]
OUT = ROOT / "models" / "calibration"
SPACING_M = 0.5
STRIPE_M = 0.06
NOISE_PX = 0.5
SEED = 20240611


def true_camera():
    default = load_camera(ROOT / "models" / "cameras" / "default.yaml")
    h = 1.08
    return default.with_params(Z=default.c - h, f=315.0, cx=161.2, cy=118.7)


def grid_points(camera) -> np.ndarray:
    """Cross-points (X, Y) [m] of the floor grid inside the camera's usable annulus, (N, 2)."""
    k = np.arange(-10, 11) * SPACING_M
    X, Y = np.meshgrid(k, k)
    pts = np.stack([X.ravel(), Y.ravel()], axis=1)
    uv = camera.project(pts)
    r = np.hypot(uv[:, 0] - camera.cx, uv[:, 1] - camera.cy)
    keep = (r >= camera.r_min_px + 1.0) & (r <= camera.r_max_px - 1.0)
    return pts[keep]


def render_grid(camera, *, supersample: int = 4) -> np.ndarray:
    """(H, W, 3) uint8 BGR picture of the striped floor; outside the annulus dark."""
    W, H = camera.width, camera.height
    s = supersample
    offs = (np.arange(s) + 0.5) / s - 0.5
    u = (np.arange(W)[:, None] + offs[None, :]).ravel()
    v = (np.arange(H)[:, None] + offs[None, :]).ravel()
    U, V = np.meshgrid(u, v)
    fp = camera.floor_point(np.stack([U.ravel(), V.ravel()], axis=1))
    xy = fp.points_robot_m
    with np.errstate(invalid="ignore"):
        d = np.abs(xy - SPACING_M * np.round(xy / SPACING_M))
        stripe = (d < STRIPE_M / 2).any(axis=1)
    grey = np.where(fp.valid, np.where(stripe, 235.0, 90.0), 20.0)
    grey = grey.reshape(H, s, W, s).mean(axis=(1, 3))
    img = np.clip(np.round(grey), 0, 255).astype(np.uint8)
    return np.repeat(img[:, :, None], 3, axis=2)


def main() -> None:
    cam = true_camera()
    rng = np.random.default_rng(SEED)
    pts = grid_points(cam)
    uv = cam.project(pts) + rng.normal(0.0, NOISE_PX, pts.shape)
    write_csv_rows(
        OUT / "sample_points.csv",
        ["X", "Y", "u", "v"],
        (
            [format_float(p[0], 3), format_float(p[1], 3), format_float(q[0], 4), format_float(q[1], 4)]
            for p, q in zip(pts, uv, strict=True)
        ),
    )
    write_image(OUT / "sample_grid.png", render_grid(cam))
    print(f"wrote {len(pts)} correspondences and the grid image to {OUT.relative_to(ROOT)}")
    print(f"true camera: beta {cam.beta:.6f}, h {cam.h:.4f} m, f {cam.f} px, centre ({cam.cx}, {cam.cy})")


if __name__ == "__main__":
    main()
