"""The filterpy-friendly front: one track by default, filterpy's single-track shapes, and the
measurement hooks of an extended filter, each held to filterpy on single tracks (to 1e-10)."""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.kalman import ExtendedKalmanFilter, KalmanFilter
from numpy.testing import assert_allclose

from probdet.errors import InputError
from probdet.filters import (
    BatchIMMEstimator,
    BatchKalmanFilter,
    GaussianState,
    IMMState,
    backend,
    imm_predict,
    imm_step,
    imm_update,
    update,
)

TOL = {"rtol": 1e-10, "atol": 1e-12}
BACKENDS = ["numpy", pytest.param("numba", marks=pytest.mark.skipif(backend() != "numba", reason="no numba"))]
DT = 0.1
F4 = np.array([[1, 0, DT, 0], [0, 1, 0, DT], [0, 0, 1, 0], [0, 0, 0, 1.0]])
Q4 = 0.01 * np.diag([DT**3, DT**3, DT, DT]) + 1e-6 * np.eye(4)


def wrap(a: np.ndarray) -> np.ndarray:
    return np.remainder(a + np.pi, 2.0 * np.pi) - np.pi


def range_bearing(x: np.ndarray) -> np.ndarray:
    """(K, 4) states [px, py, vx, vy] to (K, 2) [range, bearing]: the radar's h(x)."""
    return np.stack([np.hypot(x[:, 0], x[:, 1]), np.arctan2(x[:, 1], x[:, 0])], axis=1)


def range_bearing_jacobian(x: np.ndarray) -> np.ndarray:
    px, py = x[:, 0], x[:, 1]
    r2 = px * px + py * py
    r = np.sqrt(r2)
    H = np.zeros((x.shape[0], 2, 4))
    H[:, 0, 0], H[:, 0, 1] = px / r, py / r
    H[:, 1, 0], H[:, 1, 1] = -py / r2, px / r2
    return H


