"""The batched IMM against filterpy's IMMEstimator (one track, and a batch of independent ones)."""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.kalman import IMMEstimator, KalmanFilter
from numpy.testing import assert_allclose

from probdet.errors import InputError
from probdet.filters import (
    BatchIMMEstimator,
    BatchKalmanFilter,
    GaussianState,
    IMMState,
    combine,
    imm_predict,
    imm_update,
    mixing_probabilities,
    predict,
    update,
)

TOL = {"rtol": 1e-9, "atol": 1e-9}


def _spd(rng: np.random.Generator, shape: tuple[int, ...], d: int, scale: float) -> np.ndarray:
    A = rng.normal(size=shape + (d, d))
    return scale * (A @ np.swapaxes(A, -1, -2) / d + 0.1 * np.eye(d))


def _transition(rng: np.random.Generator, M: int) -> np.ndarray:
    T = rng.dirichlet(np.ones(M), size=M) + 4.0 * np.eye(M)
    return T / T.sum(axis=1, keepdims=True)


def _models(rng: np.random.Generator, lead: tuple[int, ...], M: int, n: int):
    q, _ = np.linalg.qr(rng.normal(size=lead + (M, n, n)))
    F = q + 0.03 * rng.normal(size=lead + (M, n, n))
    Q = _spd(rng, lead + (M,), n, 0.02) * np.logspace(-1, 1, M)[:, None, None]
    return F, Q


def _filterpy_imm(x0, P0, F, Q, H, R, mu0, T):
    fs = []
    for j in range(F.shape[0]):
        f = KalmanFilter(dim_x=x0.shape[-1], dim_z=H.shape[-2])
        f.x = x0[j].reshape(-1, 1).copy()
        f.P = P0[j].copy()
        f.F, f.Q = F[j].copy(), Q[j].copy()
        f.H = (H[j] if H.ndim == 3 else H).copy()
        f.R = (R[j] if R.ndim == 3 else R).copy()
        fs.append(f)
    return IMMEstimator(fs, mu0.copy(), T.copy())


@pytest.mark.parametrize("seed", range(6))
def test_batch_equals_one_filterpy_imm_per_track(seed: int) -> None:
    """Each track its own filterpy IMM, with per-track, per-model F and Q (4-D arrays)."""
    rng = np.random.default_rng(4100 + seed)
    N, M = int(rng.integers(1, 5)), int(rng.integers(2, 4))
    n, m = int(rng.integers(2, 6)), int(rng.integers(1, 4))
    F, Q = _models(rng, (N,), M, n)  # (N, M, n, n)
    H = rng.normal(size=(m, n))
    R = _spd(rng, (), m, 0.3)
    T = _transition(rng, M)
    x0 = rng.normal(size=(N, M, n))
    P0 = _spd(rng, (N, M), n, 1.0)
    mu0 = rng.dirichlet(np.ones(M), size=N)
    state = IMMState(x0, P0, mu0)
    refs = [_filterpy_imm(x0[i], P0[i], F[i], Q[i], H, R, mu0[i], T) for i in range(N)]
    x_true = rng.normal(size=(N, n))

    for _ in range(30):
        state = imm_predict(state, F, Q, T)
        prior = combine(state)
        x_true = (F[:, 0] @ x_true[..., None])[..., 0]
        z = x_true @ H.T + rng.normal(size=(N, m)) * 0.5
        for i, imm in enumerate(refs):
            imm.predict()
            assert_allclose(state.mu[i], imm.cbar, **TOL)
            for j, f in enumerate(imm.filters):
                assert_allclose(state.x[i, j], f.x.ravel(), **TOL)
                assert_allclose(state.P[i, j], f.P, **TOL)
            xs = np.stack([f.x.ravel() for f in imm.filters])  # combination with cbar, independently
            assert_allclose(prior.x[i], imm.cbar @ xs, **TOL)
        state, res = imm_update(state, z, H, R)
        post = combine(state)
        for i, imm in enumerate(refs):
            cbar = imm.cbar.copy()  # filterpy recomputes cbar for the next step inside update
            imm.update(z[i].reshape(m, 1))
            assert_allclose(state.mu[i], imm.mu, **TOL)
            assert_allclose(np.exp(res.log_likelihood[i]), imm.likelihood, **TOL)
            assert_allclose(post.x[i], imm.x.ravel(), **TOL)
            assert_allclose(post.P[i], imm.P, **TOL)
            for j, f in enumerate(imm.filters):
                assert_allclose(state.x[i, j], f.x.ravel(), **TOL)
                assert_allclose(state.P[i, j], 0.5 * (f.P + f.P.T), **TOL)
                assert_allclose(res.y[i, j], f.y.ravel(), **TOL)
            total = np.log(np.sum(cbar * imm.likelihood))
            assert_allclose(res.log_likelihood_mixture[i], total, **TOL)


