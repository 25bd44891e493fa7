"""The compiled per-point kernels against the numpy forms they replace (probdet._compiled)."""

import numpy as np
import pytest

from probdet import _compiled
from probdet.detectors import make_detector
from probdet.detectors.frontend import circular_range_min
from probdet.detectors.probabilistic import floor_covariance
from probdet.errors import InputError
from probdet.floor import FreeSpace
from probdet.odometry import apply_eq12, eq12_jacobians
from probdet.tracking import lk_covariance, window_tensor

pytestmark = pytest.mark.skipif(not _compiled.AVAILABLE, reason="numba is not installed")


def _points_and_tensors(camera, rng, n=300):
    """Floor points over the annulus, their pixels, and gradient matrices from edges to corners."""
    rng_m = rng.uniform(0.5, 4.5, n)
    ang = rng.uniform(-np.pi, np.pi, n)
    pts = np.stack([rng_m * np.cos(ang), rng_m * np.sin(ang)], axis=1)
    uv = camera.project(pts)
    a, c = rng.uniform(0, 5e4, n), rng.uniform(0, 5e4, n)
    b = rng.uniform(-1, 1, n) * np.sqrt(a * c)  # positive semi-definite, some nearly singular
    tensor = np.stack([a, b, c], axis=1)
    tensor[:5] = [[3e4, 0.0, 0.0], [0.0, 0.0, 2e4], [1e4, 1e4, 1e4], [0.0, 0.0, 0.0], [5.0, 0.0, 5.0]]
    return pts, uv, tensor


def test_window_tensor_equals_the_numpy_form_inside_and_at_the_edges(rng, monkeypatch):
    gray = rng.integers(0, 256, size=(60, 80)).astype(np.uint8)
    uv = np.concatenate([rng.uniform(-5, 85, (200, 2)) * [1, 0.75], [[40.0, 30.0], [np.nan, 3.0]]])
    for window in (3, 7, 15, 21):
        fast = window_tensor(gray, uv, window)
        monkeypatch.setattr(_compiled, "AVAILABLE", False)
        slow = window_tensor(gray, uv, window)
        monkeypatch.setattr(_compiled, "AVAILABLE", True)
        np.testing.assert_allclose(fast, slow, rtol=1e-12, atol=1e-9)
    sizes = np.where(np.arange(uv.shape[0]) % 3 == 0, 7, 15)  # a window per point
    mixed = window_tensor(gray, uv, sizes)
    for size in (7, 15):
        np.testing.assert_array_equal(mixed[sizes == size], window_tensor(gray, uv[sizes == size], size))
    monkeypatch.setattr(_compiled, "AVAILABLE", False)
    np.testing.assert_allclose(window_tensor(gray, uv, sizes), mixed, rtol=1e-12, atol=1e-9)


def test_measurement_covariance_equals_floor_and_lk_covariance(camera, rng):
    pts, uv, tensor = _points_and_tensors(camera, rng)
    fb = rng.uniform(0, 0.8, pts.shape[0])
    fb[::7] = np.nan  # not computed: no inflation
    for power in (0.0, 1.0, 2.0):
        for with_tensor, with_fb in ((True, True), (True, False), (False, True), (False, False)):
            out = np.empty((pts.shape[0], 2, 2))
            _compiled.measurement_cov_into(camera.jacobian(pts), uv - (camera.cx, camera.cy),
                                           tensor if with_tensor else np.zeros((0, 3)),
                                           fb if with_fb else np.zeros(0), np.zeros(0), 0.3, 0.7, power, out)
            pix = (lk_covariance(tensor, pixel_sigma=0.3, aperture_power=power)
                   if with_tensor and power > 0 else 0.09 * np.eye(2)[None].repeat(pts.shape[0], 0))
            if with_fb:
                pix = pix + (np.nan_to_num(fb / 1.488) ** 2)[:, None, None] * np.eye(2)
            want = floor_covariance(camera, pts, uv, pixel_sigma=0.3, radial_sigma_px=0.7, pixel_cov=pix)
            np.testing.assert_allclose(out, want, rtol=1e-9, atol=1e-15)


def _static_noise_compiled(det, J, du, tensor, dt, G, S_odo, rim):
    """static_noise_into with the detector's parameters (an empty scale when no point is at the rim)."""
    p = det.params
    out = np.empty(J.shape)
    scale = np.zeros(0) if rim is None or not rim.any() else det._pixel_scale(rim)
    _compiled.static_noise_into(J, np.ascontiguousarray(du), tensor, scale, p.static_jitter_px ** 2 * dt,
                                float(p.motion_jitter), float(p.edge_slide), np.ascontiguousarray(G[:, :, 2]),
                                S_odo, out)
    return out


