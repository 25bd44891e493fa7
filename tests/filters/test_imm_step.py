"""``imm_step`` (one compiled IMM cycle) against ``imm_predict`` followed by ``imm_update``, and filterpy."""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.kalman import IMMEstimator, KalmanFilter
from numpy.testing import assert_allclose

from probdet.errors import InputError
from probdet.filters import IMMState, NotPositiveDefiniteError, imm_predict, imm_step, imm_update

TOL = {"rtol": 1e-9, "atol": 1e-12}
SIZES = [(2, 4, 2), (2, 2, 1), (3, 3, 2)]  # (models M, states n, measurements m); the first is the detector's


def _spd(rng: np.random.Generator, shape: tuple[int, ...], d: int, scale: float) -> np.ndarray:
    A = rng.normal(size=shape + (d, d))
    S = scale * (A @ np.swapaxes(A, -1, -2) / d + 0.1 * np.eye(d))
    return 0.5 * (S + np.swapaxes(S, -1, -2))


def _layout(rng: np.random.Generator, kind: str, N: int, M: int, make) -> np.ndarray:
    """A matrix shared, per model (M, ...), per track (N, ...) or per track and model (N, M, ...)."""
    lead = {"shared": (), "model": (M,), "track": (N,), "both": (N, M), "track-1": (N, 1)}[kind]
    return make(lead)


def _two_calls(s, F, Q, T, z, H, R, B, u, mask):
    """The numpy form of the cycle: the reference imm_predict, then imm_update."""
    return imm_update(imm_predict(s, F, Q, T, B, u, backend="numpy"), z, H, R, mask=mask, backend="numpy")


def _assert_same(fast, ref) -> None:
    (post, res), (post_ref, res_ref) = fast, ref
    for name in ("x", "P", "mu"):
        assert_allclose(getattr(post, name), getattr(post_ref, name), err_msg=name, **TOL)
    for name in ("y", "S", "K", "d2", "log_likelihood", "log_likelihood_mixture"):
        assert getattr(res, name).shape == getattr(res_ref, name).shape, name
        assert_allclose(getattr(res, name), getattr(res_ref, name), err_msg=name, **TOL)  # NaN where NaN
    assert np.array_equal(res.mask, res_ref.mask)
    assert np.array_equal(post.P, np.swapaxes(post.P, -1, -2))  # exactly symmetric


@pytest.mark.parametrize("seed", range(30))
def test_step_equals_predict_then_update(seed: int) -> None:
    rng = np.random.default_rng(5300 + seed)
    N = int(rng.choice([1, 6, 41]))
    M, n, m = SIZES[seed % len(SIZES)]  # a few sizes: each compiles its own kernel
    s = IMMState(rng.normal(size=(N, M, n)), _spd(rng, (N, M), n, 1.0), rng.dirichlet(np.ones(M), N))
    kF, kQ = (str(rng.choice(["shared", "model", "both"])) for _ in range(2))
    kH, kR = (str(rng.choice(["shared", "track", "both"])) for _ in range(2))
    F = _layout(rng, kF, N, M, lambda lead: np.eye(n) + 0.2 * rng.normal(size=lead + (n, n)))
    if seed % 10 == 7:
        F = np.eye(n)  # shared identity: the prediction skips the products
    Q = _layout(rng, kQ, N, M, lambda lead: _spd(rng, lead, n, 0.05))
    H = _layout(rng, kH, N, M, lambda lead: rng.normal(size=lead + (m, n)))
    R = _layout(rng, kR, N, M, lambda lead: _spd(rng, lead, m, 0.3))
    if seed % 3 == 0:
        T = np.eye(M)  # no switching: no mixing
    else:
        T = rng.dirichlet(np.ones(M), size=M) + 3.0 * np.eye(M)
        T /= T.sum(axis=1, keepdims=True)
    B = u = None
    if seed % 2:
        k = int(rng.integers(1, 3))
        B = rng.normal(size=(M, n, k)) if seed % 4 == 1 else rng.normal(size=(n, k))
        u = rng.normal(size=(N, k)) if seed % 5 else rng.normal(size=k)
    mask = None if seed % 4 == 0 else rng.random(N) < 0.7
    z = 3.0 * rng.normal(size=(N, m))
    if mask is not None:
        z[~mask] = np.nan
    _assert_same(imm_step(s, F, Q, T, z, H, R, B=B, u=u, mask=mask), _two_calls(s, F, Q, T, z, H, R, B, u, mask))


