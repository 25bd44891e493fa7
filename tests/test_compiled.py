"""The compiled kernels against the numpy forms they replace, each form called by name.

Every kernel has one dispatch point beside its numpy form (probdet._jit.twin); these tests call the
compiled twin and the numpy form directly and compare them, without switching anything.
"""

import numpy as np
import pytest

from probdet import _camera_compiled, _tracking_compiled
from probdet._camera_numpy import _floor_point_numpy, _jacobian_numpy, _project_floor_numpy
from probdet._jit import numba_available
from probdet.detectors import _frontend_compiled, _gain_compiled, make_detector
from probdet.detectors.frontend import _beside_nearer_numpy, circular_range_min
from probdet.detectors.gain import MIN_COUNT, MIN_LEVEL, _median_gain_numpy
from probdet.detectors.probabilistic import _noise_compiled, _tracks_compiled, noise
from probdet.detectors.probabilistic.noise import floor_covariance
from probdet.detectors.probabilistic.tracks import _nearest_donor_numpy
from probdet.errors import InputError
from probdet.filters import IMMState
from probdet.floor import FreeSpace
from probdet.odometry import apply_eq12, eq12_jacobians
from probdet.tracking import (
    _as_pixels_numpy,
    _window_moments_numpy,
    _window_tensor_numpy,
    lk_covariance,
    window_moments,
    window_tensor,
)

pytestmark = pytest.mark.skipif(not numba_available(), reason="numba is not installed: only the numpy forms run")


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


def test_each_dispatch_point_runs_the_compiled_twin():
    """With Numba, every kernel's dispatch point (chosen once, at import) is the compiled twin."""
    import probdet.camera as camera_mod
    import probdet.detectors.frontend as frontend_mod
    import probdet.detectors.gain as gain_mod
    import probdet.detectors.probabilistic.tracks as tracks_mod
    import probdet.floor.lighting as lighting_mod
    import probdet.floor.parallax as parallax_mod
    import probdet.tracking as tracking_mod
    from probdet.floor import _lighting_compiled, _parallax_compiled

    assert camera_mod._project_floor is _camera_compiled.project_floor
    assert camera_mod._floor_point is _camera_compiled.floor_point
    assert camera_mod._jacobian is _camera_compiled.jacobian
    assert tracking_mod._window_tensor is _tracking_compiled.window_tensor
    assert tracking_mod._window_moments is _tracking_compiled.window_moments
    assert frontend_mod._beside_nearer is _frontend_compiled.beside_nearer
    assert noise._measurement_cov is _noise_compiled.measurement_cov
    assert noise._filter_noise is _noise_compiled.filter_noise
    assert noise._finite_median is _noise_compiled.finite_median
    assert tracks_mod._nearest_donor is _tracks_compiled.nearest_donor
    assert gain_mod._median_gain is _gain_compiled.median_gain
    assert parallax_mod._residuals is _parallax_compiled.residuals
    assert parallax_mod._mark is _parallax_compiled.mark
    assert parallax_mod._flat_median is _parallax_compiled.flat_median
    assert lighting_mod._clipped_runs is _lighting_compiled.clipped_runs


def test_window_tensor_equals_the_numpy_form_inside_and_at_the_edges(rng):
    gray = rng.integers(0, 256, size=(60, 80)).astype(np.uint8)
    uv = np.concatenate([rng.uniform(-5, 85, (200, 2)) * [1, 0.75], [[40.0, 30.0], [np.nan, 3.0]]])
    for window in (3, 7, 15, 21):
        fast = _tracking_compiled.window_tensor(gray, uv, window)
        slow = _window_tensor_numpy(gray, uv, window)
        np.testing.assert_allclose(fast, slow, rtol=1e-12, atol=1e-9)
    sizes = np.where(np.arange(uv.shape[0]) % 3 == 0, 7, 15)  # a window per point
    mixed = window_tensor(gray, uv, sizes)
    for size in (7, 15):
        np.testing.assert_array_equal(mixed[sizes == size], window_tensor(gray, uv[sizes == size], size))
    np.testing.assert_allclose(_window_tensor_numpy(gray, uv, sizes), mixed, rtol=1e-12, atol=1e-9)


