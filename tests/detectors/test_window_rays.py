"""The three users of probdet.floor.window_rays reach the same rays: the front end's occlusion test,
the occlusion junctions' gate and the depth mixture of a tracking window."""

import numpy as np
import pytest

from probdet.detectors.frontend import FrontEnd
from probdet.detectors.probabilistic.junction import beside_nearer_surface
from probdet.detectors.probabilistic.mixture import mixture_pixel_covariance
from probdet.filters import chi2_threshold
from probdet.floor import FloorParams, window_rays

N_RAYS = 360


class _Free:
    x, y = (0.3, 0.8), (-0.3, 0.3)


def _ring(camera, rho):
    """Floor contacts (N_RAYS, 2) [m] at ranges ``rho`` whose images lie on rays 2 pi k / N_RAYS."""
    a = np.arange(N_RAYS) * 2.0 * np.pi / N_RAYS
    c = np.array([camera.cx, camera.cy])
    probe = np.asarray(camera.mount) + np.stack([np.cos(a), np.sin(a)], axis=1)
    b = np.arctan2(*(camera.project(probe) - c).T[::-1])
    sign = np.sign(np.mean(np.cos(b - a)))  # the image may mirror the floor's orientation
    return np.asarray(camera.mount) + rho[:, None] * np.stack([np.cos(sign * a), np.sin(sign * a)], axis=1)


@pytest.mark.parametrize("far_m", [1.5, 3.0])
def test_a_nearer_contact_counts_exactly_within_the_reach(camera, far_m):
    found = np.ones(N_RAYS, dtype=bool)
    wall = _ring(camera, np.full(N_RAYS, far_m))
    uv_100 = camera.project(wall[100:101])
    reach = int(window_rays(np.hypot(*(uv_100[0] - [camera.cx, camera.cy])), 15.0, N_RAYS))
    assert 2 <= reach < 20
    front = FrontEnd(camera, FloorParams(), _Free, history=2)
    for j in (reach - 1, reach, reach + 1, reach + 2):
        rho = np.full(N_RAYS, far_m)
        rho[100 + j] = 0.6 * far_m  # one nearer contact j rays beside ray 100
        pts = _ring(camera, rho)
        uv = camera.project(pts)
        occluded = front.beside_nearer(uv, found, window_px=15, jump_px=3.0)[100]
        junction = beside_nearer_surface(
            camera, uv, pts, found, window_px=15, pixel_sigma=0.3, radial_sigma_px=1.0, gate=chi2_threshold(0.95, 1)
        )[100]
        S = mixture_pixel_covariance(camera, uv_100, pts[100:101], pts, found, np.array([0.0, 0.05, 0.0]), window_px=15)
        mixed = np.trace(S[0]) > 0.0
        assert occluded == junction == mixed == (j <= reach), (j, reach, occluded, junction, mixed)
