"""Occlusion junctions (probdet.detectors.probabilistic.junction): the depth test between neighbouring rays."""

import numpy as np
import pytest

from probdet.detectors.probabilistic import ProbParams
from probdet.detectors.probabilistic.junction import beside_nearer_surface, radial_variance
from probdet.errors import InputError
from probdet.filters import chi2_threshold

N_RAYS = 360
GATE = chi2_threshold(0.95, 1)


def _ring(camera, rho):
    """Boundary pixels and floor points of N_RAYS rays with floor ranges ``rho`` (N_RAYS,) [m]."""
    a = np.arange(N_RAYS) * 2.0 * np.pi / N_RAYS
    pts = np.asarray(camera.mount) + rho[:, None] * np.stack([np.cos(a), np.sin(a)], axis=1)
    return camera.project(pts), pts


def _flags(camera, rho, window_px=15):
    uv, pts = _ring(camera, rho)
    found = np.isfinite(uv[:, 0])
    return beside_nearer_surface(
        camera, uv, pts, found, window_px=window_px, pixel_sigma=0.3, radial_sigma_px=1.0, gate=GATE
    )


def test_radial_variance_is_one_pixel_of_floor_along_the_ray(camera):
    # independent: the floor range that moves the image radius by the pixel noise, by finite differences
    rho = np.array([1.0, 2.0, 3.0])
    pts = np.asarray(camera.mount) + np.stack([rho, np.zeros(3)], axis=1)
    var = radial_variance(camera, pts, pixel_sigma=0.0, radial_sigma_px=1.0)
    h = 1e-4
    r_px = lambda p: np.hypot(*(camera.project(p) - [camera.cx, camera.cy]).T)  # noqa: E731
    dr = (r_px(pts + [h, 0.0]) - r_px(pts - [h, 0.0])) / (2 * h)  # [px/m]
    np.testing.assert_allclose(np.sqrt(var), 1.0 / dr, rtol=1e-3)
    assert np.all(np.diff(var) > 0)  # the mirror's resolution falls with the range


def test_rays_beside_a_nearer_surface_are_junctions_and_the_surface_itself_is_not(camera):
    # a wall base at 3 m with a person's feet at 2 m on rays 100..109
    rho = np.full(N_RAYS, 3.0)
    rho[100:110] = 2.0
    flags = _flags(camera, rho)
    assert not flags[100:110].any()  # the nearer surface's own contacts are physical points
    assert flags[99] and flags[110]  # the farther contacts beside it are junctions
    assert not flags[:80].any() and not flags[130:].any()  # far from it, nothing
    # within the window's half-width only: at 3 m the window spans a few rays
    assert 2 <= np.count_nonzero(flags[80:100]) <= 12


def test_the_same_depth_step_is_a_junction_near_the_robot_but_not_far_away(camera):
    # 0.3 m of depth is many pixels at 1 m and well under one pixel of noise at 4 m
    for base, expect in ((1.0, True), (4.0, False)):
        rho = np.full(N_RAYS, base + 0.3)
        rho[100:110] = base
        assert bool(_flags(camera, rho)[99]) is expect


def test_a_smooth_or_noisy_boundary_has_no_junctions(camera):
    rng = np.random.default_rng(0)
    # a wall seen obliquely: the range changes smoothly from ray to ray
    a = np.arange(N_RAYS) * 2.0 * np.pi / N_RAYS
    rho = 2.0 / np.maximum(np.abs(np.cos(a)), 0.6)
    assert not _flags(camera, rho).any()
    # boundary jitter of a tenth of a pixel's floor length (the scan's noise is a pixel)
    base = np.full(N_RAYS, 2.5)
    sd = np.sqrt(radial_variance(camera, _ring(camera, base)[1], pixel_sigma=0.0, radial_sigma_px=1.0))
    assert not _flags(camera, base + 0.1 * sd * rng.standard_normal(N_RAYS)).any()


def test_rays_without_a_boundary_are_free_to_the_rim(camera):
    rho = np.full(N_RAYS, 2.0)
    uv, pts = _ring(camera, rho)
    found = np.ones(N_RAYS, dtype=bool)
    found[50:60] = False
    uv[50:60] = np.nan
    pts[50:60] = np.nan
    flags = beside_nearer_surface(camera, uv, pts, found, window_px=15, pixel_sigma=0.3, radial_sigma_px=1.0, gate=GATE)
    assert not flags.any()  # no contact is no nearer surface, and a ray without one is never flagged


def test_a_gap_in_the_boundary_is_no_nearer_surface(camera):
    # one wall base at 3 m, with rays 50..54 lost by the scan and the far side a fraction of a pixel nearer
    rho = np.full(N_RAYS, 3.0)
    rho[55:] = 2.99
    uv, pts = _ring(camera, rho)
    found = np.ones(N_RAYS, dtype=bool)
    found[50:55] = False
    uv[50:55] = np.nan
    pts[50:55] = np.nan
    flags = beside_nearer_surface(camera, uv, pts, found, window_px=15, pixel_sigma=0.3, radial_sigma_px=1.0, gate=GATE)
    assert not flags.any()
    # a person's feet at 2 m just beyond the gap, within the window: the ray before the gap is beside them
    found[52:55] = True
    pts[52:57] = np.asarray(camera.mount) + (2.0 / 3.0) * (_ring(camera, rho)[1][52:57] - np.asarray(camera.mount))
    uv[52:57] = camera.project(pts[52:57])
    flags = beside_nearer_surface(camera, uv, pts, found, window_px=15, pixel_sigma=0.3, radial_sigma_px=1.0, gate=GATE)
    assert flags[49] and not flags[52:57].any()


def test_a_contact_that_jumps_in_depth_is_a_new_surface_and_a_walking_foot_is_not(camera):
    from probdet.detectors.probabilistic.junction import depth_jump

    def jumped(track_rho, contact_rho):
        track = np.array([[track_rho, 0.0]])
        contact = np.array([[contact_rho, 0.0]])
        # a track fused over some frames: half the boundary's radial variance
        cov = 0.5 * radial_variance(camera, track, pixel_sigma=0.3, radial_sigma_px=1.0)[:, None, None] * np.eye(2)
        return bool(depth_jump(camera, track, cov, contact, pixel_sigma=0.3, radial_sigma_px=1.0, gate=GATE)[0])

    assert not jumped(2.0, 2.05)  # a person walking along the ray at 1.5 m/s, one frame at 30 fps
    assert jumped(2.0, 2.5)  # the contact moved to the surface behind
    assert jumped(1.0, 1.3)  # near the robot 0.3 m is many pixels ...
    assert not jumped(4.0, 4.3)  # ... and at 4 m less than the boundary's noise
    assert not depth_jump(
        camera,
        np.zeros((1, 2)) + 2.0,
        np.eye(2)[None],
        np.full((1, 2), np.nan),
        pixel_sigma=0.3,
        radial_sigma_px=1.0,
        gate=GATE,
    ).any()  # no contact on the ray: nothing to compare


def test_the_gate_refines_the_junction_test_and_cannot_run_without_it():
    assert ProbParams.from_mapping({"occlusion_gate": True}).tracks.occlusion_gate
    for key in ("occlusion_gate", "occlusion_static_only"):
        with pytest.raises(InputError, match="occlusion_jump_px=0"):
            ProbParams.from_mapping({key: True, "occlusion_jump_px": 0})
