"""The batched Kalman filter against filterpy's KalmanFilter, filter by filter, and its contracts."""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter
from numpy.testing import assert_allclose

from probdet.errors import InputError
from probdet.filters import BatchKalmanFilter, GaussianState, NotPositiveDefiniteError, predict, update

TOL = {"rtol": 1e-9, "atol": 1e-9}


def _spd(rng: np.random.Generator, shape: tuple[int, ...], d: int, scale: float) -> np.ndarray:
    A = rng.normal(size=shape + (d, d))
    return scale * (A @ np.swapaxes(A, -1, -2) / d + 0.1 * np.eye(d))


def _random_system(rng: np.random.Generator, N: int, n: int, m: int, k: int, per_filter: dict[str, bool]):
    """F near a rotation (bounded growth), SPD Q and R, random H and B; shared or per filter."""

    def lead(name: str) -> tuple[int, ...]:
        return (N,) if per_filter[name] else ()

    q, _ = np.linalg.qr(rng.normal(size=lead("F") + (n, n)))
    F = q + 0.05 * rng.normal(size=lead("F") + (n, n))
    Q = _spd(rng, lead("Q"), n, 0.05)
    H = rng.normal(size=lead("H") + (m, n))
    R = _spd(rng, lead("R"), m, 0.5)
    B = rng.normal(size=lead("B") + (n, k))
    return F, Q, H, R, B


def _row(A: np.ndarray, i: int, N: int, ndim: int) -> np.ndarray:
    return A[i] if A.ndim == ndim + 1 else A


@pytest.mark.parametrize("seed", range(12))
def test_equals_filterpy_filter_by_filter(seed: int) -> None:
    rng = np.random.default_rng(3125 + seed)
    _compare_with_filterpy(rng, int(rng.integers(2, 7)), int(rng.integers(1, 4)))


@pytest.mark.parametrize(("n", "m"), [(5, 4), (6, 5)])
def test_equals_filterpy_with_large_measurements(n: int, m: int) -> None:
    """m = 4 is the largest explicit batched Cholesky; m = 5 takes the LAPACK path."""
    _compare_with_filterpy(np.random.default_rng(n * 10 + m), n, m)


def _compare_with_filterpy(rng: np.random.Generator, n: int, m: int) -> None:
    k = int(rng.integers(1, 3))
    N = int(rng.integers(1, 9))
    per = {name: bool(rng.integers(2)) for name in "FQHRB"}
    F, Q, H, R, B = _random_system(rng, N, n, m, k, per)
    use_control = bool(rng.integers(2))

    x0 = rng.normal(size=(N, n))
    P0 = _spd(rng, (N,), n, 1.0)
    state = GaussianState(x0, P0)
    refs = []
    for i in range(N):
        f = KalmanFilter(dim_x=n, dim_z=m, dim_u=k)
        f.x = x0[i].reshape(n, 1).copy()
        f.P = P0[i].copy()
        f.F, f.Q = _row(F, i, N, 2).copy(), _row(Q, i, N, 2).copy()
        f.H, f.R = _row(H, i, N, 2).copy(), _row(R, i, N, 2).copy()
        f.B = _row(B, i, N, 2).copy()
        refs.append(f)

    for _ in range(40):
        u = rng.normal(size=(N, k)) if use_control else None
        state = predict(state, F, Q, B if use_control else None, u)
        for i, f in enumerate(refs):
            f.predict(u=None if u is None else u[i].reshape(k, 1))
            assert_allclose(state.x[i], f.x.ravel(), **TOL)
            assert_allclose(state.P[i], 0.5 * (f.P + f.P.T), **TOL)

        mask = rng.random(N) < 0.7
        z = rng.normal(size=(N, m)) * 2.0
        z[~mask] = np.nan
        state, res = update(state, z, H, R, mask=mask)
        for i, f in enumerate(refs):
            if mask[i]:
                f.update(z[i].reshape(m, 1), R=f.R)
                assert_allclose(res.y[i], f.y.ravel(), **TOL)
                assert_allclose(res.S[i], 0.5 * (f.S + f.S.T), **TOL)
                assert_allclose(res.K[i], f.K, **TOL)
                assert_allclose(res.log_likelihood[i], f.log_likelihood, **TOL)
                assert_allclose(res.mahalanobis[i], f.mahalanobis, **TOL)
                assert_allclose(res.d2[i], f.mahalanobis**2, **TOL)
            else:
                f.update(None)
                assert np.isnan(res.y[i]).all() and np.isnan(res.d2[i]) and np.isnan(res.log_likelihood[i])
            assert_allclose(state.x[i], f.x.ravel(), **TOL)
            assert_allclose(state.P[i], 0.5 * (f.P + f.P.T), **TOL)
        assert_allclose(state.P, np.swapaxes(state.P, 1, 2), rtol=0, atol=0)  # exactly symmetric


