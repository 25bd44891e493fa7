import numpy as np
import pytest

from probdet.errors import InputError
from probdet.floor import FloorColours, RayGrid, floor_distance, free_space_pixels, scan_boundary, ward_floor_colours


def _exact_paper_clustering(x, T_D, T_N):
    """Literal eqs. 6-8 on every datum (O(N^3)), the reference for small sets."""
    clusters = [[i] for i in range(len(x))]
    reps = []

    def d(members):
        pts = x[members]
        return np.linalg.norm(pts - pts.mean(0), axis=1).sum()

    def D(a, b):
        return d(a + b) - d(a) - d(b)

    while clusters:
        if len(clusters) == 1:
            if len(clusters[0]) > T_N:
                reps.append(clusters[0])
            break
        best = min((D(a, b), i, j) for i, a in enumerate(clusters) for j, b in enumerate(clusters) if i < j)
        if best[0] > T_D:
            reps += [c for c in clusters if len(c) > T_N]
            break
        _, i, j = best
        k = clusters[i] + clusters[j]
        clusters = [c for n, c in enumerate(clusters) if n not in (i, j)]
        if not clusters or min(D(k, c) for c in clusters) > T_D:
            if len(k) > T_N:
                reps.append(k)
        else:
            clusters.append(k)
    return sorted(tuple(x[r].mean(0).round(6)) for r in reps)


def test_ward_matches_literal_equations_on_a_small_set(rng):
    centres = np.array([[40.0, 50.0, 60.0], [120.0, 110.0, 100.0], [200.0, 30.0, 90.0]])
    x = np.vstack([c + rng.uniform(-6, 6, (14, 3)) for c in centres] + [rng.uniform(0, 255, (3, 3))])
    x = np.round(x / 1.5) * 1.5 + 0.25  # distinct grid cells: no pooling on this small set
    ref = _exact_paper_clustering(x, T_D=300.0, T_N=10)
    fc = ward_floor_colours(x, T_D=300.0, T_N=10, max_initial=200)
    got = sorted(tuple(m.round(6)) for m in fc.mean)
    assert len(ref) == 3
    np.testing.assert_allclose(np.array(got), np.array(ref), atol=1e-6)


def test_ward_stopping_rule_drops_small_clusters(rng):
    big = rng.normal([30, 30, 30], 3.0, (400, 3))
    # merging these 6 into the big cluster costs about 2*6*400/406 * 346 = 4090 > T_D (eq. 7),
    # while |C| = 6 <= T_N (eq. 8): they leave the merging and are not a representative colour
    small = rng.normal([230, 230, 230], 1.0, (6, 3))
    fc = ward_floor_colours(np.vstack([big, small]), T_D=2000.0, T_N=10)
    assert fc.mean.shape == (1, 3)
    np.testing.assert_allclose(fc.mean[0], [30, 30, 30], atol=1.0)
    # with a larger T_D the same data merge into one cluster whose mean is pulled toward them
    merged = ward_floor_colours(np.vstack([big, small]), T_D=5000.0, T_N=10)
    assert merged.mean.shape == (1, 3) and merged.mean[0, 0] > 32.0
    assert fc.size[0] >= 390


def test_ward_raises_when_nothing_is_representative():
    with pytest.raises(InputError, match="no representative colour"):
        ward_floor_colours(np.array([[0.0, 0, 0], [255.0, 255, 255]]), T_D=1.0, T_N=10)


def test_ward_handles_thousands_of_pixels_quickly(rng):
    import time

    x = np.vstack([rng.normal([100, 110, 120], 4, (3000, 3)), rng.normal([140, 110, 90], 4, (2000, 3))])
    t0 = time.perf_counter()
    fc = ward_floor_colours(x, T_D=18000.0, T_N=10)
    assert time.perf_counter() - t0 < 5.0  # generous: the benchmark measures the real figure
    assert 1 <= len(fc.mean) <= 4


def test_floor_distance_is_eq9_mahalanobis():
    from probdet.floor import FloorColours

    cov = np.diag([4.0, 9.0, 16.0])
    fc = FloorColours(mean=np.array([[10.0, 20, 30]]), cov_inv=np.linalg.inv(cov)[None], size=np.array([50]))
    px = np.array([[12.0, 20, 30], [10, 23, 30], [10, 20, 26]])
    np.testing.assert_allclose(floor_distance(px, fc), [1.0, 1.0, 1.0], atol=1e-5)