@pytest.mark.parametrize("config", [{}, {"edge_slide": 0.0}, {"odometry_noise": False}, {"motion_jitter": 0.0}])
def test_static_noise_equals_the_numpy_form(camera, rng, config):
    det = make_detector("probabilistic", camera, config, free_space=FreeSpace((-1, 1), (-1, 1)))
    pts, _, tensor = _points_and_tensors(camera, rng)
    motion = np.array([0.03, -0.004, 0.02])
    _, G = eq12_jacobians(pts, motion)
    S_odo = det.params.odometry.motion_covariance(motion) if det.params.odometry_noise else np.zeros((3, 3))
    J = camera.jacobian(pts)
    du = (J @ (apply_eq12(pts, motion) - pts)[:, :, None])[:, :, 0]
    rim = np.arange(pts.shape[0]) % 3 == 0
    fast = [_static_noise_compiled(det, J, du, tensor, 0.1, G, S_odo, r) for r in (None, rim)]
    slow = [det._static_noise(J, du, tensor, 0.1, G, S_odo, r) for r in (None, rim)]
    for f, s in zip(fast, slow, strict=True):
        np.testing.assert_allclose(f, s, rtol=1e-9, atol=1e-15)
        assert np.all(np.linalg.eigvalsh(f) > 0)
    assert np.all(fast[1][rim, 0, 0] > fast[0][rim, 0, 0]) and np.array_equal(fast[1][~rim], fast[0][~rim])


def test_median_gain_and_its_too_dark_case(rng):
    prev = rng.integers(0, 200, size=(50, 60)).astype(np.uint8)
    cur = np.clip(np.rint(prev * 1.07), 0, 255).astype(np.uint8)
    sample = rng.choice(prev.size, 1200, replace=False).astype(np.intp)
    g0, g1 = prev.reshape(-1)[sample].astype(float), cur.reshape(-1)[sample].astype(float)
    lit = g0 >= 16
    assert _compiled.median_gain(prev, cur, sample, 16.0, 100) == pytest.approx(np.median(g1[lit] / g0[lit]), abs=0)
    assert abs(_compiled.median_gain(prev, cur, sample, 16.0, 100) - 1.07) < 0.01
    assert np.isnan(_compiled.median_gain(prev, cur, sample, 16.0, 5000))


def test_nearest_beside_equals_circular_range_min(rng):
    r = rng.uniform(20, 110, 360)
    half = rng.integers(1, 359, 360).astype(np.intp)
    half[:40] = rng.integers(1, 5, 40)
    out = np.empty(360)
    _compiled.nearest_beside_into(r, half, out)
    i = np.arange(360)
    both = circular_range_min(r, np.concatenate([i + 1, i - half]), np.concatenate([half, half]))
    np.testing.assert_array_equal(out, np.minimum(both[:360], both[360:]))


def test_measurement_covariance_scales_the_tracking_term_only(camera, rng):
    pts, uv, tensor = _points_and_tensors(camera, rng, n=50)
    scale = np.where(np.arange(50) % 2 == 0, 15 / 7, 1.0)
    out = np.empty((50, 2, 2))
    _compiled.measurement_cov_into(camera.jacobian(pts), uv - (camera.cx, camera.cy), tensor, np.zeros(0), scale,
                                   0.3, 0.7, 2.0, out)
    pix = lk_covariance(tensor, pixel_sigma=0.3, aperture_power=2.0) * scale[:, None, None] ** 2
    want = floor_covariance(camera, pts, uv, pixel_sigma=0.3, radial_sigma_px=0.7, pixel_cov=pix)
    np.testing.assert_allclose(out, want, rtol=1e-9, atol=1e-15)


def test_nearest_donor_equals_the_numpy_argmin(rng):
    n, S = 40, 90
    z = rng.normal(0, 2, (n, 2))
    A = rng.normal(0, 0.3, (n, 2, 2))
    Rz = A @ A.transpose(0, 2, 1) + 1e-3 * np.eye(2)
    x = rng.normal(0, 2, (S, 2, 4))
    B = rng.normal(0, 0.3, (S, 2, 4, 4))
    P = B @ B.transpose(0, 1, 3, 2)
    mu = rng.dirichlet([1.0, 1.0], S)
    donors = np.flatnonzero(rng.random(S) < 0.7)
    j, d2 = np.empty(n, dtype=np.intp), np.empty(n)
    _compiled.nearest_donor_into(z, Rz, x, P, mu, donors, j, d2)
    dpos = np.einsum("nj,njk->nk", mu[donors], x[donors, :, :2])
    dcov = np.einsum("nj,njkl->nkl", mu[donors], P[donors, :, :2, :2])
    S2 = Rz[:, None] + dcov[None]
    diff = z[:, None] - dpos[None]
    full = np.einsum("ndi,ndij,ndj->nd", diff, np.linalg.inv(S2), diff)
    np.testing.assert_array_equal(j, np.argmin(full, axis=1))
    np.testing.assert_allclose(d2, full.min(axis=1), rtol=1e-9)
    _compiled.nearest_donor_into(z, Rz, x, P, mu, donors[:0], j, d2)
    assert np.all(j == -1) and np.all(np.isinf(d2))


