"""The paper's floor learning and 360-ray boundary scan on real omnidirectional pictures.

NuBot's soccer-robot pictures (data/real/nubot-msl-omni): a green carpet with white lines (both
floor: the two-colour case), the mirror region of ROI.xml. Setup and choices: tests/real/nubot.py
(ScanSetup) and docs/real-cameras.md. References: the team's own white-line points (whites.txt),
an orange-red colour mask for the person's shirt and the ball, and the carpet edge and the board
traced by eye (nubot.py).
"""

from __future__ import annotations

import collections

import cv2
import numpy as np
import pytest


@pytest.fixture(scope="module")
def pictures(nubot):
    return {name: cv2.imread(str(nubot.NUBOT / f"{name}.bmp")) for name in ("pic_save0", "pic_save1")}


def test_plausible_camera_follows_the_team_law(nubot):
    r = nubot.roi()
    cam, worst_px = nubot.plausible_camera(r.cx, r.cy)
    assert worst_px < 3.0  # a hyperbolic mirror with xi = 0.95 reproduces a tan(b rho) within 3 px
    a, b = nubot.radial_law()
    rho = np.array([60.0, 120.0, 180.0])
    np.testing.assert_allclose(cam.range_m(rho), a * np.tan(b * rho), rtol=0.08)


def test_two_floor_colours_are_learned(nubot, pictures):
    """Green carpet and white line both come out of the free patch (plus blends of the two)."""
    r = nubot.roi()
    cam, _ = nubot.plausible_camera(r.cx, r.cy)
    _, _, colours = nubot.boundary_radii(pictures["pic_save0"], cam, nubot.ScanSetup())
    bgr = colours.mean
    green = (bgr[:, 1] > bgr[:, 2] + 10) & (bgr.max(axis=1) < 160)
    white = bgr.min(axis=1) > 190
    assert green.any() and white.any()


def test_rays_at_the_crouching_person_end_at_the_person(nubot, pictures):
    """pic_save0: on every ray through the person's red shirt the boundary is on the person (not
    beyond the shirt's near edge, not at the robot) and well inside the field's outer line."""
    img = pictures["pic_save0"]
    r = nubot.roi()
    cam, _ = nubot.plausible_camera(r.cx, r.cy)
    radius, found, _ = nubot.boundary_radii(img, cam, nubot.ScanSetup())
    v, u = np.mgrid[0 : img.shape[0], 0 : img.shape[1]]
    shirt = nubot.coloured_blob(img, np.hypot(u - r.cx, v - r.cy) < 170.0)
    near, _ = nubot.extent_on_rays(shirt, (r.cx, r.cy))
    rays = np.flatnonzero(np.isfinite(near))
    assert 15 <= rays.size <= 40  # the shirt spans about 25 degrees of bearing
    # the field's outer line on those rays, from the team's white-line points
    w = np.loadtxt(nubot.NUBOT / "whites.txt")
    line_near, line_far = nubot.extent_on_rays(w, (r.cx, r.cy))
    assert np.all(np.isfinite(line_far[rays]))
    assert np.all(found[rays])
    assert np.all(radius[rays] <= near[rays] + 3.0)
    assert np.all(radius[rays] >= cam.r_min_px + 10.0)
    assert np.all(radius[rays] <= 0.6 * line_far[rays])


def test_rays_on_the_empty_field_end_at_its_edge(nubot, pictures):
    """pic_save1 (nobody on the field): 61% of the 360 rays (219) end within 12 px of the traced
    carpet edge and 9% (33) at the ball or the board; 21% run past the edge into the lab's floor
    and 9% stop short, 14 of those 32 on the lit right half of the carpet (docs/real-cameras.md)."""
    img = pictures["pic_save1"]
    centre = nubot.disc_centre(img)[:2]
    r = nubot.roi()
    # ROI.xml's centre does not fit this picture: its mirror disc sits 10 px away
    assert 5.0 < np.hypot(centre[0] - r.cx, centre[1] - r.cy) < 15.0
    cam, _ = nubot.plausible_camera(*centre)
    radius, _, _ = nubot.boundary_radii(img, cam, nubot.ScanSetup())
    edge = nubot.ray_polygon_radius(centre, nubot.CARPET_EDGE_PIC1)
    cls = collections.Counter(nubot.classify_pic1(img, centre, radius, edge, r_min=cam.r_min_px))
    assert cls["edge"] / 360 >= 0.55
    # the ball: every ray through it ends at its near side (its shadow on the carpet included)
    field = np.zeros(img.shape[:2], np.uint8)
    cv2.fillPoly(field, [nubot.CARPET_EDGE_PIC1.astype(np.int32)], 1)
    ball_near, _ = nubot.extent_on_rays(nubot.coloured_blob(img, field.astype(bool)), centre)
    ball = np.flatnonzero(np.isfinite(ball_near))
    assert 3 <= ball.size <= 12
    assert np.all(np.abs(radius[ball] - ball_near[ball]) <= 10.0)
    # the board beside the robot is white, the lines' white: a ray through it either stops at it
    # (its dark frame, or the robot's body behind it) or runs on to the carpet edge as over a line
    board_near, board_far = nubot.extent_on_rays(nubot.board_pixels_pic1(), centre, r_min=cam.r_min_px)
    board = np.flatnonzero(np.isfinite(board_near) & (board_far - board_near > 5.0))
    assert board.size >= 60
    stopped = radius[board] <= board_far[board] + 3.0
    through = np.abs(radius[board] - edge[board]) <= 12.0
    assert np.mean(stopped | through) >= 0.8  # docs/real-cameras.md: of 80, 27 stop, 39 run to the edge
    assert 0.2 <= np.mean(stopped) <= 0.8
