"""Calibration scene (paper Fig. 3a): the stripe crossings are where their true pixels say."""

from __future__ import annotations

import numpy as np

from probdet.io.camera_file import load_camera
from probdet.io.tables import Column, read_csv_table
from probdet.sim.calibration import render_calibration, write_calibration_scene


def test_cross_points_are_dark_stripe_crossings_inside_the_annulus():
    camera, img, pts = render_calibration(3)
    assert len(pts) >= 50
    r = np.hypot(pts[:, 2] - camera.cx, pts[:, 3] - camera.cy)
    assert np.all((r >= camera.r_min_px) & (r <= camera.r_max_px))
    np.testing.assert_allclose(camera.project(pts[:, :2]), pts[:, 2:], atol=1e-9)
    grey = img.astype(float).mean(axis=2)
    at_cross = grey[np.round(pts[:, 3]).astype(int), np.round(pts[:, 2]).astype(int)]
    # halfway between crossings (a tile centre) the plain floor shows
    mid = camera.project(pts[:, :2] + 0.25)
    keep = np.isfinite(mid).all(axis=1)
    rr = np.hypot(mid[keep, 0] - camera.cx, mid[keep, 1] - camera.cy)
    keep_ring = (rr > camera.r_min_px + 2) & (rr < camera.r_max_px - 2)
    at_tile = grey[np.round(mid[keep][keep_ring, 1]).astype(int), np.round(mid[keep][keep_ring, 0]).astype(int)]
    near = np.hypot(pts[:, 0], pts[:, 1]) < 2.5  # far crossings blur into a few pixels
    assert np.median(at_cross[near]) < 100 < 150 < np.median(at_tile)


def test_written_calibration_scene(tmp_path):
    out = write_calibration_scene(1, tmp_path / "cal")
    camera, _, pts = render_calibration(1)
    assert load_camera(out / "camera.yaml") == camera
    cols = read_csv_table(out / "points.csv", [Column("X"), Column("Y"), Column("u"), Column("v")])
    np.testing.assert_allclose(np.column_stack([cols["X"], cols["Y"], cols["u"], cols["v"]]), pts, atol=1e-6)
    assert (out / "image.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
