"""Depth mixtures (probdet.detectors.probabilistic.mixture): the noise of a window on two surfaces."""

import numpy as np
import pytest

from probdet.detectors.probabilistic.mixture import (
    image_bearing_change,
    mixture_floor_covariance,
    mixture_pixel_covariance,
    ray_bearing_change,
)
from probdet.filters import chi2_threshold
from probdet.odometry import apply_eq12

N_RAYS = 360
GATE = chi2_threshold(0.95, 2)
SIDEWAYS = np.array([0.0, 0.05, 0.0])  # the robot steps 5 cm to its left: parallax across the rays ahead


def _ring(camera, rho):
    """Floor contacts (N_RAYS, 2) [m] at ranges ``rho`` (N_RAYS,) [m] on rays 2 pi k / N_RAYS in the image."""
    a = np.arange(N_RAYS) * 2.0 * np.pi / N_RAYS
    c = np.array([camera.cx, camera.cy])
    probe = np.asarray(camera.mount) + np.stack([np.cos(a), np.sin(a)], axis=1)
    b = np.arctan2(*(camera.project(probe) - c).T[::-1])  # the image bearing of each floor bearing
    sign = np.sign(np.mean(np.cos(b - a)))  # +1: the image keeps the floor's orientation; -1: mirrored
    return np.asarray(camera.mount) + rho[:, None] * np.stack([np.cos(sign * a), np.sin(sign * a)], axis=1)


def _bearing(camera, pts):
    uv = camera.project(pts)
    return np.arctan2(uv[:, 1] - camera.cy, uv[:, 0] - camera.cx)


def _wall_behind_object(camera, ray=100, near=1.2, far=3.0, width=6):
    """A wall at ``far`` m with a static object's base at ``near`` m on the rays just before ``ray``."""
    rho = np.full(N_RAYS, far)
    rho[ray - width : ray] = near
    return _ring(camera, rho)


def test_image_bearing_change_is_the_parallax_of_eq12(camera):
    # independent: the bearing of the moved point, by eq. 12, against the bearing before
    pts = _ring(camera, np.full(N_RAYS, 2.0))[[0, 45, 90]]
    d = image_bearing_change(camera, pts, SIDEWAYS)
    ref = np.angle(np.exp(1j * (_bearing(camera, apply_eq12(pts, SIDEWAYS)) - _bearing(camera, pts))))
    np.testing.assert_allclose(d, ref, atol=1e-12)
    # a pure rotation turns every depth alike
    turn = np.array([0.0, 0.0, 0.05])
    near_far = np.vstack([_ring(camera, np.full(N_RAYS, 1.0))[:1], _ring(camera, np.full(N_RAYS, 4.0))[:1]])
    dt = image_bearing_change(camera, near_far, turn)
    assert abs(dt[0] - dt[1]) < 1e-12 and abs(abs(dt[0]) - 0.05) < 1e-9


def test_a_window_on_one_depth_or_under_rotation_has_no_mixture(camera):
    contacts = _ring(camera, np.full(N_RAYS, 3.0))
    found = np.ones(N_RAYS, dtype=bool)
    uv = camera.project(contacts[100:101])
    S = mixture_pixel_covariance(camera, uv, contacts[100:101], contacts, found, SIDEWAYS, window_px=15)
    assert np.all(S == 0.0)
    contacts = _wall_behind_object(camera)
    S = mixture_pixel_covariance(camera, uv, contacts[100:101], contacts, found, np.array([0, 0, 0.05]), window_px=15)
    assert np.abs(S).max() < 1e-18  # rotation: no parallax between the depths