def test_beside_nearer_equals_the_numpy_form(camera, rng, monkeypatch):
    from probdet.detectors.frontend import FrontEnd
    from probdet.floor import FloorParams

    front = FrontEnd(camera, FloorParams(), FreeSpace((-1, 1), (-1, 1)), history=2)
    n = 360
    r = rng.uniform(camera.r_min_px, camera.r_max_px, n)
    r[100:110] -= 30.0  # a near silhouette
    ang = 2 * np.pi * np.arange(n) / n
    uv = np.stack([camera.cx + r * np.cos(ang), camera.cy + r * np.sin(ang)], axis=1)
    found = rng.random(n) < 0.9
    uv[~found] = np.nan
    for window, jump in ((15, 6.0), (7, 3.0), (41, 1.0)):
        fast = front.beside_nearer(uv, found, window_px=window, jump_px=jump)
        monkeypatch.setattr(_compiled, "AVAILABLE", False)
        slow = front.beside_nearer(uv, found, window_px=window, jump_px=jump)
        monkeypatch.setattr(_compiled, "AVAILABLE", True)
        np.testing.assert_array_equal(fast, slow)
        assert 0 < fast.sum() < found.sum()


def test_camera_kernels_equal_the_numpy_forms(camera, rng, monkeypatch):
    """project, floor_point and jacobian of eq. 10 compiled against their numpy forms, with a mount
    offset, pixels outside the annulus, beyond the horizon and NaN."""
    cam = camera.with_params(mount_x=0.03, mount_y=-0.02)
    rng_m = np.concatenate([rng.uniform(0.0, 8.0, 300), [0.0, 1e3, np.nan]])
    ang = rng.uniform(-np.pi, np.pi, rng_m.size)
    pts = np.stack([rng_m * np.cos(ang), rng_m * np.sin(ang)], axis=1)
    uv = np.concatenate([rng.uniform(-20, 340, (300, 2)) * [1, 0.75], [[cam.cx, cam.cy], [np.nan, 1.0]]])
    fast = cam.project(pts), cam.floor_point(uv), cam.jacobian(pts[:-1])
    monkeypatch.setattr(_compiled, "AVAILABLE", False)
    slow = cam.project(pts), cam.floor_point(uv), cam.jacobian(pts[:-1])
    np.testing.assert_allclose(fast[0], slow[0], rtol=1e-12, atol=1e-9)  # NaN where NaN
    np.testing.assert_array_equal(fast[1].valid, slow[1].valid)
    assert 0 < fast[1].valid.sum() < uv.shape[0]
    np.testing.assert_allclose(fast[1].points_robot_m, slow[1].points_robot_m, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(fast[2], slow[2], rtol=1e-12, atol=1e-9)
    monkeypatch.setattr(_compiled, "AVAILABLE", True)
    with pytest.raises(InputError, match="outside the usable annulus"):
        cam.floor_point(uv, strict=True)


def test_as_pixels_rounds_half_to_even_and_clamps_like_numpy(rng, monkeypatch):
    uv = np.concatenate([rng.uniform(-10, 90, (100, 2)), [[0.5, 1.5], [2.5, -0.5], [np.nan, 79.5],
                                                           [np.inf, -np.inf], [1e30, 59.49]]])
    fast = _compiled.as_pixels(uv, (60, 80))
    monkeypatch.setattr(_compiled, "AVAILABLE", False)
    slow = _compiled.as_pixels(uv, (60, 80))
    for a, b in zip(fast, slow, strict=True):
        assert a.dtype == b.dtype == np.intp
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(np.stack(fast, 1)[-5:], [[0, 2], [2, 0], [0, 59], [79, 0], [79, 59]])


def test_finite_median_skips_nan_and_inf(rng):
    values = rng.normal(size=51)
    values[::5] = np.nan
    values[3] = np.inf
    finite = values[np.isfinite(values)]
    median, count = _compiled.finite_median(values)
    assert count == finite.size and median == np.median(finite)
    median, count = _compiled.finite_median(np.full(4, np.nan))
    assert count == 0 and np.isnan(median)


def test_probabilistic_detector_is_the_same_with_and_without_the_compiled_kernels(tmp_path, monkeypatch):
    """The whole per-frame filter (noise models, IMM cycle) and every other kernel against the numpy
    forms: the same detections, scores and track states over 60 frames of a pass-by."""
    from probdet.detectors import Frame
    from probdet.filters import _compiled as filters_compiled
    from probdet.io.sequence import read_sequence
    from probdet.sim.scenarios import SCENARIOS

    seq = read_sequence(SCENARIOS["table2_pass_robot"](0, tmp_path / "s"))
    frames = [Frame(int(seq.odometry.frame[i]), float(seq.odometry.t[i]), seq.image(i), seq.odometry.pose[i])
              for i in range(60, 120)]
    runs = []
    for available in (True, False):
        monkeypatch.setattr(_compiled, "AVAILABLE", available)
        monkeypatch.setattr(filters_compiled, "AVAILABLE", available)
        det = make_detector("probabilistic", seq.camera, {}, free_space=seq.free_space)
        dets = [[(d.score, d.x_m, d.y_m) for d in det.step(f)] for f in frames]
        runs.append((dets, det.state.x.copy(), det.state.mu.copy(), det.alive.copy()))
    (fast, x_fast, mu_fast, alive_fast), (slow, x_slow, mu_slow, alive_slow) = runs
    assert sum(map(len, fast)) > 5  # the other robot is detected
    assert [len(d) for d in fast] == [len(d) for d in slow]
    np.testing.assert_allclose(np.array(sum(fast, [])), np.array(sum(slow, [])), rtol=1e-9, atol=1e-12)
    assert np.array_equal(alive_fast, alive_slow)
    np.testing.assert_allclose(x_fast[alive_fast], x_slow[alive_fast], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(mu_fast[alive_fast], mu_slow[alive_fast], rtol=1e-9, atol=1e-12)


@pytest.mark.parametrize("config", [{}, {"edge_slide": 0.0, "aperture_power": 0.0}, {"odometry_noise": False}])
def test_filter_inputs_equal_the_numpy_noise_models(camera, rng, config):
    """filter_inputs_into's R and Q against _meas_cov and _models on random tracks: rim and main
    windows, lost tracks (NaN pixels, R = I), unchecked forward-backward errors (NaN)."""
    det = make_detector("probabilistic", camera, config, free_space=FreeSpace((-1, 1), (-1, 1)))
    pts, uv, tensor = _points_and_tensors(camera, rng, n=80)
    n = pts.shape[0]
    x = np.zeros((n, 2, 4))
    x[:, :, :2] = pts[:, None] + rng.normal(0, 0.01, (n, 2, 2))
    x[:, 1, 2:] = rng.normal(0, 0.5, (n, 2))
    mu = rng.dirichlet([1.0, 1.0], n)
    ok = rng.random(n) < 0.8
    z = np.where(ok[:, None], pts + rng.normal(0, 0.02, (n, 2)), 0.0)
    tracked = camera.project(z)
    tracked[~ok] = np.nan
    fb = rng.uniform(0, 0.5, n)
    fb[::5] = np.nan
    rim = np.arange(n) % 4 == 0
    motion, dt = np.array([0.02, -0.003, 0.015]), 1 / 30
    S_odo = det._odometry_cov(motion)
    R, Q = np.empty((n, 2, 2)), np.empty((n, 2, 4, 4))
    p = det.params
    _compiled.filter_inputs_into(x, mu, z, ok, tracked, fb, det._pixel_scale(rim), tensor, det._camera_constants,
                                 motion, S_odo, float(det.pixel_sigma), float(p.aperture_power),
                                 p.static_jitter_px ** 2 * dt, float(p.motion_jitter), float(p.edge_slide),
                                 p.accel_sigma ** 2, dt, 1e-6, R, Q)
    want_R = np.tile(np.eye(2), (n, 1, 1))
    want_R[ok] = det._meas_cov(z[ok], tracked[ok], tensor=tensor[ok], fb_error_px=fb[ok], rim=rim[ok])
    pos = mu[:, 0, None] * x[:, 0, :2] + mu[:, 1, None] * x[:, 1, :2]
    _, _, want_Q = det._models(motion, dt, pos, tensor, rim, S_odo)
    np.testing.assert_allclose(R, want_R, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(Q, want_Q, rtol=1e-9, atol=1e-15)
    assert np.all(np.linalg.eigvalsh(R[ok]) > 0) and np.all(np.linalg.eigvalsh(Q[:, 1]) > 0)