def test_wrapper_equals_filterpy_on_one_track_with_per_model_H_R() -> None:
    rng = np.random.default_rng(2718)
    M, n, m = 3, 4, 2
    F, Q = _models(rng, (), M, n)
    H = rng.normal(size=(M, m, n))
    R = _spd(rng, (M,), m, 0.4)
    T = _transition(rng, M)
    x0 = rng.normal(size=(M, n))
    P0 = _spd(rng, (M,), n, 1.0)
    mu0 = np.array([0.2, 0.5, 0.3])
    ref = _filterpy_imm(x0, P0, F, Q, H, R, mu0, T)
    fs = []
    for j in range(M):
        f = BatchKalmanFilter(dim_x=n, dim_z=m, N=1)
        f.x, f.P = x0[j][None].copy(), P0[j][None].copy()
        f.F, f.Q, f.H, f.R = F[j], Q[j], H[j], R[j]
        fs.append(f)
    imm = BatchIMMEstimator(fs, mu0, T)
    assert_allclose(imm.x[0], ref.x.ravel(), **TOL)
    for _ in range(60):
        z = rng.normal(size=(1, m))
        imm.predict()
        ref.predict()
        for f, g in zip(imm.filters, ref.filters, strict=True):
            assert_allclose(f.x[0], g.x.ravel(), **TOL)
            assert_allclose(f.P[0], g.P, **TOL)
        imm.update(z)
        ref.update(z.reshape(m, 1))
        assert_allclose(imm.mu[0], ref.mu, **TOL)
        assert_allclose(imm.x[0], ref.x.ravel(), **TOL)
        assert_allclose(imm.P[0], ref.P, **TOL)
        assert_allclose(imm.likelihood[0], ref.likelihood, **TOL)
        assert_allclose(imm.omega[0], ref.omega, **TOL)
        assert_allclose(imm.cbar[0], ref.cbar, **TOL)


def test_identical_models_reduce_to_one_kalman_filter() -> None:
    """M copies of one model: mu only follows the Markov chain, the combination is the Kalman filter."""
    rng = np.random.default_rng(31)
    N, M, n, m = 6, 3, 3, 2
    F = np.eye(n) + 0.1 * rng.normal(size=(n, n))
    Q, R, H = 0.1 * np.eye(n), 0.2 * np.eye(m), rng.normal(size=(m, n))
    kf = GaussianState(rng.normal(size=(N, n)), np.tile(np.eye(n), (N, 1, 1)))
    s = IMMState(np.repeat(kf.x[:, None], M, 1), np.repeat(kf.P[:, None], M, 1), np.full((N, M), 1 / M))
    T = _transition(rng, M)
    mu = np.full((N, M), 1 / M)
    for _ in range(15):
        z = rng.normal(size=(N, m))
        kf, _ = update(predict(kf, F, Q), z, H, R)
        s, _ = imm_update(imm_predict(s, F, Q, T), z, H, R)
        c = combine(s)
        assert_allclose(c.x, kf.x, rtol=1e-10, atol=1e-12)
        assert_allclose(c.P, kf.P, rtol=1e-10, atol=1e-12)
        mu = mu @ T  # equal likelihoods carry no evidence
        assert_allclose(s.mu, mu, atol=1e-12)