def _covered(camera, uv, width):
    """Independent: the rays the 15 px window at ``uv`` (1, 2) covers and which are on the object."""
    rho = np.hypot(uv[0, 0] - camera.cx, uv[0, 1] - camera.cy)
    # ray 100 + j is reached while the gap before it starts within the half-width 7.5 / rho [rad]
    reach = max(j for j in range(1, N_RAYS // 2) if (j - 1) * 2 * np.pi / N_RAYS < 7.5 / rho)
    rays = 100 + np.arange(-reach, reach + 1)
    return rho, rays, (rays < 100) & (rays >= 100 - width)


def _parallax_px(camera, contacts, rays, rho, step=SIDEWAYS):
    """Across-ray image parallax [px] of the contacts on ``rays`` against ray 100's, by eq. 12 directly."""
    pts = contacts[rays]
    moved = np.angle(np.exp(1j * (_bearing(camera, apply_eq12(pts, step)) - _bearing(camera, pts))))
    own = contacts[100:101]
    own_moved = _bearing(camera, apply_eq12(own, step)) - _bearing(camera, own)
    return rho * np.angle(np.exp(1j * (moved - own_moved)))


def test_the_mixture_variance_is_the_covered_fraction_times_the_squared_parallax(camera):
    contacts = _wall_behind_object(camera)
    found = np.ones(N_RAYS, dtype=bool)
    own = contacts[100:101]  # the wall contact on ray 100, beside the object's silhouette
    uv = camera.project(own)
    S = mixture_pixel_covariance(camera, uv, own, contacts, found, SIDEWAYS, window_px=15)[0]
    rho, rays, on_object = _covered(camera, uv, 6)
    assert 0 < on_object.sum() < rays.size
    e = np.where(on_object, _parallax_px(camera, contacts, rays, rho), 0.0)
    v = np.mean(e**2)
    t = np.array([-(uv[0, 1] - camera.cy), uv[0, 0] - camera.cx]) / rho  # across the ray
    np.testing.assert_allclose(S, v * np.outer(t, t), rtol=1e-9, atol=1e-15)
    assert v > 1e-3  # a 5 cm step gives a measurable parallax between 1.2 m and 3 m
    # the object's own contacts are in front of the wall: the farther wall beside them shows floor
    obj = contacts[97:98]
    S_obj = mixture_pixel_covariance(camera, camera.project(obj), obj, contacts, found, SIDEWAYS, window_px=15)
    assert np.all(S_obj == 0.0)


def test_a_straddling_window_stays_static_and_a_walking_person_still_moves(camera):
    """Half on an object at 1.5 m, half on the wall at 3 m, while the robot drives at 0.2 m/s."""
    step = np.array([0.02, 0.0, 0.0])  # one 0.1 s frame, across the rays near bearing 100 deg
    contacts = _wall_behind_object(camera, near=1.5, width=40)
    found = np.ones(N_RAYS, dtype=bool)
    own = contacts[100:101]
    uv0 = camera.project(own)
    base_px = 0.05  # the mirror-Jacobian pixel noise of a clean window [px]
    Jinv = np.linalg.inv(camera.jacobian(own)[0])
    R0 = base_px**2 * Jinv @ Jinv.T
    R_mix = R0 + mixture_floor_covariance(camera, own, uv0, own, contacts, found, step, window_px=15)[0]
    # the tracked pixel follows the mean image motion of the rays its window covers: the object's
    # silhouette across the ray where the object stands, the wall contact's own motion elsewhere
    rho, rays, on_object = _covered(camera, uv0, 40)
    assert 0.3 < on_object.mean() < 0.7  # about half the window on each surface
    slide = np.mean(np.where(on_object, _parallax_px(camera, contacts, rays, rho, step), 0.0))  # [px]
    static_uv = camera.project(apply_eq12(own, step))[0]
    c = np.array([camera.cx, camera.cy])
    r, a = np.hypot(*(static_uv - c)), np.arctan2(*(static_uv - c)[::-1])
    mixed_uv = c + r * np.array([np.cos(a + slide / rho), np.sin(a + slide / rho)])
    innovation = camera.floor_point(mixed_uv[None]).points_robot_m[0] - apply_eq12(own, step)[0]
    d2 = lambda R: float(innovation @ np.linalg.solve(R, innovation))  # noqa: E731
    assert d2(R0) > GATE  # the Jacobian noise alone calls the straddling window moving
    assert d2(R_mix) < GATE  # with the mixture's covariance it is static
    # a person on that wall contact walking at 1 m/s across the ray, over 0.1 s
    across = np.array([-own[0, 1], own[0, 0]]) / np.hypot(*own[0])
    walked = apply_eq12(own + 0.1 * across, step)
    moved = camera.floor_point(camera.project(walked)).points_robot_m[0] - apply_eq12(own, step)[0]
    assert float(moved @ np.linalg.solve(R_mix, moved)) > 3 * GATE


def test_a_nearer_person_moves_as_its_track_measured(camera):
    # the robot stands still; a person at 2 m stands on the rays just before ray 100, beside a wall at 3.5 m
    contacts = _wall_behind_object(camera, near=2.0, far=3.5)
    found = np.ones(N_RAYS, dtype=bool)
    still = np.zeros(3)
    own = contacts[100:101]
    uv = camera.project(own)
    assert np.all(mixture_pixel_covariance(camera, uv, own, contacts, found, still, window_px=15) == 0.0)
    # the person's tracks moved 0.4 px across their rays this frame
    person = camera.project(contacts[94:100])
    rho = np.hypot(person[:, 0] - camera.cx, person[:, 1] - camera.cy)
    a = np.arctan2(person[:, 1] - camera.cy, person[:, 0] - camera.cx) + 0.4 / rho
    moved = np.stack([camera.cx + rho * np.cos(a), camera.cy + rho * np.sin(a)], axis=1)
    seen = ray_bearing_change(camera, person, moved, N_RAYS)
    assert np.isnan(seen[:94]).all() and np.isnan(seen[100:]).all()
    np.testing.assert_allclose(seen[94:100], 0.4 / rho, rtol=1e-9)
    S = mixture_pixel_covariance(camera, uv, own, contacts, found, still, window_px=15, contact_bearing_change=seen)
    assert S[0, 0, 0] + S[0, 1, 1] > 0.01  # the wall contact's window holds the person's motion


def test_the_compiled_mixture_variance_equals_the_numpy_form(rng):
    pytest.importorskip("numba")
    from probdet.detectors.probabilistic import _mixture_compiled, mixture

    assert mixture._mixture_variance is _mixture_compiled.mixture_variance
    n, n_rays = 400, 360
    usable = rng.random(n) > 0.1
    args = (
        np.where(usable, rng.uniform(20, 115, n), 0.0),
        rng.integers(0, n_rays, n),
        rng.integers(0, 25, n),
        np.where(usable, rng.uniform(0.5, 5, n), 0.0),
        rng.normal(0, 0.02, n),
        usable,
        rng.random(n_rays) > 0.2,
        rng.uniform(0.5, 5, n_rays),
        rng.normal(0, 0.05, n_rays) + np.where(rng.random(n_rays) > 0.95, 6.0, 0.0),  # some wrap around
    )
    fast = _mixture_compiled.mixture_variance(*args)
    np.testing.assert_allclose(fast, mixture._mixture_variance_numpy(*args), rtol=1e-12, atol=1e-15)
    assert np.count_nonzero(fast) > n // 2 and np.all(fast[~usable] == 0.0)
