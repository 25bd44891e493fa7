"""The floor-motion test (probdet/floor/parallax.py) on floors rendered through the mirror.

Each image is made by reading every pixel as a floor point (the exact inverse of eq. 10) and
painting the floor there in the world frame: tiles of two colours with a finer brightness texture.
A static floor moves in the image exactly as odometry says; a patch of one tile colour moved over
the other tiles does not (the colour test cannot see it: its colour is a floor colour); a shadow
scales the floor's colour and keeps its direction, so it stays floor.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.stats import chi2

from probdet._jit import numba_available
from probdet.detectors.base import Frame
from probdet.detectors.frontend import FrontEnd
from probdet.errors import InputError
from probdet.floor import FloorMotion, FloorParams, FreeSpace, RayGrid, floor_motion_nonfloor, floor_scale, parallax
from probdet.odometry import relative_motion
from probdet.tracking import to_gray

GATE = float(chi2.ppf(0.999, 1))
TILE_A = np.array([150.0, 118.0, 96.0])  # two tile colours (BGR), 0.5 m squares
TILE_B = np.array([96.0, 124.0, 158.0])
TILE_M = 0.5


def _texture(xy_world: np.ndarray) -> np.ndarray:
    """A smooth two-scale texture of the floor, (N,) in [-1, 1], at world points (N, 2) [m]."""
    x, y = xy_world[:, 0], xy_world[:, 1]
    return 0.6 * np.sin(9.0 * x + 2.0 * np.sin(4.0 * y)) * np.cos(7.0 * y) + 0.4 * np.sin(23.0 * x - 17.0 * y)


def _render(camera, pose, *, patch=None, shadow=None, rng=None, supersample: int = 4) -> np.ndarray:
    """The floor seen from robot pose (x, y, theta) [m, rad], (H, W, 3) uint8.

    Each pixel averages ``supersample``^2 rays over its area (a camera integrates its pixel, so a
    tile's edge is not aliased). ``patch`` (centre (2,), radius [m], bgr (3,)) paints a flat disc
    of one colour on the floor; ``shadow`` (centre (2,), radius [m], factor) scales the floor's
    colour inside a disc.
    """
    h, w = int(round(2 * camera.cy)), int(round(2 * camera.cx))
    n = supersample
    v, u = np.mgrid[0 : h * n, 0 : w * n]
    uv = (np.stack([u.ravel(), v.ravel()], axis=1) + 0.5) / n - 0.5
    fp = camera.floor_point(uv)
    c, s = np.cos(pose[2]), np.sin(pose[2])
    p = np.nan_to_num(fp.points_robot_m)
    world = np.stack([pose[0] + c * p[:, 0] - s * p[:, 1], pose[1] + s * p[:, 0] + c * p[:, 1]], axis=1)
    tile = (np.floor(world[:, 0] / TILE_M) + np.floor(world[:, 1] / TILE_M)) % 2 == 0
    img = np.where(tile[:, None], TILE_A, TILE_B) * (1.0 + 0.1 * _texture(world)[:, None])
    if patch is not None:
        img[np.hypot(*(world - patch[0]).T) < patch[1]] = patch[2]
    if shadow is not None:
        img[np.hypot(*(world - shadow[0]).T) < shadow[1]] *= shadow[2]
    img[~fp.valid] = 0.0
    img = img.reshape(h, n, w, n, 3).mean(axis=(1, 3))
    if rng is not None:
        img = img + rng.normal(0.0, 1.5, img.shape)
    return np.clip(np.rint(img), 0, 255).astype(np.uint8)


def _test(camera, pose0, pose1, img0, img1, *, ray_step=1, n_rays=360, sample_step=1):
    grid = RayGrid.build(camera, n_rays=n_rays)
    fm = FloorMotion.build(camera, grid)
    until = np.full(len(grid.angle_rad), grid.radius_px.size)
    out = floor_motion_nonfloor(
        fm, camera, grid, img0, img1, to_gray(img0), to_gray(img1), relative_motion(pose0, pose1), until,
        threshold=GATE, ray_step=ray_step, sample_step=sample_step,
    )  # fmt: skip
    return grid, fm, out


POSE0 = np.array([0.0, 0.0, 0.0])
POSE1 = np.array([0.03, 0.01, 0.04])  # 3 cm forward, 1 cm left, 2.3 degrees of turn


def test_static_floor_follows_odometry(camera, rng):
    img0 = _render(camera, POSE0, rng=rng)
    img1 = _render(camera, POSE1, rng=rng)
    _, fm, out = _test(camera, POSE0, POSE1, img0, img1)
    tested = np.isfinite(fm.points_m[..., 0]).sum()
    assert out.sum() < 0.002 * tested  # the false-alarm rate of a 0.999 gate, and interpolation


def test_wrong_odometry_is_seen(camera, rng):
    """The same images with the turn left out: the floor no longer follows the step."""
    img0 = _render(camera, POSE0, rng=rng)
    img1 = _render(camera, POSE1, rng=rng)
    _, fm, out = _test(camera, POSE0, np.array([0.03, 0.01, 0.0]), img0, img1)
    tested = np.isfinite(fm.points_m[..., 0]).sum()
    assert out.sum() > 0.05 * tested


def test_floor_coloured_patch_that_moves_is_found(camera, rng):
    """A disc of one tile's colour, 0.24 m across, moved 0.2 m over the other tiles (2 m/s for 0.1 s)."""
    centre0, centre1 = np.array([1.15, 0.75]), np.array([1.33, 0.75])  # inside one B tile
    img0 = _render(camera, POSE0, patch=(centre0, 0.12, TILE_A), rng=rng)
    img1 = _render(camera, POSE1, patch=(centre1, 0.12, TILE_A), rng=rng)
    grid, fm, out = _test(camera, POSE0, POSE1, img0, img1)
    world = fm.points_m.copy()  # robot frame at POSE1 to world
    c, s = np.cos(POSE1[2]), np.sin(POSE1[2])
    wx = POSE1[0] + c * world[..., 0] - s * world[..., 1]
    wy = POSE1[1] + s * world[..., 0] + c * world[..., 1]
    # the patch's leading edge: patch now, B tile before (its inside is the patch in both frames)
    on_patch = (np.hypot(wx - centre1[0], wy - centre1[1]) < 0.1) & (np.hypot(wx - centre0[0], wy - centre0[1]) > 0.14)
    away = np.hypot(wx - centre1[0], wy - centre1[1]) > 0.4
    assert on_patch.sum() >= 5
    assert out[on_patch].mean() > 0.5  # the patch hides the floor that was there
    assert out[away & np.isfinite(wx)].mean() < 0.002


@pytest.mark.parametrize(
    "ray_step, n_rays, centre1",
    [(2, 360, (1.33, 0.75)), (3, 360, (1.33, 0.75)), (5, 360, (1.33, 0.75)), (7, 361, (1.45, 0.0))],
)
def test_ray_step_tests_the_rays_of_a_wide_object(camera, rng, monkeypatch, ray_step, n_rays, centre1):
    """Testing every ``ray_step``-th ray, then the untested rays within a step of a failing one: a moved
    patch wider than a step (10 degrees and more) is tested on every ray the full test finds it on, and found
    there as by the full test; no other ray is tested. The last case has 361 rays (a step does not divide
    them) and the patch across ray 0, where the neighbours wrap round."""
    centre0, centre1 = np.array(centre1) - [0.18, 0.0], np.array(centre1)
    img0 = _render(camera, POSE0, patch=(centre0, 0.12, TILE_A), rng=rng)
    img1 = _render(camera, POSE1, patch=(centre1, 0.12, TILE_A), rng=rng)
    grid, _, full = _test(camera, POSE0, POSE1, img0, img1, n_rays=n_rays)
    calls = []
    residuals = parallax._residuals
    monkeypatch.setattr(parallax, "_residuals", lambda *a: calls.append(np.asarray(a[2])) or residuals(*a))
    _, _, step = _test(camera, POSE0, POSE1, img0, img1, ray_step=ray_step, n_rays=n_rays)
    tested = np.unique(np.concatenate(calls))
    # the patch's rays: through its middle, as seen from the second pose, where the full test fails
    rel = centre1 - POSE1[:2]
    bearing = np.arctan2(rel[1], rel[0]) - POSE1[2]
    half = np.arcsin(0.12 / np.hypot(*rel))
    off = np.abs(np.angle(np.exp(1j * (grid.angle_rad - bearing))))
    patch_rays = np.flatnonzero((off < 0.7 * half) & full.any(axis=1))
    assert patch_rays.size >= 5
    if n_rays == 361:
        assert {0, 360} <= set(np.flatnonzero(off < 0.7 * half))  # the patch lies across ray 0
    assert set(patch_rays) <= set(tested)
    first = np.arange(0, n_rays, ray_step)
    hit = first[step[first].any(axis=1)]
    allowed = set(first) | {int(r + d) % n_rays for r in hit for d in range(1 - ray_step, ray_step)}
    assert set(tested) <= allowed
    assert tested.size < n_rays  # the step saved work
    # found as by the full test (the image noise is estimated from the first pass's rays only)
    assert step[patch_rays].sum() >= 0.9 * full[patch_rays].sum()


def _runs_at_least(mask: np.ndarray, k: int) -> np.ndarray:
    """The samples (R, S) of ``mask`` that lie in a run of at least ``k`` True along their ray."""
    out = np.zeros_like(mask)
    for start in range(mask.shape[1] - k + 1):
        whole = mask[:, start : start + k].all(axis=1)
        out[whole, start : start + k] = True
    return out


@pytest.mark.parametrize("ray_step, sample_step", [(1, 2), (1, 3), (2, 3)])
def test_sample_step_finds_every_run_as_long_as_a_step(camera, rng, monkeypatch, ray_step, sample_step):
    """Testing every ``sample_step``-th sample of a ray, then the samples beside a failing one: with the
    image noise held fixed, every sample marked is one the full test marks, and (on every ray, with
    ``ray_step`` 1) every run of at least ``sample_step`` failing samples of the full test is marked
    whole; a patch moved across tile colours and the wrong turn make such runs. With ``ray_step`` > 1
    a ray whose only failures are short runs off the step does not bring in its neighbours, so there
    only the first property is asserted."""
    monkeypatch.setattr(parallax, "_noise2", lambda e, spread2: 1.5**2)
    centre0, centre1 = np.array([1.15, 0.75]), np.array([1.33, 0.75])
    img0 = _render(camera, POSE0, patch=(centre0, 0.12, TILE_A), rng=rng)
    img1 = _render(camera, POSE1, patch=(centre1, 0.12, TILE_A), rng=rng)
    for pose1 in (POSE1, np.array([0.03, 0.01, 0.0])):  # the step as it was, and with the turn left out
        _, _, full = _test(camera, POSE0, pose1, img0, img1, ray_step=ray_step)
        _, _, step = _test(camera, POSE0, pose1, img0, img1, ray_step=ray_step, sample_step=sample_step)
        runs = _runs_at_least(full, sample_step)
        assert runs.sum() >= 50
        assert not (step & ~full).any()
        if ray_step == 1:
            assert not (runs & ~step).any()
        else:
            assert step.sum() >= 0.8 * full.sum()


@pytest.mark.parametrize("step", [2, 3, 5])
def test_samples_beside_failing_ones(rng, step):
    """The untested samples within a step of a failing one, before each ray's end, in (ray, sample)
    order and once each: both forms against a direct count."""
    from probdet.floor import _parallax_compiled

    out = np.zeros((40, 30), dtype=bool)
    out[:, ::step] = rng.random((40, len(range(0, 30, step)))) < 0.2  # only tested samples fail
    until = rng.integers(0, 36, 40)  # past the rays' 30 samples too (S where none, or more)
    out &= np.arange(30)[None, :] < until[:, None]
    want = [(r, j) for r in range(40) for j in range(min(until[r], 30)) if j % step
            and any(out[r, t] for t in range(max(j - step + 1, 0), min(j + step, 30)))]  # fmt: skip
    forms = [parallax._beside_failing_numpy] + ([_parallax_compiled.beside_failing] if numba_available() else [])
    assert len(want) > 20
    for form in forms:
        rows, cols = form(out, until, step)
        assert list(zip(rows.tolist(), cols.tolist(), strict=True)) == want


def test_ray_step_out_of_range_is_refused(camera, rng):
    img = _render(camera, POSE0, supersample=1)
    with pytest.raises(ValueError, match="ray_step"):
        _test(camera, POSE0, POSE1, img, img, ray_step=0)
    with pytest.raises(InputError, match="motion_ray_step"):
        FloorParams(motion_ray_step=17)
    with pytest.raises(ValueError, match="sample_step"):
        _test(camera, POSE0, POSE1, img, img, sample_step=0)
    with pytest.raises(InputError, match="motion_sample_step"):
        FloorParams(motion_sample_step=17)


def test_shadow_arriving_is_floor(camera, rng):
    """A shadow (the floor's colour scaled by 0.4) that spreads from 0.2 to 0.35 m stays floor.

    (Where a shadow leaves, the floor brightens 2.5 times, beyond ``motion_light_max``, and is not
    floor to the test: the rule is asymmetric, see the module's docstring.)
    """
    img0 = _render(camera, POSE0, shadow=(np.array([1.0, -0.6]), 0.2, 0.4), rng=rng)
    img1 = _render(camera, POSE1, shadow=(np.array([1.0, -0.6]), 0.35, 0.4), rng=rng)
    _, fm, out = _test(camera, POSE0, POSE1, img0, img1)
    tested = np.isfinite(fm.points_m[..., 0]).sum()
    assert out.sum() < 0.002 * tested


def test_front_end_marks_what_the_colour_test_misses(camera, rng):
    """Through the front end the moved floor-coloured patch becomes a boundary; without the test it does not."""
    free = FreeSpace(x=(-1.0, 1.0), y=(-1.0, 1.0))  # both tiles: both are floor colours
    centre0, centre1 = np.array([1.15, 0.75]), np.array([1.33, 0.75])
    frames = [
        Frame(index=0, t=0.0, image=_render(camera, POSE0, patch=(centre0, 0.12, TILE_A), rng=rng), pose=POSE0),
        Frame(index=1, t=0.1, image=_render(camera, POSE1, patch=(centre1, 0.12, TILE_A), rng=rng), pose=POSE1),
    ]
    c, s = np.cos(POSE1[2]), np.sin(POSE1[2])
    to_robot = lambda xy: np.array([[c, s], [-s, c]]) @ (xy - POSE1[:2])  # noqa: E731
    found = {}
    for test in (0.0, 0.999):
        front = FrontEnd(camera, FloorParams(motion_test=test), free, history=3)
        sigma = np.full(360, 8.0)
        for f in frames:
            rec = front.observe(f, sigma)
        uv, on = front.scan(rec.distance, sigma)  # the rays the test changed were scanned again: as a full scan
        np.testing.assert_array_equal(rec.found, on)
        np.testing.assert_array_equal(rec.boundary_uv, uv)
        pts = rec.points_m[rec.found]
        # where the patch is, or was a frame ago (a two-frame test also sees the floor it uncovered)
        near = np.minimum(*(np.hypot(*(pts - to_robot(x)).T) for x in (centre0, centre1))) < 0.15
        found[test] = int(near.sum())
    assert found[0.0] == 0
    assert found[0.999] >= 3


@pytest.mark.parametrize(
    "bad", [{"motion_test": 1.0}, {"motion_test": -0.1}, {"motion_align_px": -1.0}, {"motion_light_max": 0.5}]
)
def test_bad_parameters_are_refused(bad):
    with pytest.raises(InputError, match="motion"):
        FloorParams(**bad)


def test_bilinear_is_exact_on_a_plane_and_clamps_at_the_border():
    """On a plane a + b u + c v the bilinear interpolant is exact, and its slope is (b, c)."""
    v, u = np.mgrid[0:40, 0:50].astype(float)
    img = 3.0 + 0.5 * u - 0.25 * v
    uv = np.array([[10.3, 7.6], [0.0, 0.0], [48.99, 38.5], [60.0, -5.0]])
    got = parallax.bilinear(img, uv)
    clamped = np.clip(uv, 0.0, [49.0, 39.0])
    np.testing.assert_allclose(got, 3.0 + 0.5 * clamped[:, 0] - 0.25 * clamped[:, 1], atol=1e-12)
    g, du, dv = parallax._bilinear_slope(img, uv[:3])
    np.testing.assert_allclose(g, got[:3], atol=1e-12)
    np.testing.assert_allclose(du, 0.5, atol=1e-12)
    np.testing.assert_allclose(dv, -0.25, atol=1e-12)


@pytest.mark.skipif(not numba_available(), reason="numba is not installed: only the numpy form runs")
def test_compiled_residuals_equal_the_numpy_form(camera, rng):
    """The per-sample kernel's compiled twin gives the numpy form's samples, in its order, to rounding."""
    from probdet.floor import _parallax_compiled

    img0 = to_gray(_render(camera, POSE0, rng=rng))
    img1 = to_gray(_render(camera, POSE1, rng=rng))
    grid = RayGrid.build(camera)
    fm = FloorMotion.build(camera, grid)
    until = rng.integers(0, grid.radius_px.size + 1, len(grid.angle_rad)).astype(np.intp)
    for rays, step in ((np.arange(len(grid.angle_rad)), 1), (np.array([0, 7, 8, 100, 359]), 1),
                       (np.arange(len(grid.angle_rad)), 3)):  # fmt: skip
        args = (fm.points_m, until, rays, step, grid.map_u, grid.map_v, relative_motion(POSE0, POSE1),
                parallax._mirror_constants(camera), fm.lo_px, fm.hi_px, img1, img0, 1.07, 0.3, 0.05)  # fmt: skip
        want = parallax._residuals_numpy(*args)
        got = _parallax_compiled.residuals(*args)
        assert want[0].size > (1000 if rays.size > 5 else 20)
        assert set(want[0]) <= set(rays)
        for w, g in zip(want, got, strict=True):
            np.testing.assert_allclose(g, w, rtol=1e-12, atol=1e-9)
        if step > 1:
            assert not (want[1] % step).any()
    # the listed samples' twin (the samples beside failing ones), in the listed order
    rows, cols = np.nonzero(np.arange(grid.radius_px.size)[None, :] < until[:, None])
    pick = rng.permutation(rows.size)[:3000]
    args = (fm.points_m, rows[pick], cols[pick], grid.map_u, grid.map_v, relative_motion(POSE0, POSE1),
            parallax._mirror_constants(camera), fm.lo_px, fm.hi_px, img1, img0, 1.07, 0.3, 0.05)  # fmt: skip
    want = parallax._pair_residuals_numpy(*args)
    got = _parallax_compiled.pair_residuals(*args)
    assert want[0].size > 1000
    for w, g in zip(want, got, strict=True):
        np.testing.assert_allclose(g, w, rtol=1e-12, atol=1e-9)


@pytest.mark.skipif(not numba_available(), reason="numba is not installed: only the numpy form runs")
def test_compiled_marks_equal_the_numpy_form(camera, rng):
    """The gate and the light test's compiled twin set the samples the numpy form sets: a moved patch
    (fails), a shadow spreading (stays floor) and the floor (mostly stays) in one pair of frames."""
    from probdet.floor import _parallax_compiled

    c0, c1 = np.array([1.15, 0.75]), np.array([1.33, 0.75])
    img0 = _render(camera, POSE0, patch=(c0, 0.12, TILE_A), shadow=(np.array([1.0, -0.6]), 0.2, 0.4), rng=rng)
    img1 = _render(camera, POSE1, patch=(c1, 0.12, TILE_A), shadow=(np.array([1.0, -0.6]), 0.35, 0.4), rng=rng)
    grid = RayGrid.build(camera)
    fm = FloorMotion.build(camera, grid)
    until = np.full(len(grid.angle_rad), grid.radius_px.size, dtype=np.intp)
    rays = np.arange(len(grid.angle_rad))
    res = parallax._residuals_numpy(fm.points_m, until, rays, 1, grid.map_u, grid.map_v, relative_motion(POSE0, POSE1),
                                    parallax._mirror_constants(camera), fm.lo_px, fm.hi_px, to_gray(img1),
                                    to_gray(img0), 1.0, 0.3, 0.05)  # fmt: skip
    noise_var = 2.0 * parallax._noise2(res[3], res[4])
    for gain in (1.0, 0.93):  # a frame 7 % darker than the last: k g_{t-1} is what the current one is held to
        want, got = (np.zeros(grid.map_u.shape, dtype=bool) for _ in range(2))
        for form, out in ((parallax._mark_numpy, want), (_parallax_compiled.mark, got)):
            form(*res, grid.map_u, grid.map_v, img1, img0, gain, noise_var, GATE, 1.25, parallax._DARKEST,
                 parallax._SHADE_GATE, out)  # fmt: skip
        assert want.sum() >= 20
        np.testing.assert_array_equal(got, want)
    np.testing.assert_allclose(_parallax_compiled.flat_median(res[3], res[4]),
                               parallax._flat_median_numpy(res[3], res[4]), rtol=1e-12)  # fmt: skip


@pytest.mark.skipif(not numba_available(), reason="numba is not installed: only the numpy form runs")
def test_compiled_median_is_exact(rng):
    """The compiled noise median (a histogram, then one bin sorted) is np.median of the flat samples'
    e^2 exactly: odd and even counts, ties, both middle ranks in one bin or in two, residuals past the
    histogram's last bin, and no flat sample."""
    from probdet.floor import _parallax_compiled

    cases = [
        (rng.normal(0.0, 2.0, 5001), rng.uniform(0.0, 2.0, 5001)),  # about half flat, either parity
        (rng.normal(0.0, 2.0, 5000), np.zeros(5000)),  # even: the two middle ranks
        (np.round(rng.normal(0.0, 3.0, 4000)), np.zeros(4000)),  # whole grey levels: ties across bins
        (rng.uniform(60.0, 300.0, 999) * rng.choice([-1.0, 1.0], 999), np.zeros(999)),  # past the last bin
        (np.array([0.0, 1.0]), np.zeros(2)),  # the two middle values in different bins
        (np.array([3.0]), np.zeros(1)),
        (rng.normal(0.0, 2.0, 50), np.full(50, 5.0)),  # no flat sample
        (np.array([1.0, 2.0, np.inf, 3.0, 6e17]), np.zeros(5)),  # past any bin, and past int64 when binned
        (np.array([1.0, np.nan, 2.0]), np.zeros(3)),  # NaN: NaN, as np.median
        (np.array([1.0, np.nan, 2.0]), np.array([0.0, 5.0, 0.0])),  # a steep NaN is not counted
    ]
    for e, spread2 in cases:
        got = _parallax_compiled.flat_median(e, spread2)
        want = parallax._flat_median_numpy(e, spread2)
        assert got[1] == want[1]
        np.testing.assert_equal(got[0], want[0])


@pytest.mark.parametrize("true_scale", [0.97, 1.0, 1.03])
def test_the_floor_reads_the_translation_scale_of_the_step(camera, rng, true_scale):
    """The odometry reports 3 cm forward and 1 cm left with a turn; the robot moved ``true_scale`` times that
    translation. The floor's texture reads the scale to within 1.5 % (with 1.5 grey levels of noise), and within
    three of its own sigma."""
    reported = np.array([0.03, 0.01, 0.02])
    moved = np.array([true_scale * reported[0], true_scale * reported[1], reported[2]])
    img0, img1 = _render(camera, POSE0, rng=rng), _render(camera, POSE0 + moved, rng=rng)
    grid = RayGrid.build(camera, n_rays=360)
    until = np.full(len(grid.angle_rad), grid.radius_px.size)
    delta, var = floor_scale.floor_translation_error(
        FloorMotion.build(camera, grid), camera, grid, to_gray(img0), to_gray(img1),
        relative_motion(POSE0, POSE0 + reported), until, threshold=GATE, sample_step=2,
    )  # fmt: skip
    err = delta - (true_scale - 1.0)
    assert abs(err) < 0.015 and abs(err) < 3.0 * np.sqrt(var) and np.sqrt(var) < 0.01, (delta, var)


def test_a_floor_without_texture_or_a_step_without_translation_reads_nothing(camera, rng):
    grid = RayGrid.build(camera, n_rays=360)
    fm = FloorMotion.build(camera, grid)
    until = np.full(len(grid.angle_rad), grid.radius_px.size)
    plain = np.full((int(round(2 * camera.cy)), int(round(2 * camera.cx))), 128, dtype=np.uint8)
    noisy = [np.clip(plain + rng.normal(0.0, 1.5, plain.shape), 0, 255).astype(np.uint8) for _ in range(2)]
    step = relative_motion(POSE0, np.array([0.03, 0.0, 0.0]))
    assert floor_scale.floor_translation_error(fm, camera, grid, *noisy, step, until, threshold=GATE) is None
    img = to_gray(_render(camera, POSE0, rng=rng))
    turn = relative_motion(POSE0, np.array([0.0, 0.0, 0.05]))
    assert floor_scale.floor_translation_error(fm, camera, grid, img, img, turn, until, threshold=GATE) is None