def test_step_equals_filterpy_on_one_track() -> None:
    """Three cycles of filterpy's IMMEstimator (predict, update) on one track with per-model F, Q."""
    rng = np.random.default_rng(12)
    M, n, m = 2, 4, 2
    F = np.stack([np.eye(n), np.eye(n) + np.eye(n, k=2)])
    Q = np.stack([1e-4 * np.eye(n), 0.05 * np.eye(n)])
    H, R = np.eye(m, n), 0.1 * np.eye(m)
    T = np.array([[0.95, 0.05], [0.2, 0.8]])
    x0, P0, mu0 = rng.normal(size=n), np.eye(n), np.array([0.6, 0.4])
    fs = []
    for j in range(M):
        f = KalmanFilter(dim_x=n, dim_z=m)
        f.x, f.P, f.F, f.Q, f.H, f.R = x0.reshape(-1, 1).copy(), P0.copy(), F[j], Q[j], H, R
        fs.append(f)
    ref = IMMEstimator(fs, mu0.copy(), T.copy())
    s = IMMState.broadcast(x0, P0, mu0, N=1)
    for _ in range(3):
        z = rng.normal(size=m)
        ref.predict()
        ref.update(z.reshape(-1, 1))
        s, _ = imm_step(s, F, Q, T, z[None], H, R)
        assert_allclose(s.mu[0], ref.mu, rtol=1e-9, atol=1e-12)
        for j in range(M):
            assert_allclose(s.x[0, j], fs[j].x[:, 0], rtol=1e-9, atol=1e-12)
            assert_allclose(s.P[0, j], fs[j].P, rtol=1e-9, atol=1e-12)


def test_step_keeps_an_impossible_model_at_zero_and_refuses_bad_input() -> None:
    s = IMMState.broadcast(np.zeros(2), np.eye(2), np.array([1.0, 0.0]), N=3)
    post, res = imm_step(s, np.eye(2), np.eye(2), np.eye(2), np.ones((3, 1)), np.eye(1, 2), np.eye(1))
    assert np.array_equal(post.mu[:, 1], np.zeros(3)) and np.isfinite(res.log_likelihood_mixture).all()
    with pytest.raises(InputError, match="rows summing to 1"):
        imm_step(s, np.eye(2), np.eye(2), np.array([[0.5, 0.6], [0.5, 0.5]]), np.ones((3, 1)), np.eye(1, 2), np.eye(1))
    with pytest.raises(InputError, match="H must have shape"):
        imm_step(s, np.eye(2), np.eye(2), np.eye(2), np.ones((3, 1)), np.zeros((2, 1, 2)), np.eye(1))
    with pytest.raises(InputError, match="row 1"):
        imm_step(s, np.eye(2), np.eye(2), np.eye(2), np.array([[0.0], [np.nan], [0.0]]), np.eye(1, 2), np.eye(1))
    with pytest.raises(InputError, match="without B"):
        imm_step(s, np.eye(2), np.eye(2), np.eye(2), np.ones((3, 1)), np.eye(1, 2), np.eye(1), u=np.ones(1))
    with pytest.raises(NotPositiveDefiniteError):  # S = H P H^T + R is indefinite for filter 1
        imm_step(
            s,
            np.eye(2),
            np.zeros((2, 2)),
            np.eye(2),
            np.ones((3, 1)),
            np.eye(1, 2),
            np.array([[[-2.0]], [[-2.0]], [[1.0]]])[:, None] * np.ones((1, 2, 1, 1)),
        )