def test_stateful_wrapper_equals_filterpy() -> None:
    rng = np.random.default_rng(77)
    N, n, m = 5, 4, 2
    kf = BatchKalmanFilter(dim_x=n, dim_z=m, N=N)
    dt = 0.1
    kf.F = np.array([[1, 0, dt, 0], [0, 1, 0, dt], [0, 0, 1, 0], [0, 0, 0, 1.0]])
    kf.Q = 0.01 * np.eye(n)
    kf.H = np.eye(m, n)
    kf.R = 0.2 * np.eye(m)
    kf.P = np.tile(3.0 * np.eye(n), (N, 1, 1))
    refs = []
    for _ in range(N):
        f = KalmanFilter(dim_x=n, dim_z=m)
        f.F, f.Q, f.H, f.R, f.P = kf.F.copy(), kf.Q.copy(), kf.H.copy(), kf.R.copy(), 3.0 * np.eye(n)
        refs.append(f)
    for _ in range(25):
        kf.predict()
        z = rng.normal(size=(N, m))
        kf.update(z)
        for i, f in enumerate(refs):
            f.predict()
            assert_allclose(kf.x_prior[i], f.x_prior.ravel(), **TOL)
            f.update(z[i])
            assert_allclose(kf.x[i], f.x.ravel(), **TOL)
            assert_allclose(kf.P_post[i], 0.5 * (f.P_post + f.P_post.T), **TOL)
            assert_allclose(kf.log_likelihood[i], f.log_likelihood, **TOL)
            assert_allclose(kf.likelihood[i], f.likelihood, **TOL)
            assert_allclose(kf.mahalanobis[i], f.mahalanobis, **TOL)
            assert_allclose(kf.y[i], f.y.ravel(), **TOL)


def test_scalar_closed_form() -> None:
    """x+ = x + P/(P+R) (z - x), P+ = P R / (P + R), log-likelihood of N(z - x; 0, P + R)."""
    x, P, R, z = 0.3, 2.0, 0.5, 1.7
    post, res = update(GaussianState([[x]], [[[P]]]), np.array([z]), np.eye(1), np.array([[R]]))
    assert_allclose(post.x[0, 0], x + P / (P + R) * (z - x), rtol=1e-14)
    assert_allclose(post.P[0, 0, 0], P * R / (P + R), rtol=1e-14)
    s = P + R
    assert_allclose(res.log_likelihood[0], -0.5 * ((z - x) ** 2 / s + np.log(2 * np.pi * s)), rtol=1e-14)


@pytest.mark.parametrize("N", [0, 1, 7])
def test_batch_cardinality_and_inputs_untouched(N: int) -> None:
    rng = np.random.default_rng(12)
    x = rng.normal(size=(N, 3))
    P = _spd(rng, (N,), 3, 1.0)
    s = GaussianState(x.copy(), P.copy())
    F = np.eye(3) + 0.1 * rng.normal(size=(3, 3))
    s1 = predict(s, F, 0.1 * np.eye(3))
    s2, res = update(s1, rng.normal(size=(N, 2)), rng.normal(size=(2, 3)), np.eye(2))
    assert s2.x.shape == (N, 3) and s2.P.shape == (N, 3, 3)
    assert res.y.shape == (N, 2) and res.S.shape == (N, 2, 2) and res.K.shape == (N, 3, 2)
    assert res.d2.shape == (N,) and res.log_likelihood.shape == (N,)
    assert np.array_equal(s.x, x) and np.array_equal(s.P, P)  # pure: inputs unchanged


def test_predict_mask_keeps_state() -> None:
    rng = np.random.default_rng(5)
    s = GaussianState(rng.normal(size=(4, 2)), np.tile(np.eye(2), (4, 1, 1)))
    mask = np.array([True, False, True, False])
    s1 = predict(s, 2.0 * np.eye(2), np.eye(2), mask=mask)
    assert np.array_equal(s1.x[~mask], s.x[~mask]) and np.array_equal(s1.P[~mask], s.P[~mask])
    assert_allclose(s1.x[mask], 2.0 * s.x[mask])
    assert_allclose(s1.P[mask], np.tile(5.0 * np.eye(2), (2, 1, 1)))


def test_masked_update_reports_S_and_keeps_prior() -> None:
    rng = np.random.default_rng(9)
    s = GaussianState(rng.normal(size=(3, 2)), np.tile(np.eye(2), (3, 1, 1)))
    H, R = np.eye(2), 0.5 * np.eye(2)
    post, res = update(s, np.full((3, 2), np.inf), H, R, mask=np.zeros(3, dtype=bool))
    assert np.array_equal(post.x, s.x) and np.array_equal(post.P, s.P)
    assert_allclose(res.S, np.tile(1.5 * np.eye(2), (3, 1, 1)))
    assert np.isnan(res.mahalanobis).all()


def test_bad_inputs_raise() -> None:
    s = GaussianState(np.zeros((2, 2)), np.tile(np.eye(2), (2, 1, 1)))
    with pytest.raises(InputError, match="F must have shape"):
        predict(s, np.eye(3), np.eye(2))
    with pytest.raises(InputError, match="u was given without B"):
        predict(s, np.eye(2), np.eye(2), None, np.zeros(1))
    with pytest.raises(InputError, match="z must have shape"):
        update(s, np.zeros((3, 1)), np.eye(1, 2), np.eye(1))
    with pytest.raises(InputError, match="non-finite value in row 1"):
        update(s, np.array([[0.0], [np.nan]]), np.eye(1, 2), np.eye(1))
    with pytest.raises(InputError, match="mask must be a bool array"):
        update(s, np.zeros((2, 1)), np.eye(1, 2), np.eye(1), mask=np.array([1, 0]))
    with pytest.raises(InputError, match="P must have shape"):
        GaussianState(np.zeros((2, 2)), np.zeros((2, 3, 3)))
    R_bad = np.array([[[1.0]], [[-5.0]]])
    with pytest.raises(NotPositiveDefiniteError, match=r"filter \(1,\)"):
        update(s, np.zeros((2, 1)), np.eye(1, 2), R_bad)
