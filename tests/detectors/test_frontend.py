"""The shared front end (probdet.detectors.frontend): the floor test under a global change of light.

A change of exposure or of the room's light scales every colour of the floor by one gain. The floor's
colours are learnt on the first frame, so without following that gain a brighter floor reads as "not
floor" on every ray; dividing each frame by the gain chained since then gives the learnt floor back.
"""

from __future__ import annotations

import numpy as np
import pytest

from probdet.detectors.base import Frame
from probdet.detectors.frontend import FrontEnd
from probdet.errors import InputError
from probdet.floor import FloorParams

SIGMA = 4.0  # the scan's threshold of eq. 9 [1]
FLOOR_BGR = np.array([96.0, 106.0, 124.0])  # a mid-grey beige floor, room to brighten
WALL_BGR = np.array([40.0, 70.0, 60.0])  # a wall of another chromaticity beyond WALL_PX
WALL_PX = 80.0  # image radius of the wall's base [px]


class _Free:
    x, y = (0.3, 0.8), (-0.3, 0.3)


def _scene(camera, rng):
    h, w = int(2 * camera.cy + 1), int(2 * camera.cx + 1)
    v, u = np.mgrid[0:h, 0:w]
    img = FLOOR_BGR + rng.normal(0.0, 2.0, (h, w, 3))
    wall = np.hypot(u - camera.cx, v - camera.cy) > WALL_PX
    img[wall] = WALL_BGR + rng.normal(0.0, 2.0, (int(wall.sum()), 3))
    return img


def _radii(camera, fe, images):
    sigma = np.full(fe.params.n_rays, SIGMA)
    out = []
    for i, img in enumerate(images):
        rec = fe.observe(Frame(index=i, t=i / 30.0, image=img, pose=np.zeros(3)), sigma)
        r = np.hypot(rec.boundary_uv[:, 0] - camera.cx, rec.boundary_uv[:, 1] - camera.cy)
        out.append(np.where(rec.found, r, np.nan))
    return out


def test_a_global_light_change_is_followed_by_the_floor_test(camera):
    rng = np.random.default_rng(19)
    base = _scene(camera, rng)
    gains = [1.0, 1.0, 1.1, 1.25, 1.25]  # the light rises by a quarter over two frames
    images = [np.clip(base * g + rng.normal(0.0, 0.5, base.shape), 0, 255).astype(np.uint8) for g in gains]
    followed = FrontEnd(camera, FloorParams(follow_gain=True), _Free, history=2, max_sigma=8.0)
    learnt = FrontEnd(camera, FloorParams(), _Free, history=2, max_sigma=8.0)
    r_f, r_l = _radii(camera, followed, images), _radii(camera, learnt, images)
    assert abs(followed.gain - 1.25) < 0.01  # the chained median ratios
    # before the change both find the wall's base on nearly every ray
    for r in (r_f[0], r_l[0]):
        assert np.mean(np.abs(r - WALL_PX) < 3.0) > 0.9
    # after it the learnt floor no longer matches: the scan stops on the floor itself
    assert np.mean(np.abs(r_l[-1] - WALL_PX) < 3.0) < 0.5
    # divided by the chained gain the floor is the learnt one again, and the wall is where it was
    assert np.mean(np.abs(r_f[-1] - WALL_PX) < 3.0) > 0.9
    assert learnt.gain == 1.0  # the paper's front end: tested against the first frame's colours


