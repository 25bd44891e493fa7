"""The static motion field and Lucas-Kanade's centroid term (probdet.detectors.probabilistic.motion_field).

An image rotated exactly about the mirror axis is what the camera sees when the robot turns in
place: every pixel moves along its circle by the turn's angle. Windows on a floor boundary whose
outer side (the object) is more textured than the floor are followed by translation-only
Lucas-Kanade at the speed of their gradient-weighted centroid, which lies outward: the turn reads too
large. Taking out the first-order term must give the true angle back.
"""

from __future__ import annotations

import numpy as np
import pytest

from probdet.detectors.probabilistic.motion_field import static_field
from probdet.odometry import apply_eq12
from probdet.tracking import LKParams, affine_bias, track_points, window_moments, window_tensor

WALL_PX = 85.0  # image radius of the floor boundary [px]


def _scene(camera, rng):
    """Grey floor texture (sd 8) inside a darker wall of three times its contrast, beyond ``WALL_PX``."""
    h, w = camera.height, camera.width
    v, u = np.mgrid[0:h, 0:w]
    tex = np.kron(rng.normal(0, 8, (h // 4 + 1, w // 4 + 1)), np.ones((4, 4)))[:h, :w]
    img = 130.0 + tex
    wall = np.hypot(u - camera.cx, v - camera.cy) > WALL_PX
    img[wall] = 60.0 + 3 * tex[wall]
    return np.clip(img, 0, 255).astype(np.uint8)


def _bearing(camera, uv):
    return np.arctan2(uv[:, 1] - camera.cy, uv[:, 0] - camera.cx)


def test_a_turn_in_place_is_a_rotation_of_the_image_everywhere(camera):
    rng = np.random.default_rng(2)
    pts = rng.uniform(-3.0, 3.0, (50, 2))
    pts = pts[np.hypot(*pts.T) > 0.5]
    A = static_field(camera, pts, np.array([0.0, 0.0, 0.03]))
    # the image angle of a static point moves by the turn (the camera's sign), the same at every range
    moved = camera.project(apply_eq12(pts, np.array([0.0, 0.0, 0.03])))
    a = np.angle(np.exp(1j * (_bearing(camera, moved) - _bearing(camera, camera.project(pts)))))
    np.testing.assert_allclose(a, a[0], atol=1e-9)
    c, s = np.cos(a[0]), np.sin(a[0])
    np.testing.assert_allclose(A, np.broadcast_to([[c - 1, -s], [s, c - 1]], A.shape), atol=1e-9)


def test_the_field_is_the_derivative_of_the_static_displacement(camera):
    rng = np.random.default_rng(4)
    pts = rng.uniform(0.6, 2.5, (20, 2)) * rng.choice([-1.0, 1.0], (20, 2))
    motion = np.array([-0.012, 0.004, 0.015])  # a drive forward, a little sideways, turning
    A = static_field(camera, pts, motion)

    def disp(uv):
        return camera.project(apply_eq12(camera.floor_point(uv).points_robot_m, motion)) - uv

    uv = camera.project(pts)
    h = 1e-3
    for k in range(2):
        e = np.zeros(2)
        e[k] = h
        np.testing.assert_allclose(A[:, :, k], (disp(uv + e) - disp(uv - e)) / (2 * h), atol=1e-5)


@pytest.mark.parametrize("angle", [0.02, -0.03])
def test_the_centroid_term_gives_the_true_turn_back_at_a_boundary(camera, rotate_about_axis, angle):
    img = _scene(camera, np.random.default_rng(5))
    g0, g1 = rotate_about_axis(camera, img, 0.3), rotate_about_axis(camera, img, 0.3 + angle)
    b = np.linspace(-np.pi, np.pi, 240, endpoint=False)
    uv = np.column_stack([camera.cx + WALL_PX * np.cos(b), camera.cy + WALL_PX * np.sin(b)])
    lk = LKParams(fb_levels=1)
    tr = track_points(g0, g1, uv, lk)
    ok = tr.valid
    assert ok.mean() > 0.9
    c, s = np.cos(angle), np.sin(angle)
    A = np.broadcast_to(np.array([[c - 1, -s], [s, c - 1]]), (int(ok.sum()), 2, 2))
    term = affine_bias(window_tensor(g0, uv[ok], 15), window_moments(g0, uv[ok], 15), A, 7.5)
    raw = np.angle(np.exp(1j * (_bearing(camera, tr.pixels_uv[ok]) - _bearing(camera, uv[ok])))) / angle
    fixed = np.angle(np.exp(1j * (_bearing(camera, tr.pixels_uv[ok] - term) - _bearing(camera, uv[ok])))) / angle
    # the wall's stronger texture lies outward: its centroid moves faster, the raw turn reads high
    assert np.median(raw) > 1.012
    assert np.median(fixed) == pytest.approx(1.0, abs=0.004)


def test_the_centroid_term_is_zero_for_a_uniform_motion_and_bounded(camera):
    img = _scene(camera, np.random.default_rng(6))
    uv = np.array([[camera.cx + WALL_PX, camera.cy], [camera.cx, camera.cy + 40.0]])
    T, M = window_tensor(img, uv, 15), window_moments(img, uv, 15)
    np.testing.assert_array_equal(affine_bias(T, M, np.zeros((2, 2, 2)), 7.5), 0.0)
    A = np.tile(np.array([[0.0, -0.05], [0.05, 0.0]]), (2, 1, 1))
    term = affine_bias(T, M, A, 7.5)
    assert np.all(np.hypot(*term.T) <= np.sqrt(2) * 7.5 * np.linalg.norm(A[0]) + 1e-12)
    # a window whose gradients are symmetric about its centre has no centroid offset
    flat = np.zeros_like(img)
    flat[:, : int(camera.cx)] = 200
    T0 = window_tensor(flat, np.array([[camera.cx - 0.5, camera.cy]]), 15)
    M0 = window_moments(flat, np.array([[camera.cx - 0.5, camera.cy]]), 15)
    assert T0[0, 0] > 0
    np.testing.assert_allclose(M0, 0.0, atol=1e-9)


def test_centre_motion_is_checked():
    from probdet.detectors.probabilistic.params import ProbParams
    from probdet.errors import InputError

    with pytest.raises(InputError, match="centre_motion"):
        ProbParams.from_mapping({"centre_motion": True})


def _sigma_theta(step, rot_frac=0.02, rot_per_m=0.01, rot_floor=0.0005):
    """The odometry model's 1-sigma rotation noise of one step, written out (OdometryNoise's docstring)."""
    return rot_frac * abs(step[2]) + rot_per_m * np.hypot(step[0], step[1]) + rot_floor


def test_a_turn_is_significant_beyond_the_odometrys_heading_noise():
    from probdet.detectors.probabilistic.motion_field import turn_is_significant
    from probdet.detectors.probabilistic.params import ProbParams

    p = ProbParams()
    k = 1.959964  # sqrt(chi2.ppf(0.95, 1))
    for d in (0.0, 0.03):
        below, above = np.array([d, 0.0, 0.0]), np.array([d, 0.0, 0.0])
        # solve |a| = k (rot_frac |a| + rot_per_m d + rot_floor) for the boundary angle
        edge = k * (0.01 * d + 0.0005) / (1.0 - k * 0.02)
        below[2], above[2] = 0.99 * edge, 1.01 * edge
        assert abs(below[2]) < k * _sigma_theta(below) < abs(above[2])
        assert not turn_is_significant(below, p)
        assert turn_is_significant(above, p)
        assert turn_is_significant(-above, p)
    assert turn_is_significant(below, ProbParams.from_mapping({"centre_motion_confidence": 0.0}))
    assert turn_is_significant(below, ProbParams.from_mapping({"odometry_noise": False}))


def test_a_straight_drives_heading_noise_is_not_taken_out_as_a_turn(camera, rotate_about_axis):
    from probdet.detectors.probabilistic.motion_field import centre_motion
    from probdet.detectors.probabilistic.params import ProbParams
    from probdet.errors import InputError

    img = _scene(camera, np.random.default_rng(7))
    b = np.linspace(-np.pi, np.pi, 60, endpoint=False)
    uv = np.column_stack([camera.cx + WALL_PX * np.cos(b), camera.cy + WALL_PX * np.sin(b)])
    step = np.array([0.03, 0.0, 0.001])  # inside 1.96 sigma of the heading noise, yet a term above 0.01 px
    assert 2.0 * np.sin(0.5 * step[2]) * 15 > 0.01
    tr = track_points(img, rotate_about_axis(camera, img, step[2]), uv, LKParams(fb_levels=1))
    pts = camera.floor_point(uv).points_robot_m
    rim = np.zeros(len(uv), dtype=bool)
    tensor = window_tensor(img, uv, 15)
    gated = ProbParams.from_mapping({"centre_motion": "turn"})
    out = centre_motion(tr, camera, img, uv, pts, step, rim, tensor, gated)
    np.testing.assert_array_equal(out.pixels_uv, tr.pixels_uv)
    always = ProbParams.from_mapping({"centre_motion": "turn", "centre_motion_confidence": 0.0})
    moved = centre_motion(tr, camera, img, uv, pts, step, rim, tensor, always)
    assert np.nanmax(np.abs(moved.pixels_uv - tr.pixels_uv)) > 0.0
    with pytest.raises(InputError, match="centre_motion_confidence"):
        ProbParams.from_mapping({"centre_motion_confidence": 0.3})