def test_scan_boundary_finds_first_run_of_p(camera):
    grid = RayGrid.build(camera, n_rays=8)
    S = len(grid.radius_px)
    dist = np.zeros((8, S))
    dist[0, 10] = 9  # a single non-floor sample: not a boundary with p = 3
    dist[0, 30:] = 9
    dist[1, 5:7] = 9  # run of 2 only
    dist[2, 40:43] = 9  # run of exactly 3
    b = scan_boundary(dist, np.full(8, 5.0), grid, p=3)
    np.testing.assert_allclose(b.radius_px[:3], grid.radius_px[[30, 0, 40]][[0, 1, 2]] * [1, np.nan, 1])
    assert list(b.found) == [True, False, True] + [False] * 5
    # a higher threshold sees floor everywhere
    assert not scan_boundary(dist, 10.0, grid, p=3).found.any()


def test_boundary_on_a_synthetic_image(camera):
    """A floor disc of known radius per bearing inside a differently coloured surround."""
    h, w = 240, 320
    v, u = np.mgrid[0:h, 0:w]
    ang = np.arctan2(v - camera.cy, u - camera.cx)
    r = np.hypot(u - camera.cx, v - camera.cy)
    r_edge = 60 + 25 * np.cos(3 * ang)
    img = np.where((r < r_edge)[..., None], np.uint8([90, 100, 110]), np.uint8([30, 160, 200])).astype(np.uint8)
    grid = RayGrid.build(camera)
    from probdet.floor import FloorColours

    fc = FloorColours(mean=np.array([[90.0, 100, 110]]), cov_inv=np.eye(3)[None] / 16.0, size=np.array([99]))
    dist = floor_distance(grid.sample(img), fc)
    b = scan_boundary(dist, 4.0, grid, p=3)
    expected = 60 + 25 * np.cos(3 * grid.angle_rad)
    assert b.found.all()
    assert np.max(np.abs(b.radius_px - expected)) <= 1.5


def test_free_space_pixels_project_inside_rectangle(camera):
    mask = free_space_pixels(camera, (-0.5, 0.5), (-1.0, 1.0), (240, 320))
    v, u = np.nonzero(mask)
    pts = camera.floor_point(np.stack([u, v], 1).astype(float)).points_robot_m
    assert mask.sum() > 1000
    assert np.all(np.abs(pts[:, 0]) <= 0.5 + 1e-9) and np.all(np.abs(pts[:, 1]) <= 1.0 + 1e-9)


def _two_colour_floor():
    cov = np.array([[36.0, 5, 0], [5, 25, 3], [0, 3, 49]])
    return FloorColours(
        mean=np.array([[90.0, 100, 110], [40, 60, 30]]),
        cov_inv=np.stack([np.linalg.inv(cov), np.linalg.inv(2 * cov)]),
        size=np.array([60, 40]),
    )


def test_distance_codes_agree_with_eq9_to_one_step(rng):
    from probdet.floor import FloorDistanceTable

    fc = _two_colour_floor()
    table = FloorDistanceTable.build(fc, d_max=16.0)
    px = rng.integers(0, 256, size=(5000, 3)).astype(np.uint8)
    exact_cell = floor_distance((px >> 1).astype(float) * 2 + 0.5, fc)  # the cell-centre value
    packed = np.concatenate([px, np.zeros((len(px), 1), np.uint8)], axis=1).view("<u4")[:, 0]
    np.testing.assert_array_equal(table.index_packed(packed), table.index(px))
    codes = table.code_lookup_packed(packed)
    step = 1.0 / table.code_scale
    for sigma in (3.0, 5.25, 8.0):
        non_floor = codes >= table.threshold_codes(sigma)
        # a code decision differs from the exact one only within a code step of the threshold
        assert np.all(exact_cell[non_floor] >= sigma - 1e-3)
        assert np.all(exact_cell[~non_floor] < sigma + step + 1e-3)
    # beyond d_max everything saturates: non-floor for every threshold up to it
    far = exact_cell > 16.0
    assert far.any() and np.all(codes[far] == 255)
    np.testing.assert_allclose(table.lookup(px), exact_cell, rtol=2e-3, atol=2e-3)  # float16 table