def test_window_moments_equal_the_numpy_form_inside_and_at_the_edges(rng):
    gray = rng.integers(0, 256, size=(60, 80)).astype(np.uint8)
    uv = np.concatenate([rng.uniform(-5, 85, (200, 2)) * [1, 0.75], [[40.0, 30.0], [np.nan, 3.0]]])
    for window in (3, 7, 15):
        fast = _tracking_compiled.window_moments(gray, uv, window)
        slow = _window_moments_numpy(gray, uv, window)
        np.testing.assert_allclose(fast, slow, rtol=1e-9, atol=1e-6)
    sizes = np.where(np.arange(uv.shape[0]) % 3 == 0, 7, 15)
    mixed = window_moments(gray, uv, sizes)
    np.testing.assert_allclose(_window_moments_numpy(gray, uv, sizes), mixed, rtol=1e-9, atol=1e-6)


def test_measurement_covariance_equals_floor_and_lk_covariance(camera, rng):
    pts, uv, tensor = _points_and_tensors(camera, rng)
    fb = rng.uniform(0, 0.8, pts.shape[0])
    fb[::7] = np.nan  # not computed: no inflation
    for power in (0.0, 1.0, 2.0):
        for with_tensor, with_fb in ((True, True), (True, False), (False, True), (False, False)):
            args = (camera, pts, uv, tensor if with_tensor else None, fb if with_fb else None, None, 0.3, 0.7, power)
            out = _noise_compiled.measurement_cov(*args)
            pix = (
                lk_covariance(tensor, pixel_sigma=0.3, aperture_power=power)
                if with_tensor and power > 0
                else 0.09 * np.eye(2)[None].repeat(pts.shape[0], 0)
            )
            if with_fb:
                pix = pix + (np.nan_to_num(fb / 1.488) ** 2)[:, None, None] * np.eye(2)
            want = floor_covariance(camera, pts, uv, pixel_sigma=0.3, radial_sigma_px=0.7, pixel_cov=pix)
            np.testing.assert_allclose(out, want, rtol=1e-9, atol=1e-15)
            np.testing.assert_allclose(noise._measurement_cov_numpy(*args), want, rtol=1e-12, atol=1e-18)


def _static_noise_compiled(params, J, du, tensor, dt, G, S_odo, scale):
    """static_noise_into with the detector's parameters (an empty scale when no point is at the rim)."""
    p = params.process
    out = np.empty(J.shape)
    _noise_compiled.static_noise_into(
        J,
        np.ascontiguousarray(du),
        tensor,
        np.zeros(0) if scale is None else scale,
        p.static_jitter_px**2 * dt,
        float(p.motion_jitter),
        float(p.edge_slide),
        np.ascontiguousarray(G[:, :, 2]),
        S_odo,
        out,
    )
    return out


@pytest.mark.parametrize("config", [{}, {"edge_slide": 0.0}, {"odometry_noise": False}, {"motion_jitter": 0.0}])
def test_static_noise_equals_the_numpy_form(camera, rng, config):
    params = make_detector("probabilistic", camera, config, free_space=FreeSpace((-1, 1), (-1, 1))).params
    pts, _, tensor = _points_and_tensors(camera, rng)
    motion = np.array([0.03, -0.004, 0.02])
    _, G = eq12_jacobians(pts, motion)
    S_odo = noise.odometry_covariance(motion, params)
    J = camera.jacobian(pts)
    du = (J @ (apply_eq12(pts, motion) - pts)[:, :, None])[:, :, 0]
    rim = np.arange(pts.shape[0]) % 3 == 0
    scales = (None, noise.pixel_scale(rim, params))
    fast = [_static_noise_compiled(params, J, du, tensor, 0.1, G, S_odo, s) for s in scales]
    slow = [noise.static_noise(J, du, tensor, 0.1, G, S_odo, params.process, s) for s in scales]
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
    fast = _gain_compiled.median_gain(prev, cur, sample, MIN_LEVEL, MIN_COUNT)
    assert fast == pytest.approx(np.median(g1[lit] / g0[lit]), abs=0)
    assert fast == _median_gain_numpy(prev, cur, sample, MIN_LEVEL, MIN_COUNT)
    assert abs(fast - 1.07) < 0.01
    assert np.isnan(_gain_compiled.median_gain(prev, cur, sample, MIN_LEVEL, 5000))
    assert np.isnan(_median_gain_numpy(prev, cur, sample, MIN_LEVEL, 5000))


def test_nearest_beside_equals_circular_range_min(rng):
    r = rng.uniform(20, 110, 360)
    half = rng.integers(1, 359, 360).astype(np.intp)
    half[:40] = rng.integers(1, 5, 40)
    out = np.empty(360)
    _frontend_compiled.nearest_beside_into(r, half, out)
    i = np.arange(360)
    both = circular_range_min(r, np.concatenate([i + 1, i - half]), np.concatenate([half, half]))
    np.testing.assert_array_equal(out, np.minimum(both[:360], both[360:]))


