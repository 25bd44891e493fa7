import numpy as np
import pytest

from probdet.detectors.grouping import group_points
from probdet.detectors.paper import classify_ce
from probdet.odometry import relative_motion


def test_ce_accepts_static_points_and_rejects_moved_ones(camera, rng):
    pose0, pose1 = np.array([0.0, 0.0, 0.0]), np.array([0.12, 0.01, 0.05])
    motion = relative_motion(pose0, pose1)
    R = rng.uniform(0.5, 3.0, 50)
    a = rng.uniform(-np.pi, np.pi, 50)
    p_old = np.stack([R * np.cos(a), R * np.sin(a)], 1)
    c, s = np.cos(motion[2]), np.sin(motion[2])
    p_new = p_old @ np.array([[c, -s], [s, c]]).T + motion[:2]
    moved = p_new.copy()
    moved[:10] += np.array([0.3, -0.2])  # ten points moved on their own
    static, valid, err, _ = classify_ce(camera, camera.project(p_old), camera.project(moved), motion, 0.1)
    assert valid.all()
    assert not static[:10].any() and static[10:].all()
    np.testing.assert_allclose(err[10:], 0.0, atol=1e-9)
    np.testing.assert_allclose(err[:10], np.hypot(0.3, 0.2), atol=1e-9)


def test_ce_zero_odometry_identical_points_are_static(camera):
    uv = camera.project(np.array([[1.0, 0.5], [-2.0, 1.0]]))
    static, valid, _, _ = classify_ce(camera, uv, uv, np.zeros(3), 1e-6)
    assert static.all() and valid.all()


def test_ce_invalid_outside_annulus(camera):
    uv = np.array([[camera.cx + 2.0, camera.cy], [np.nan, np.nan]])
    static, valid, err, _ = classify_ce(camera, uv, uv, np.zeros(3), 0.1)
    assert not valid.any() and not static.any() and np.isnan(err).all()


def test_grouping_on_known_bearings():
    deg = np.array([0, 5, 9, 30, 45, 52, 175, -178, -100])
    rng_m = np.array([2.0, 1.5, 2.5, 1.0, 3.0, 2.0, 1.0, 1.2, 4.0])
    pts = np.stack([rng_m * np.cos(np.radians(deg)), rng_m * np.sin(np.radians(deg))], 1)
    dets = group_points(pts, np.linspace(0.1, 0.9, 9), max_gap_rad=np.radians(10))
    got = sorted((round(float(np.degrees(d.bearing_rad)), 1), round(d.range_m, 9), d.score) for d in dets)
    # groups: {0,5,9} -> mean 4.67 deg, nearest 1.5 m; {30}; {45, 52}; {175, -178} across the seam; {-100}
    assert len(got) == 5
    assert (4.7, 1.5) in [g[:2] for g in got]
    seam = [g for g in got if abs(g[0]) > 170][0]
    assert abs(abs(seam[0]) - 178.5) < 0.1 and seam[1] == 1.0
    assert dict((g[0], g[2]) for g in got)[4.7] == np.linspace(0.1, 0.9, 9)[2]
    assert group_points(np.zeros((0, 2)), np.zeros(0), max_gap_rad=0.1) == []


def test_grouping_min_points():
    pts = np.array([[1.0, 0.0], [1.0, 0.01], [0.0, 1.0]])
    dets = group_points(pts, np.ones(3), max_gap_rad=np.radians(10), min_points=2)
    assert len(dets) == 1 and abs(dets[0].bearing_rad) < 0.01


def test_grouping_matches_a_union_find_reference(rng, reference_groups):
    for trial in range(200):
        n = int(rng.integers(1, 40))
        cluster = rng.integers(0, 4, size=n)  # a few clumps plus spread, across the seam too
        bearing = rng.uniform(-np.pi, np.pi, size=4)[cluster] + rng.normal(0, 0.15, size=n)
        rng_m = rng.uniform(0.5, 4.0, size=n)
        pts = np.stack([rng_m * np.cos(bearing), rng_m * np.sin(bearing)], axis=1)
        scores = rng.uniform(size=n)
        min_points = int(rng.integers(1, 3))
        got = group_points(pts, scores, max_gap_rad=np.radians(10), min_points=min_points)
        ref = reference_groups(pts, scores, max_gap_rad=np.radians(10), min_points=min_points)
        assert len(got) == len(ref), trial
        for d, (mean, near, best) in zip(got, ref, strict=True):
            assert abs(np.angle(np.exp(1j * (d.bearing_rad - mean)))) < 1e-9
            assert d.range_m == pytest.approx(near) and d.score == pytest.approx(best)
            assert np.hypot(d.x_m, d.y_m) == pytest.approx(near)


def test_circular_range_min_matches_brute_force(rng):
    from probdet.detectors.frontend import circular_range_min

    for n in (1, 2, 7, 360):
        v = rng.normal(size=n)
        start = rng.integers(-2 * n, 2 * n, size=200)
        length = rng.integers(1, n + 1, size=200)
        want = [min(v[(s + k) % n] for k in range(L)) for s, L in zip(start, length, strict=True)]
        np.testing.assert_array_equal(circular_range_min(v, start, length), want)