@pytest.mark.parametrize("shift", [1, 2])
def test_a_lazy_table_fills_the_blocks_it_meets_with_the_eager_values(rng, shift):
    from probdet.floor import FloorDistanceTable
    from probdet.floor.lighting import FloorLight, lit_floor_distance

    fc = _two_colour_floor()
    light = FloorLight(lit_floor=True)

    def lit(c, f):
        return lit_floor_distance(c, f, light, sigma_start=4.0)

    eager = FloorDistanceTable.build(fc, shift=shift, d_max=8.0, distance=lit)
    lazy = FloorDistanceTable.build(fc, shift=shift, d_max=8.0, distance=lit, lazy=True)
    assert not lazy.known.any()
    one = np.array([[200, 3, 77]], dtype=np.uint8)
    lazy.lookup(one)
    # one colour fills its block of 8^3 cells, the block whose cells share the colour's top bits
    filled = np.flatnonzero(lazy.known)
    assert filled.size == 512
    bits = 8 - shift
    q = np.stack([filled >> (2 * bits), (filled >> bits) & ((1 << bits) - 1), filled & ((1 << bits) - 1)], axis=1)
    np.testing.assert_array_equal(q >> 3, np.broadcast_to((one[0].astype(int) >> shift) >> 3, q.shape))
    px = rng.integers(0, 256, size=(300, 3)).astype(np.uint8)
    packed = np.concatenate([px, np.zeros((len(px), 1), np.uint8)], axis=1).view("<u4")[:, 0]
    np.testing.assert_array_equal(lazy.code_lookup_packed(packed), eager.code_lookup_packed(packed))
    np.testing.assert_array_equal(lazy.lookup(px), eager.lookup(px))
    assert 0 < lazy.known.mean() < 1
    lazy.complete()  # every cell as the eager build has it, bit for bit
    assert lazy.known.all()
    np.testing.assert_array_equal(lazy.codes, eager.codes)
    np.testing.assert_array_equal(lazy.table, eager.table)


def test_threshold_codes_refuse_nan():
    from probdet.floor import FloorDistanceTable

    table = FloorDistanceTable.build(_two_colour_floor(), shift=3)
    with pytest.raises(InputError, match="finite"):
        table.threshold_codes(np.array([3.0, np.nan]))
    with pytest.raises(InputError, match="d_max"):
        FloorDistanceTable.build(_two_colour_floor(), d_max=0.0)
    with pytest.raises(InputError, match="shift"):
        FloorDistanceTable.build(_two_colour_floor(), shift=5, lazy=True)


def test_packed_samples_are_the_colour_samples(camera, rng):
    grid = RayGrid.build(camera)
    img = rng.integers(0, 256, size=(camera.height, camera.width, 3)).astype(np.uint8)
    colour = grid.sample(img)
    packed = grid.sample_packed(img)
    assert packed.shape == colour.shape[:2] and packed.dtype == np.dtype("<u4")
    for k in range(3):
        np.testing.assert_array_equal((packed >> (8 * k)) & 0xFF, colour[..., k])


def test_ray_pixels_lie_on_their_rays(camera):
    grid = RayGrid.build(camera)
    rays = np.array([0, 45, 90, 359])
    uv = grid.pixel(rays, np.array([30.0, 40.0, np.nan, 50.0]))
    np.testing.assert_allclose(uv[0], [camera.cx + 30.0, camera.cy], atol=1e-12)
    assert np.all(np.isnan(uv[2]))
    r = np.hypot(uv[[0, 1, 3], 0] - camera.cx, uv[[0, 1, 3], 1] - camera.cy)
    np.testing.assert_allclose(r, [30.0, 40.0, 50.0], atol=1e-12)


def test_window_rays_is_the_first_gap_inside_the_half_width(rng):
    from probdet.floor import window_rays

    r = np.concatenate([rng.uniform(0.2, 400.0, 300), [np.inf, np.nan]])
    for n_rays, window in ((360, 15.0), (720, 7.0), (90, 41.0)):
        got = window_rays(r, window, n_rays)
        step = 2 * np.pi / n_rays
        # brute force: ray j is reached while the gap before it starts within (window / 2) / r [rad]
        want = [max([1] + [j for j in range(1, n_rays) if (j - 1) * step < window / 2 / max(x, 1.0)]) for x in r]
        np.testing.assert_array_equal(got, want)
    windows = rng.choice([7.0, 15.0, 21.0], size=r.size)
    each = [window_rays(x, w, 360) for x, w in zip(r, windows, strict=True)]
    np.testing.assert_array_equal(window_rays(r, windows, 360), each)


def test_a_windows_pixels_spread_over_its_half_width_over_the_radius():
    # the physics window_rays uses: the bearings of a square window's pixels at image radius r spread as
    # evenly as over (w / 2) / r (the uniform spread of the same standard deviation), not atan((w / 2) / r)
    h = 7.5
    a, b = np.meshgrid(np.linspace(-h, h, 301), np.linspace(-h, h, 301))
    for r in (40.0, 80.0, 200.0):
        for phi in (0.0, np.pi / 8, np.pi / 4):
            d = np.arctan2(r * np.sin(phi) + b, r * np.cos(phi) + a) - phi
            half = np.sqrt(3.0) * d.std()
            assert abs(half - h / r) < 0.015 * h / r
            assert abs(half - h / r) < abs(half - np.arctan(h / r))