def residual(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    y = a - b
    y[..., 1] = wrap(y[..., 1])
    return y


def test_one_filter_by_default_with_filterpys_shapes() -> None:
    kf = BatchKalmanFilter(dim_x=2, dim_z=1)
    assert kf.N == 1 and kf.x.shape == (1, 2) and kf.P.shape == (1, 2, 2)
    kf.x = np.array([[1.0], [2.0]])  # a column, as filterpy
    assert_allclose(kf.x, [[1.0, 2.0]])
    kf.x = np.array([3.0, 4.0])
    kf.P = 5.0 * np.eye(2)
    kf.P *= 2.0  # in place, as filterpy users write it
    assert_allclose(kf.P, [10.0 * np.eye(2)])
    kf.H, kf.R = np.array([[1.0, 0.0]]), 0.5
    for z in (1.0, np.array([1.0]), np.array([[1.0]])):
        kf.update(z)
        assert kf.y.shape == (1, 1)
    with pytest.raises(InputError, match=r"z must have shape \(N, dim_z\) = \(1, 1\)"):
        kf.update(np.array([1.0, 2.0]))  # two numbers are not one measurement of dim_z = 1
    with pytest.raises(InputError, match="x must have shape"):
        kf.x = np.zeros(3)
    fleet = BatchKalmanFilter(dim_x=2, dim_z=1, N=4)
    fleet.x = np.array([1.0, 0.0])  # every filter starts alike
    assert_allclose(fleet.x, np.tile([1.0, 0.0], (4, 1)))


@pytest.mark.parametrize("path", BACKENDS)
def test_single_track_equals_filterpy(path: str) -> None:
    """Constant velocity in 1-D, scalar measurements, some skipped with update(None)."""
    rng = np.random.default_rng(3)
    F = np.array([[1.0, DT], [0.0, 1.0]])
    ours = BatchKalmanFilter(dim_x=2, dim_z=1, backend=path)
    ref = KalmanFilter(dim_x=2, dim_z=1)
    for f in (ours, ref):
        f.x = np.array([[0.5], [1.0]])
        f.F, f.H, f.Q = F.copy(), np.array([[1.0, 0.0]]), 0.02 * np.eye(2)
        f.P *= 4.0
    ours.R, ref.R = 0.3, 0.3
    for k in range(40):
        ours.predict()
        ref.predict()
        z = None if k % 7 == 3 else float(0.1 * k + rng.normal(0.0, 0.5))
        ours.update(z)
        ref.update(z)
        assert_allclose(ours.x[0], ref.x.ravel(), **TOL)
        assert_allclose(ours.P[0], 0.5 * (ref.P + ref.P.T), **TOL)
        if z is not None:
            assert_allclose(ours.y[0], ref.y.ravel(), **TOL)
            assert_allclose(ours.log_likelihood[0], ref.log_likelihood, **TOL)
            assert_allclose(ours.K[0], ref.K, **TOL)
        else:
            assert np.isnan(ours.y).all()


@pytest.mark.parametrize("path", BACKENDS)
def test_extended_filter_equals_filterpy_ekf(path: str) -> None:
    """A range-bearing radar around the origin (the bearing crosses +-pi, so the residual wraps)
    on five tracks at once, each against its own filterpy ExtendedKalmanFilter."""
    rng = np.random.default_rng(11)
    N = 5
    kf = BatchKalmanFilter(dim_x=4, dim_z=2, N=N, backend=path)
    kf.F, kf.Q, kf.R = F4, Q4, np.diag([0.05**2, 0.02**2])
    start = np.column_stack([rng.uniform(-6, -3, N), rng.uniform(-0.5, 0.5, N), rng.normal(0, 0.3, (N, 2))])
    kf.x = start
    kf.P = np.diag([0.5, 0.5, 0.3, 0.3])
    refs = []
    for i in range(N):
        e = ExtendedKalmanFilter(dim_x=4, dim_z=2)
        e.x, e.F, e.Q, e.R, e.P = start[i].reshape(4, 1).copy(), F4.copy(), Q4.copy(), kf.R.copy(), kf.P[i].copy()
        refs.append(e)
    truth = start.copy()
    crossed = False
    for _ in range(30):
        truth = truth @ F4.T
        z = range_bearing(truth) + rng.normal(0.0, [0.05, 0.02], (N, 2))
        z[:, 1] = wrap(z[:, 1])
        kf.predict()
        kf.update(z, H=range_bearing_jacobian, h=range_bearing, residual_z=residual)
        crossed |= bool(np.any(np.abs(z[:, 1]) > 3.0))
        for i, e in enumerate(refs):
            e.predict()
            e.update(
                z[i].reshape(2, 1),
                lambda x: range_bearing_jacobian(x.T)[0],
                lambda x: range_bearing(x.T).T,
                residual=residual_column,
            )
            assert_allclose(kf.x[i], e.x.ravel(), **TOL)
            assert_allclose(kf.P[i], 0.5 * (e.P + e.P.T), **TOL)
            assert_allclose(kf.y[i], e.y.ravel(), **TOL)
    assert crossed  # the tracks are near the negative x axis: the bearing's residual did wrap
    assert np.all(np.abs(kf.y[:, 1]) < 0.5)


def residual_column(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """filterpy's column form of :func:`residual`."""
    return residual(a.T, b.T).T


def test_hooks_default_to_the_linear_update() -> None:
    rng = np.random.default_rng(5)
    s = GaussianState(rng.normal(size=(6, 4)), np.tile(np.eye(4), (6, 1, 1)))
    H = rng.normal(size=(2, 4))
    z = rng.normal(size=(6, 2))
    mask = np.array([True, False, True, True, False, True])
    lin, rl = update(s, z, H, 0.1 * np.eye(2), mask=mask)
    ext, re = update(s, z, lambda x: H, 0.1 * np.eye(2), mask=mask, h=lambda x: x @ H.T, residual_z=np.subtract)
    assert_allclose(ext.x, lin.x, **TOL)
    assert_allclose(ext.P, lin.P, **TOL)
    assert_allclose(re.d2, rl.d2, **TOL)  # NaN where masked in both
    with pytest.raises(InputError, match=r"h\(x\) must return the predicted measurements of shape \(6, 2\)"):
        update(s, z, H, 0.1 * np.eye(2), h=lambda x: x[:, :1])


@pytest.mark.parametrize("path", BACKENDS)
def test_extended_imm_update_is_each_models_extended_update(path: str) -> None:
    """imm_update with hooks: each model's state is the extended update of its own prior, and the
    model probabilities are cbar_j N(y_j; 0, S_j) normalised (computed here from those updates)."""
    rng = np.random.default_rng(8)
    N, M = 7, 2
    x = np.column_stack([rng.uniform(-5, -2, N), rng.normal(0, 1, N), rng.normal(0, 0.5, (N, 2))])
    s = IMMState.broadcast(np.zeros(4), np.diag([0.2, 0.2, 0.5, 0.5]), np.array([0.6, 0.4]), N=N)
    s = IMMState(s.x + x[:, None], s.P, s.mu)
    F = np.stack([np.diag([1.0, 1.0, 0.0, 0.0]), F4])
    T = np.array([[0.9, 0.1], [0.2, 0.8]])
    prior = imm_predict(s, F, np.stack([1e-4 * np.eye(4), Q4]), T, backend=path)
    z = range_bearing(x) + rng.normal(0.0, 0.05, (N, 2))
    R = np.diag([0.1**2, 0.05**2])
    mask = np.arange(N) != 2
    post, res = imm_update(
        prior, z, range_bearing_jacobian, R, mask=mask, h=range_bearing, residual_z=residual, backend=path
    )
    step, _ = imm_step(
        s,
        F,
        np.stack([1e-4 * np.eye(4), Q4]),
        T,
        z,
        range_bearing_jacobian,
        R,
        mask=mask,
        h=range_bearing,
        residual_z=residual,
        backend=path,
    )
    assert_allclose(step.x, post.x, **TOL)
    ll = np.empty((N, M))
    for j in range(M):
        one, r = update(
            GaussianState(prior.x[:, j], prior.P[:, j]),
            z,
            range_bearing_jacobian,
            R,
            mask=mask,
            h=range_bearing,
            residual_z=residual,
            backend="numpy",
        )
        assert_allclose(post.x[:, j], one.x, **TOL)
        assert_allclose(post.P[:, j], one.P, **TOL)
        ll[:, j] = r.log_likelihood
    w = prior.mu * np.exp(ll)
    assert_allclose(post.mu[mask], (w / w.sum(1, keepdims=True))[mask], **TOL)
    assert_allclose(post.mu[~mask], prior.mu[~mask], **TOL)
    assert np.isnan(res.d2[2]).all()
    fs = [BatchKalmanFilter(4, 2, N=N, backend=path) for _ in range(M)]
    for j, f in enumerate(fs):
        f.x, f.P, f.F, f.R = s.x[:, j], s.P[:, j], F[j], R
        f.Q = 1e-4 * np.eye(4) if j == 0 else Q4
    est = BatchIMMEstimator(fs, mu=np.array([0.6, 0.4]), M=T)
    est.predict()
    est.update(z, mask=mask, H=range_bearing_jacobian, h=range_bearing, residual_z=residual)
    assert_allclose(est.mu, post.mu, **TOL)
    assert_allclose(fs[1].x, post.x[:, 1], **TOL)