def test_beside_nearer_flags_windows_beside_a_nearer_boundary(camera, rng):
    from probdet.detectors.frontend import FrontEnd
    from probdet.floor import FloorParams

    class Free:
        x, y = (0.3, 0.8), (-0.3, 0.3)

    fe = FrontEnd(camera, FloorParams(), Free, history=2)
    ang = np.radians(np.arange(360))
    for _ in range(20):
        r = rng.uniform(camera.r_min_px, camera.r_max_px, size=360)
        r[rng.uniform(size=360) < 0.3] = np.nan  # no boundary on some rays
        found = np.isfinite(r)
        uv = np.stack([camera.cx + r * np.cos(ang), camera.cy + r * np.sin(ang)], axis=1)
        got = fe.beside_nearer(uv, found, window_px=15, jump_px=6.0)
        # reference: each ray against every ray within the window's angular half-width
        rr = np.where(found, r, camera.r_max_px)
        half = np.ceil(np.degrees(7.5 / rr))
        want = np.zeros(360, dtype=bool)
        for k in range(360):
            d = np.abs((np.arange(360) - k + 180) % 360 - 180)
            beside = (d >= 1) & (d <= half[k])
            want[k] = found[k] and rr[k] - rr[beside].min() > 6.0
        np.testing.assert_array_equal(got, want)


def test_ce_resolution_aware_tolerance(camera):
    """With epsilon_px the tolerance is at least that many pixels' radial footprint at the point."""
    far = np.array([[3.4, 0.0], [0.8, 0.0]])
    uv_old = camera.project(far)
    uv_new = uv_old + np.array([1.2, 0.0])  # 1.2 px along the ray (image u is radial here)
    zero = np.zeros(3)
    mpp, _ = camera.metres_per_pixel(np.hypot(*far.T))
    assert 1.2 * mpp[0] > 0.10 > 1.2 * mpp[1]  # far: beyond a 10 cm epsilon; near: inside it
    static0, *_ = classify_ce(camera, uv_old, uv_new, zero, 0.10)
    static1, *_ = classify_ce(camera, uv_old, uv_new, zero, 0.10, epsilon_px=1.5)
    np.testing.assert_array_equal(static0, [False, True])
    np.testing.assert_array_equal(static1, [True, True])
    static2, *_ = classify_ce(camera, uv_old, uv_new, zero, 0.10, epsilon_px=1.0)
    assert not static2[0]  # 1.2 px is more than one pixel's footprint


def _settle(camera, params, frames):
    """One synthetic ray, scanned and classified over ``frames``: floor (eq. 9 distance 2) up to
    radius 60 px, then a floor-like base band (distance 5.8, inside sigma_start) to 64 px, then the
    obstacle (distance 20). A boundary at the band's foot is the true one and satisfies the CE; one
    farther out lies on the obstacle above the floor and fails it (its parallax is not eq. 12's).
    Returns the ray's sigma and boundary radius after every frame."""
    from probdet.detectors.paper import next_sigma
    from probdet.floor import RayGrid, scan_boundary

    grid = RayGrid.build(camera, n_rays=1)
    dist = np.full((1, grid.radius_px.size), 2.0)
    dist[0, grid.radius_px >= 60] = 5.8
    dist[0, grid.radius_px >= 64] = 20.0
    true_r = grid.radius_px[grid.radius_px >= 60][0]
    sigma, out = np.array([params.sigma_start]), []
    for _ in range(frames):
        r = scan_boundary(dist, sigma, grid, p=3).radius_px[0]
        failed = np.array([r != true_r])
        relocated = None
        if failed[0]:  # re-detection with sigma - dsigma on the ray, checked with the CE again
            r2 = scan_boundary(dist, np.maximum(sigma - params.dsigma, params.sigma_min), grid, p=3).radius_px[0]
            if r2 == true_r:
                r = r2
            relocated = np.array([r2 == true_r]) if not params.lower_moving else None
        sigma = next_sigma(sigma, failed, ~failed, params, relocated=relocated)
        out.append((float(sigma[0]), float(r)))
    return out, float(true_r)