def test_measurement_covariance_scales_the_tracking_term_only(camera, rng):
    pts, uv, tensor = _points_and_tensors(camera, rng, n=50)
    scale = np.where(np.arange(50) % 2 == 0, 15 / 7, 1.0)
    out = _noise_compiled.measurement_cov(camera, pts, uv, tensor, None, scale, 0.3, 0.7, 2.0)
    pix = lk_covariance(tensor, pixel_sigma=0.3, aperture_power=2.0) * scale[:, None, None] ** 2
    want = floor_covariance(camera, pts, uv, pixel_sigma=0.3, radial_sigma_px=0.7, pixel_cov=pix)
    np.testing.assert_allclose(out, want, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(
        noise._measurement_cov_numpy(camera, pts, uv, tensor, None, scale, 0.3, 0.7, 2.0), want, rtol=1e-12, atol=1e-18
    )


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
    j, d2 = _tracks_compiled.nearest_donor(z, Rz, x, P, mu, donors)
    dpos = np.einsum("nj,njk->nk", mu[donors], x[donors, :, :2])
    dcov = np.einsum("nj,njkl->nkl", mu[donors], P[donors, :, :2, :2])
    S2 = Rz[:, None] + dcov[None]
    diff = z[:, None] - dpos[None]
    full = np.einsum("ndi,ndij,ndj->nd", diff, np.linalg.inv(S2), diff)
    np.testing.assert_array_equal(j, np.argmin(full, axis=1))
    np.testing.assert_allclose(d2, full.min(axis=1), rtol=1e-9)
    j_np, d2_np = _nearest_donor_numpy(z, Rz, x, P, mu, donors)
    np.testing.assert_array_equal(j_np, j)
    np.testing.assert_allclose(d2_np, d2, rtol=1e-9)
    j, d2 = _tracks_compiled.nearest_donor(z, Rz, x, P, mu, donors[:0])
    assert np.all(j == -1) and np.all(np.isinf(d2))


def test_beside_nearer_equals_the_numpy_form(camera, rng):
    n = 360
    r = rng.uniform(camera.r_min_px, camera.r_max_px, n)
    r[100:110] -= 30.0  # a near silhouette
    ang = 2 * np.pi * np.arange(n) / n
    uv = np.stack([camera.cx + r * np.cos(ang), camera.cy + r * np.sin(ang)], axis=1)
    found = rng.random(n) < 0.9
    uv[~found] = np.nan
    for window, jump in ((15, 6.0), (7, 3.0), (41, 1.0)):
        fast = _frontend_compiled.beside_nearer(camera, uv, found, window, jump)
        slow = _beside_nearer_numpy(camera, uv, found, window, jump)
        np.testing.assert_array_equal(fast, slow)
        assert 0 < fast.sum() < found.sum()


def test_camera_kernels_equal_the_numpy_forms(camera, rng):
    """project, floor_point and jacobian of eq. 10 compiled against their numpy forms, with a mount
    offset, pixels outside the annulus, beyond the horizon and NaN."""
    cam = camera.with_params(mount_x=0.03, mount_y=-0.02)
    rng_m = np.concatenate([rng.uniform(0.0, 8.0, 300), [0.0, 1e3, np.nan]])
    ang = rng.uniform(-np.pi, np.pi, rng_m.size)
    pts = np.stack([rng_m * np.cos(ang), rng_m * np.sin(ang)], axis=1)
    uv = np.concatenate([rng.uniform(-20, 340, (300, 2)) * [1, 0.75], [[cam.cx, cam.cy], [np.nan, 1.0]]])
    fast = (
        _camera_compiled.project_floor(cam, pts),
        _camera_compiled.floor_point(cam, uv),
        _camera_compiled.jacobian(cam, pts[:-1]),
    )
    slow = _project_floor_numpy(cam, pts), _floor_point_numpy(cam, uv), _jacobian_numpy(cam, pts[:-1])
    np.testing.assert_allclose(fast[0], slow[0], rtol=1e-12, atol=1e-9)  # NaN where NaN
    np.testing.assert_array_equal(fast[1][1], slow[1][1])
    assert 0 < fast[1][1].sum() < uv.shape[0]
    np.testing.assert_allclose(fast[1][0], slow[1][0], rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(fast[2], slow[2], rtol=1e-12, atol=1e-9)
    with pytest.raises(InputError, match="outside the usable annulus"):
        cam.floor_point(uv, strict=True)


def test_as_pixels_rounds_half_to_even_and_clamps_like_numpy(rng):
    uv = np.concatenate(
        [rng.uniform(-10, 90, (100, 2)), [[0.5, 1.5], [2.5, -0.5], [np.nan, 79.5], [np.inf, -np.inf], [1e30, 59.49]]]
    )
    fast = _tracking_compiled.as_pixels(uv, (60, 80))
    slow = _as_pixels_numpy(uv, (60, 80))
    for a, b in zip(fast, slow, strict=True):
        assert a.dtype == b.dtype == np.intp
        np.testing.assert_array_equal(a, b)
    np.testing.assert_array_equal(np.stack(fast, 1)[-5:], [[0, 2], [2, 0], [0, 59], [79, 0], [79, 59]])


def test_finite_median_skips_nan_and_inf(rng):
    values = rng.normal(size=51)
    values[::5] = np.nan
    values[3] = np.inf
    finite = values[np.isfinite(values)]
    for kernel in (_noise_compiled.finite_median, noise._finite_median_numpy):
        median, count = kernel(values)
        assert count == finite.size and median == np.median(finite)
        median, count = kernel(np.full(4, np.nan))
        assert count == 0 and np.isnan(median)


@pytest.mark.parametrize("config", [{}, {"edge_slide": 0.0, "aperture_power": 0.0}, {"odometry_noise": False}])
def test_filter_noise_equals_the_numpy_noise_models(camera, rng, config):
    """The compiled R and Q of one IMM cycle against measurement_covariance and process_noise on random
    tracks: rim and main windows, lost tracks (NaN pixels, R = I), unchecked forward-backward errors (NaN)."""
    params = make_detector("probabilistic", camera, config, free_space=FreeSpace((-1, 1), (-1, 1))).params
    pts, uv, tensor = _points_and_tensors(camera, rng, n=80)
    n = pts.shape[0]
    x = np.zeros((n, 2, 4))
    x[:, :, :2] = pts[:, None] + rng.normal(0, 0.01, (n, 2, 2))
    x[:, 1, 2:] = rng.normal(0, 0.5, (n, 2))
    mu = rng.dirichlet([1.0, 1.0], n)
    state = IMMState(x, np.tile(np.eye(4), (n, 2, 1, 1)), mu)
    ok = rng.random(n) < 0.8
    z = np.where(ok[:, None], pts + rng.normal(0, 0.02, (n, 2)), 0.0)
    tracked = camera.project(z)
    tracked[~ok] = np.nan
    fb = rng.uniform(0, 0.5, n)
    fb[::5] = np.nan
    rim = np.arange(n) % 4 == 0
    motion, dt = np.array([0.02, -0.003, 0.015]), 1 / 30
    args = (
        camera,
        params,
        state,
        z,
        ok,
        tracked,
        fb,
        rim,
        tensor,
        motion,
        noise.odometry_covariance(motion, params),
        dt,
        0.4,
    )
    R, Q = _noise_compiled.filter_noise(*args)
    want_R, want_Q = noise._filter_noise_numpy(*args)
    assert np.array_equal(want_R[~ok], np.tile(np.eye(2), ((~ok).sum(), 1, 1)))
    np.testing.assert_allclose(R, want_R, rtol=1e-9, atol=1e-15)
    np.testing.assert_allclose(Q, want_Q, rtol=1e-9, atol=1e-15)
    assert np.all(np.linalg.eigvalsh(R[ok]) > 0) and np.all(np.linalg.eigvalsh(Q[:, 1]) > 0)


@pytest.mark.parametrize("level", [254, 200, 256])
def test_clipped_runs_equal_the_numpy_form(rng, level):
    """The clipped-run rule in one compiled pass against its numpy form: runs at the rays' ends, runs met by
    a surface, runs with floor after them, single clipped samples, every threshold."""
    from probdet.floor import _lighting_compiled
    from probdet.floor.lighting import _clipped_runs_numpy

    bgr = rng.integers(0, 256, (90, 40, 4), dtype=np.uint8)
    bgr[rng.uniform(size=(90, 40)) < 0.5, :3] = 255  # long clipped runs
    packed = bgr.view("<u4")[..., 0]
    codes = rng.integers(0, 256, (90, 40), dtype=np.uint8)
    thresholds = rng.integers(0, 256, 90, dtype=np.uint8)
    want = _clipped_runs_numpy(codes, packed, thresholds, level)
    got = _lighting_compiled.clipped_runs(codes, packed, thresholds, level)
    np.testing.assert_array_equal(got, want)
    assert (want != codes).any() == (level <= 255)