def test_the_scan_passes_a_clipped_highlight_and_stops_at_a_clipped_wall(camera):
    from probdet.floor import FloorLight

    rng = np.random.default_rng(4)
    base = np.clip(_scene(camera, rng), 0, 255)
    h, w = base.shape[:2]
    v, u = np.mgrid[0:h, 0:w]
    r = np.hypot(u - camera.cx, v - camera.cy)
    b = np.arctan2(v - camera.cy, u - camera.cx)
    image = base.copy()
    cu, cv = camera.cx + 55.0, camera.cy  # a lamp's reflection on the floor: white added, clipped at its core
    image += 300.0 * np.exp(-((u - cu) ** 2 + (v - cv) ** 2) / (2 * 9.0**2))[..., None]
    image[(r > WALL_PX) & (b > 1.5)] = 255.0  # a white wall that the light clips
    image = np.clip(image, 0, 255).astype(np.uint8)
    assert np.all(image[int(cv), int(cu) - 8 : int(cu) + 9] == 255)
    fe = FrontEnd(camera, FloorParams(), _Free, history=2, max_sigma=8.0, light=FloorLight(True))
    fe.learn(base.astype(np.uint8))
    rec = fe.observe(Frame(index=0, t=0.0, image=image, pose=np.zeros(3)), np.full(fe.params.n_rays, 8.0))
    radii = np.where(rec.found, np.hypot(rec.boundary_uv[:, 0] - camera.cx, rec.boundary_uv[:, 1] - camera.cy), np.nan)
    ray_b = fe.grid.angle_rad
    through = np.abs(np.angle(np.exp(1j * ray_b))) < 0.05
    walled = np.angle(np.exp(1j * ray_b)) > 1.6
    assert np.mean(np.abs(radii[through] - WALL_PX) < 3.0) > 0.9  # the reflection is floor: the wall's base beyond
    assert np.mean(np.abs(radii[walled] - WALL_PX) < 3.0) > 0.9  # the clipped wall is not floor


@pytest.mark.parametrize(
    "params, window", [({"edge_margin_px": 200.0}, 15), ({"rim_margin_px": 200.0}, 15), ({"edge_margin_px": 45.0}, 101)]
)
def test_margins_that_leave_no_annulus_are_refused(camera, params, window):
    """Margins (or a tracking window whose half is the rim margin) wider than the floor's annulus would drop
    every boundary: no detection at all, without a word. They are refused, naming the margins."""
    width = camera.floor_r_max_px - camera.r_min_px
    assert params.get("edge_margin_px", 3.0) + params.get("rim_margin_px", (window + 1) / 2) >= width
    with pytest.raises(InputError, match="edge_margin_px.*(rim margin .* tracking window|rim_margin_px=200).*annulus"):
        FrontEnd(camera, FloorParams(**params), _Free(), history=2, window_px=window)
    FrontEnd(camera, FloorParams(), _Free(), history=2, window_px=window)  # the defaults leave some


@pytest.mark.parametrize("p, S", [(3, 98), (1, 20), (4, 3)])
def test_rescan_of_moved_samples_is_the_scan_of_the_changed_rays(camera, p, S):
    """The moved samples set to the largest code, then the changed rays' first runs: both forms give
    the codes of ``np.where`` and the first samples and flags of the ray scan on those rays (and
    leave the caller's codes as they were)."""
    from probdet._jit import numba_available
    from probdet.detectors import _frontend_compiled
    from probdet.detectors.frontend import _rescan_moved_numpy
    from probdet.floor import RayGrid, scan_boundary

    rng = np.random.default_rng(7)
    grid = RayGrid.build(camera)
    R = grid.map_u.shape[0]
    grid_s = grid if S == grid.map_u.shape[1] else None
    dist = rng.integers(0, 256, (R, S)).astype(np.uint8)
    dist[rng.random((R, S)) < 0.5] = 0  # runs of every length
    moved = rng.random((R, S)) < max(0.01, 0.2 / S)  # about 50 changed rays or more
    thresholds = rng.integers(60, 200, R).astype(np.uint8)
    kept = dist.copy()
    forms = [_rescan_moved_numpy] + ([_frontend_compiled.rescan_moved] if numba_available() else [])
    want_codes = np.where(moved, np.uint8(255), dist)
    for form in forms:
        codes, changed, first, found = form(dist, moved, thresholds, p)
        np.testing.assert_array_equal(dist, kept)
        np.testing.assert_array_equal(codes, want_codes)
        np.testing.assert_array_equal(changed, np.flatnonzero(moved.any(axis=1)))
        assert changed.size > 50
        if grid_s is not None:  # the ray scan needs the grid's samples
            b = scan_boundary(codes, thresholds, grid_s, p=p, rays=changed)
            np.testing.assert_array_equal(found, b.found)
            np.testing.assert_array_equal(grid.radius_px[first[found]], b.radius_px[b.found])
        else:  # by hand: the first run of p at or over the threshold
            for k, r in enumerate(changed):
                over = codes[r] >= thresholds[r]
                starts = [j for j in range(S - p + 1) if over[j : j + p].all()]
                assert found[k] == bool(starts)
                assert first[k] == (starts[0] if starts else 0)