def test_high_starting_thresholds_settle_to_the_true_boundary(camera):
    """Section 3.2.2: "first uses high thresholds and detects the boundary that is a little larger
    than the true boundary. Moving and confirming the CE refine the threshold of each direction
    where the floor boundary point classified as a moving obstacle is located"."""
    from probdet.detectors.paper import PaperParams

    p = PaperParams(sigma_start=8.0, dsigma=0.5, sigma_recover=0.01, lower_moving=True)
    hist, true_r = _settle(camera, p, 12)
    # sigma 8 .. 6 sees past the band (distance 5.8 < sigma): m and m' fail four times, sigma steps down
    assert [h for h in hist[:4]] == [(s, hist[0][1]) for s in (7.5, 7.0, 6.5, 6.0)] and hist[0][1] != true_r
    assert hist[4] == (5.5, true_r)  # fifth frame: m' at sigma 5.5 passes, m relocated there
    assert all(h[1] == true_r for h in hist[5:])  # settled: every later point is at the boundary
    assert all(5.5 < h[0] <= 5.6 for h in hist[5:])  # and sigma only creeps back (sigma_recover)
    # the earlier rule (only relocated rays keep the lower sigma) never gets there from 2 dsigma away
    old, _ = _settle(camera, PaperParams(sigma_start=8.0, dsigma=0.5, lower_moving=False), 12)
    assert all(h == (8.0, old[0][1]) for h in old) and old[0][1] != true_r


def test_next_sigma_floor_and_recovery():
    from probdet.detectors.paper import PaperParams, next_sigma

    p = PaperParams(sigma_start=8.0, sigma_min=3.0, dsigma=0.5, sigma_recover=0.25, lower_moving=True)
    s = next_sigma(
        np.array([3.2, 7.9, 5.0, 4.0]), np.array([True, False, False, False]), np.array([False, True, False, True]), p
    )
    np.testing.assert_allclose(s, [3.0, 8.0, 5.0, 4.25])  # floor, cap, untouched, recovery


def test_chained_thresholds_advance_along_frames_dt_apart():
    """Step 8 of docs/paper-method.md: with ``chained`` a frame's thresholds and points come only from
    the frames dt, 2 dt, ... before it (the paper's processing loop), so disturbing the frames between
    leaves one chain's thresholds unchanged; the one-array rule lets every frame move them."""
    from probdet.detectors.base import Frame, make_detector
    from probdet.sim.motion import simulate_odometry
    from probdet.sim.render import make_rays, render_frame
    from probdet.sim.scenarios import paper_conditions
    from probdet.sim.simulation import streams, true_poses

    sim = paper_conditions(0)
    n, step = 32, 10  # 30 fps, dt 0.33 s: chains of frames 10 apart
    rs = streams(sim.name, sim.seed)
    poses = true_poses(sim)[:n]
    odo = simulate_odometry(poses, sim.odometry, rs["odometry"])
    rays = make_rays(sim.camera)
    t = sim.times()[:n]
    images = [
        render_frame(
            rays, sim.scene, poses[k], float(t[k]), gain_bgr=sim.sensor.gain(t[k]), noise_sigma=2.0, rng=rs["pixels"]
        )
        for k in range(n)
    ]
    noise = np.random.default_rng(7)
    disturbed = [
        im if k % step == 0 else np.clip(im + noise.normal(0, 6, im.shape), 0, 255).astype(np.uint8)
        for k, im in enumerate(images)
    ]

    def states(imgs, chained):
        det = make_detector(
            "paper", sim.camera, {"chained": chained, "lower_moving": True, "dt_s": 0.33}, free_space=sim.free_space
        )
        out = []
        for k in range(n):
            det.step(Frame(index=k, t=float(t[k]), image=imgs[k], pose=odo[k]))
            out.append(det.sigma.copy())
        return out

    a, b = states(images, True), states(disturbed, True)
    chain0 = [k for k in range(n) if k % step == 0]
    assert any((a[k] < 8.0).any() for k in chain0)  # the chain's thresholds do move
    for k in chain0:
        np.testing.assert_array_equal(a[k], b[k])
    assert any(not np.array_equal(a[k], b[k]) for k in range(n) if k % step)
    flat_a, flat_b = states(images, False), states(disturbed, False)
    assert any(not np.array_equal(flat_a[k], flat_b[k]) for k in chain0)


def test_the_history_span_is_checked_once_when_it_first_fills():
    """A burst of frames later in a run is the input's, not a history too short for dt_s."""
    from pathlib import Path

    from probdet.detectors.base import Frame, make_detector
    from probdet.errors import InputError
    from probdet.floor import FreeSpace
    from probdet.io.camera_file import load_camera

    cam = load_camera(Path(__file__).resolve().parents[2] / "models" / "cameras" / "default.yaml")
    img = np.full((cam.height, cam.width, 3), 128, np.uint8)
    t = np.concatenate([np.arange(30) / 30.0, 1.0 + 0.002 * np.arange(20), 1.05 + np.arange(10) / 30.0])
    det = make_detector("paper", cam, {"history": 12}, free_space=FreeSpace((-0.5, 0.5), (-1.0, 1.0)))
    for i, ti in enumerate(t):
        det.step(Frame(index=i, t=float(ti), image=img, pose=np.zeros(3)))  # the burst at 1.0 s passes
    short = make_detector("paper", cam, {"history": 3}, free_space=FreeSpace((-0.5, 0.5), (-1.0, 1.0)))
    with pytest.raises(InputError, match="frame 2: the detector's history of 3 frames spans 0.067 s"):
        for i, ti in enumerate(t):
            short.step(Frame(index=i, t=float(ti), image=img, pose=np.zeros(3)))