def test_mask_keeps_priors_and_predicted_probabilities() -> None:
    rng = np.random.default_rng(8)
    N, M, n = 5, 2, 2
    F = np.stack([np.eye(n), np.array([[1.0, 1.0], [0.0, 1.0]])])
    Q = np.stack([1e-3 * np.eye(n), 0.1 * np.eye(n)])
    T = np.array([[0.9, 0.1], [0.2, 0.8]])
    s = IMMState(rng.normal(size=(N, M, n)), np.tile(np.eye(n), (N, M, 1, 1)), rng.dirichlet([1, 1], N))
    prior = imm_predict(s, F, Q, T)
    assert_allclose(prior.mu, s.mu @ T, atol=1e-15)
    mask = np.array([True, False, True, False, True])
    z = rng.normal(size=(N, 1))
    z[~mask] = np.nan
    post, res = imm_update(prior, z, np.eye(1, n), np.eye(1), mask=mask)
    assert np.array_equal(post.x[~mask], prior.x[~mask]) and np.array_equal(post.mu[~mask], prior.mu[~mask])
    assert np.isnan(res.log_likelihood_mixture[~mask]).all() and np.isnan(res.d2[~mask]).all()
    full, _ = imm_update(take_rows(prior, mask), z[mask], np.eye(1, n), np.eye(1))
    assert_allclose(post.x[mask], full.x, rtol=0, atol=0)
    assert_allclose(post.mu[mask], full.mu, rtol=0, atol=0)
    assert_allclose(post.mu.sum(1), 1.0, atol=1e-14)
    kept = imm_predict(s, F, Q, T, mask=~mask)
    assert np.array_equal(kept.x[mask], s.x[mask]) and np.array_equal(kept.mu[mask], s.mu[mask])


def take_rows(s: IMMState, rows: np.ndarray) -> IMMState:
    return IMMState(s.x[rows], s.P[rows], s.mu[rows])


def test_mixing_with_an_impossible_model_and_bad_inputs() -> None:
    cbar, omega = mixing_probabilities(np.array([[1.0, 0.0]]), np.eye(2))
    assert_allclose(cbar, [[1.0, 0.0]])
    assert_allclose(omega[0], np.eye(2))  # model 1 (probability 0) keeps its own estimate
    with pytest.raises(InputError, match="rows summing to 1"):
        mixing_probabilities(np.array([[0.5, 0.5]]), np.array([[0.5, 0.6], [0.5, 0.5]]))
    s = IMMState.broadcast(np.zeros(2), np.eye(2), np.array([1.0, 1.0]), N=3)
    with pytest.raises(InputError, match="F must have shape"):
        imm_predict(s, np.zeros((3, 2, 2)), np.eye(2), np.eye(2))  # 3-D F is per model (M=2)
    with pytest.raises(InputError, match="H must have shape"):
        imm_update(s, np.zeros((3, 1)), np.zeros((2, 1, 2)), np.eye(1))  # 3-D H is per track (N=3)


def test_no_switching_predicts_each_model_on_its_own() -> None:
    """With the identity transition (no switching) mixing is a no-op: each model is predicted from
    its own posterior and the predicted probabilities are the posterior ones."""
    rng = np.random.default_rng(7)
    N, M, n = 5, 2, 4
    A = rng.normal(size=(N, M, n, n))
    state = IMMState(rng.normal(size=(N, M, n)), A @ np.swapaxes(A, -1, -2) + np.eye(n), np.array([[0.3, 0.7]] * N))
    F = np.stack([np.eye(n), np.eye(n) + 0.1 * rng.normal(size=(n, n))])
    Q = np.stack([0.01 * np.eye(n), 0.1 * np.eye(n)])
    prior = imm_predict(state, F, Q, np.eye(M))
    for j in range(M):
        np.testing.assert_allclose(prior.x[:, j], state.x[:, j] @ F[j].T, rtol=1e-12, atol=1e-12)
        want = F[j] @ state.P[:, j] @ F[j].T + Q[j]
        np.testing.assert_allclose(prior.P[:, j], want, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(prior.mu, state.mu)
    # the general mixing path with a transition that is the identity up to rounding agrees
    near = imm_predict(state, F, Q, np.array([[1.0 - 1e-15, 1e-15], [1e-15, 1.0 - 1e-15]]))
    np.testing.assert_allclose(near.x, prior.x, atol=1e-9)
    np.testing.assert_allclose(near.P, prior.P, atol=1e-9)
