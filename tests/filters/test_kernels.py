"""The compiled kernels against their numpy reference, and the reference against filterpy.

The compiled update and prediction (probdet.filters._compiled, what the filters run by default
when Numba is installed) are each held to the plain numpy reference (probdet.filters._reference)
on random inputs: shared and per-filter F, Q, H and R, selecting and dense H, masks, a batch of two
axes (as the IMM uses), a given innovation (an extended filter), and a non-positive-definite S.
The compiled comparisons are skipped when Numba is not installed; the rest run on both paths.
"""

from __future__ import annotations

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter
from numpy.testing import assert_allclose

from probdet.errors import InputError
from probdet.filters import GaussianState, NotPositiveDefiniteError, backend, predict, update
from probdet.filters import _reference as ref

TOL = {"rtol": 1e-9, "atol": 1e-12}
OUTPUTS = ("x", "P", "y", "S", "K", "d2", "log_likelihood")
compiled = pytest.mark.skipif(backend() != "numba", reason="numba is not installed: the numpy reference runs alone")
BACKENDS = ["numpy", pytest.param("numba", marks=compiled)]


@pytest.fixture(scope="module")
def co():
    """The compiled twins (imported only where Numba is installed)."""
    from probdet.filters import _compiled

    return _compiled


def _spd(rng: np.random.Generator, shape: tuple[int, ...], d: int, scale: float) -> np.ndarray:
    A = rng.normal(size=shape + (d, d))
    S = scale * (A @ np.swapaxes(A, -1, -2) / d + 0.1 * np.eye(d))
    return 0.5 * (S + np.swapaxes(S, -1, -2))  # exactly symmetric, as every state the filters return


def _H(rng: np.random.Generator, kind: str, N: int, m: int, n: int) -> np.ndarray:
    if kind == "rows of I":  # consecutive state entries, e.g. positions out of [position, velocity]
        c0 = int(rng.integers(0, n - m + 1))
        return np.eye(n)[c0 : c0 + m].copy()
    if kind == "permuted rows of I":
        return np.eye(n)[rng.permutation(n)[:m]].copy()
    if kind == "dense":
        return rng.normal(size=(m, n))
    return rng.normal(size=(N, m, n))  # per filter


def _assert_same(fast: dict, ref: dict) -> None:
    for key in OUTPUTS:
        assert fast[key].shape == ref[key].shape, key
        assert_allclose(fast[key], ref[key], err_msg=key, **TOL)  # NaN where the other has NaN
    assert np.array_equal(fast["P"], np.swapaxes(fast["P"], -1, -2))  # exactly symmetric
    assert np.array_equal(fast["S"], np.swapaxes(fast["S"], -1, -2))


@compiled
@pytest.mark.parametrize("seed", range(40))
def test_fast_update_equals_general_path(seed: int, co) -> None:
    rng = np.random.default_rng(9100 + seed)
    n, m = int(rng.integers(1, 7)), int(rng.integers(1, 4))
    m = min(m, n)
    N = int(rng.choice([1, 5, 37]))
    kind = str(rng.choice(["rows of I", "permuted rows of I", "dense", "per filter"]))
    H = _H(rng, kind, N, m, n)
    R = _spd(rng, (N,) if rng.integers(2) else (), m, 0.5)
    x = rng.normal(size=(N, n))
    P = _spd(rng, (N,), n, 2.0)
    z = rng.normal(size=(N, m)) * 2.0
    measured = None if seed % 3 == 0 else rng.random(N) < 0.6
    if measured is not None:
        z[~measured] = np.nan  # unmeasured rows may hold anything
    fast = co.update_arrays(x, P, z, H, R, measured)
    _assert_same(fast, ref.update_arrays(x, P, z, H, R, measured))
    if measured is not None:
        keep = ~measured
        assert np.array_equal(fast["x"][keep], x[keep]) and np.array_equal(fast["P"][keep], P[keep])
        assert np.isnan(fast["y"][keep]).all() and np.isnan(fast["d2"][keep]).all()


@compiled
@pytest.mark.parametrize("seed", range(12))
def test_fast_update_over_two_batch_axes(seed: int, co) -> None:
    """(N, M) filters with z, mask and per-track H, R broadcast over the model axis (the IMM's shapes)."""
    rng = np.random.default_rng(9200 + seed)
    N, M, n, m = 6, 3, int(rng.integers(2, 7)), int(rng.integers(1, 3))
    kind = ["rows of I", "permuted rows of I", "dense", "per filter"][seed % 4]
    H = _H(rng, kind, N, m, n)
    if H.ndim == 3:
        H = H[:, None]  # (N, 1, m, n): per track, the same for every model
    R = [_spd(rng, (), m, 0.5), _spd(rng, (N, 1), m, 0.5), _spd(rng, (1, M), m, 0.5)][seed % 3]
    x = rng.normal(size=(N, M, n))
    P = _spd(rng, (N, M), n, 2.0)
    z = rng.normal(size=(N, 1, m))
    measured = (rng.random(N) < 0.7)[:, None]
    z[~measured[:, 0]] = np.inf
    fast = co.update_arrays(x, P, z, H, R, measured)
    _assert_same(fast, ref.update_arrays(x, P, z, H, R, measured))


@compiled
@pytest.mark.parametrize("seed", range(6))
def test_fast_update_with_a_given_innovation(seed: int, co) -> None:
    """``innovation=True`` (an extended filter's residual): the same as the update whose z is y + H x."""
    rng = np.random.default_rng(9250 + seed)
    N, n, m = 11, int(rng.integers(2, 6)), 2
    H = rng.normal(size=(N, m, n))
    R = _spd(rng, (), m, 0.5)
    x, P = rng.normal(size=(N, n)), _spd(rng, (N,), n, 2.0)
    y = rng.normal(size=(N, m))
    measured = None if seed % 2 else rng.random(N) < 0.6
    fast = co.update_arrays(x, P, y, H, R, measured, True)
    _assert_same(fast, ref.update_arrays(x, P, y, H, R, measured, True))
    _assert_same(fast, ref.update_arrays(x, P, y + (H @ x[..., None])[..., 0], H, R, measured))


@compiled
def test_fast_update_inputs_untouched_and_layout_free(co) -> None:
    rng = np.random.default_rng(31)
    N, n = 9, 4
    P = _spd(rng, (N,), n, 1.0)
    x = rng.normal(size=(N, n))
    z = rng.normal(size=(N, 2))
    H, R = np.eye(2, n), _spd(rng, (), 2, 0.3)
    copies = [a.copy() for a in (x, P, z, H, R)]
    first = co.update_arrays(x, P, z, H, R, None)
    for a, c in zip((x, P, z, H, R), copies, strict=True):
        assert np.array_equal(a, c)
    # the same values in other memory layouts give the same bits
    P_f = np.asfortranarray(P)
    x_f = np.asfortranarray(x)
    other = co.update_arrays(x_f, P_f, np.asfortranarray(z), H, R, None)
    for key in OUTPUTS:
        assert np.array_equal(other[key], first[key]), key
        assert other[key].flags.c_contiguous, key


@pytest.mark.parametrize("path", BACKENDS)
def test_unmeasured_rows_keep_the_prior_bit_for_bit(path: str) -> None:
    """Even a P that is symmetric only to rounding (as a user may pass it) comes back unchanged."""
    rng = np.random.default_rng(44)
    N, n = 8, 4
    A = rng.normal(size=(N, n, n))
    P = A @ np.swapaxes(A, 1, 2) + np.eye(n)
    P[:, 0, 1] += 1e-15 * P[:, 0, 1]  # no longer exactly symmetric
    x = rng.normal(size=(N, n))
    z = rng.normal(size=(N, 2))
    measured = np.arange(N) % 2 == 0
    s, _ = update(GaussianState(x, P), z, np.eye(2, n), 0.1 * np.eye(2), mask=measured, backend=path)
    out = {"x": s.x, "P": s.P}
    assert np.array_equal(out["P"][~measured], P[~measured])
    assert np.array_equal(out["x"][~measured], x[~measured])
    assert np.array_equal(out["P"][measured], np.swapaxes(out["P"][measured], 1, 2))


@pytest.mark.parametrize("path", BACKENDS)
@pytest.mark.parametrize("m", [1, 2])
@pytest.mark.parametrize("H_kind", ["rows of I", "dense", "per filter"])
def test_not_positive_definite_names_the_filter(m: int, H_kind: str, path: str) -> None:
    rng = np.random.default_rng(7)
    N, n = 4, 3
    H = _H(rng, H_kind, N, m, n)
    x = rng.normal(size=(N, n))
    P = np.tile(0.01 * np.eye(n), (N, 1, 1))
    z = rng.normal(size=(N, m))
    bad = [np.tile(np.eye(m), (N, 1, 1)) for _ in range(2)]
    bad[0][2] = -5.0 * np.eye(m)  # first pivot of filter 2 negative
    if m == 2:
        bad[1][2] = np.array([[1.0, 2.0], [2.0, 1.0]])  # first pivot fine, determinant negative
    for R in bad[:m]:
        with pytest.raises(NotPositiveDefiniteError, match=r"filter \(2,\)"):
            update(GaussianState(x, P), z, H, R, backend=path)
    P_nan = P.copy()
    P_nan[1] = np.nan  # a NaN in S fails the check too, with no floating-point warning
    with pytest.raises(NotPositiveDefiniteError, match=r"filter \(1,\)"):
        update(GaussianState(x, P_nan), z, H, np.eye(m), backend=path)


@compiled
@pytest.mark.parametrize("seed", range(24))
def test_compiled_prediction_equals_numpy(seed: int, co) -> None:
    """Every layout the public functions pass: F, Q and Bu shared, per filter, per model of an
    (N, M) batch (the IMM) and per track of it; an identity F (the static model)."""
    rng = np.random.default_rng(9500 + seed)
    n = int(rng.integers(1, 7))
    batch = [(1,), (23,), (7, 3), (0,)][seed % 4]
    layouts = [(), batch, batch[-1:], (batch[0],) + (1,) * (len(batch) - 1)]

    def draw(kind: int, make):
        return make(layouts[kind])

    F = draw(
        seed % 4,
        lambda b: (
            np.broadcast_to(np.eye(n), b + (n, n)).copy()
            if seed % 3 == 0
            else np.eye(n) + 0.3 * rng.normal(size=b + (n, n))
        ),
    )
    Q = draw((seed // 4) % 4, lambda b: _spd(rng, b, n, 0.1))
    Bu = None if seed % 5 == 0 else draw((seed // 2) % 4, lambda b: rng.normal(size=b + (n,)))
    x = rng.normal(size=batch + (n,))
    P = _spd(rng, batch, n, 1.0)
    x_new, P_new = co.predict_arrays(x, P, F, Q, Bu)
    x_ref, P_ref = ref.predict_arrays(x, P, F, Q, Bu)
    assert x_new.shape == x_ref.shape and P_new.shape == P_ref.shape
    assert_allclose(x_new, x_ref, **TOL)
    assert_allclose(P_new, P_ref, **TOL)
    assert np.array_equal(P_new, np.swapaxes(P_new, -1, -2))
    assert not np.shares_memory(x_new, x) and not np.shares_memory(P_new, P)


@compiled
def test_compiled_prediction_of_the_identity_is_exact(co) -> None:
    """F = I (the static hypothesis): P' = P + Q bit for bit, no products."""
    rng = np.random.default_rng(9600)
    P, Q = _spd(rng, (11,), 3, 1.0), _spd(rng, (), 3, 0.1)
    x = rng.normal(size=(11, 3))
    x_new, P_new = co.predict_arrays(x, P, np.eye(3), Q, None)
    assert np.array_equal(x_new, x)
    assert np.array_equal(P_new, P + Q)


def test_joseph_accuracy_with_a_vague_prior_and_a_precise_measurement() -> None:
    """P / R ~ 1e12: the measured block shrinks by twelve orders; the product form keeps full accuracy.

    The reference is the Joseph form in extended precision; the error of each entry is taken
    relative to ``sqrt(P+_ii P+_jj)``. Every update path evaluates the product form
    ``(I - K H) P (I - K H)^T + K R K^T`` with ``I - K H`` formed first. The algebraically equal
    rewrite ``A P + (K R - A P H^T) K^T`` with ``A P = P - K (H P)`` (fewer products, which is why it
    was tried) and the short form ``(I - K H) P`` both lose accuracy here; they are checked to,
    so that the test can tell them apart.
    """
    rng = np.random.default_rng(12)
    N, n = 50, 4
    P = _spd(rng, (N,), n, 1e6)
    R = _spd(rng, (), 2, 1e-6)
    H = np.eye(2, n)
    x = rng.normal(size=(N, n))
    z = rng.normal(size=(N, 2))
    ld = np.longdouble
    Pl, Rl, Hl = P.astype(ld), R.astype(ld), H.astype(ld)
    S = Hl @ Pl @ Hl.T + Rl
    Sinv = np.stack(
        [np.array([[s[1, 1], -s[0, 1]], [-s[1, 0], s[0, 0]]]) / (s[0, 0] * s[1, 1] - s[0, 1] * s[1, 0]) for s in S]
    )
    K = Pl @ Hl.T @ Sinv
    A = np.eye(n, dtype=ld) - K @ Hl
    P_ref = A @ Pl @ np.swapaxes(A, 1, 2) + K @ Rl @ np.swapaxes(K, 1, 2)
    sd = np.sqrt(np.diagonal(P_ref, axis1=1, axis2=2))
    scale = sd[:, :, None] * sd[:, None, :]

    def err(P_new: np.ndarray) -> float:
        return float((np.abs(P_new.astype(ld) - P_ref) / scale).max())

    general = ref.update_arrays(x, P, z, H, R, None)
    assert err(update(GaussianState(x, P), z, H, R)[0].P) < 1e-12  # the default path
    assert err(general["P"]) < 1e-12
    Kf = general["K"]
    AP = P - Kf @ (H @ P)
    assert err(AP + (Kf @ R - AP @ H.T) @ np.swapaxes(Kf, 1, 2)) > 1e-11
    assert err((np.eye(n) - Kf @ H) @ P) > 1e-6


@pytest.mark.parametrize("path", BACKENDS)
@pytest.mark.parametrize(("n", "H"), [(2, np.eye(2)), (4, np.eye(2, 4)), (4, np.eye(4)[[1]]), (3, np.eye(3)[[2, 0]])])
def test_selecting_H_equals_filterpy(n: int, H: np.ndarray, path: str) -> None:
    """Selecting H through the public functions, filter by filter, with masks."""
    rng = np.random.default_rng(n * 10 + H.shape[0])
    N, m = 6, H.shape[0]
    F = np.eye(n) + 0.05 * rng.normal(size=(n, n))
    Q = _spd(rng, (), n, 0.01)
    R = _spd(rng, (N,), m, 0.2)
    state = GaussianState(rng.normal(size=(N, n)), _spd(rng, (N,), n, 1.0))
    refs = []
    for i in range(N):
        f = KalmanFilter(dim_x=n, dim_z=m)
        f.x, f.P = state.x[i].reshape(n, 1).copy(), state.P[i].copy()
        f.F, f.Q, f.H, f.R = F.copy(), Q.copy(), H.copy(), R[i].copy()
        refs.append(f)
    for _ in range(30):
        state = predict(state, F, Q, backend=path)
        mask = rng.random(N) < 0.7
        z = rng.normal(size=(N, m))
        z[~mask] = np.nan
        state, res = update(state, z, H, R, mask=mask, backend=path)
        for i, f in enumerate(refs):
            f.predict()
            if mask[i]:
                f.update(z[i].reshape(m, 1))
                assert_allclose(res.K[i], f.K, **TOL)
                assert_allclose(res.S[i], f.S, **TOL)
                assert_allclose(res.log_likelihood[i], f.log_likelihood, **TOL)
                assert_allclose(res.mahalanobis[i], f.mahalanobis, **TOL)
            else:
                f.update(None)
            assert_allclose(state.x[i], f.x.ravel(), **TOL)
            assert_allclose(state.P[i], 0.5 * (f.P + f.P.T), **TOL)


def test_the_path_is_an_argument() -> None:
    """``backend`` chooses the kernel per call; a misspelt one is refused in one line; the default
    is what :func:`backend` says (numba exactly when it can be imported)."""
    import importlib.util

    assert backend() == ("numba" if importlib.util.find_spec("numba") else "numpy")
    s = GaussianState(np.zeros((2, 2)), np.tile(np.eye(2), (2, 1, 1)))
    with pytest.raises(InputError, match="backend must be 'numpy', 'numba' or None"):
        predict(s, np.eye(2), np.eye(2), backend="fortran")
    a, _ = update(s, np.ones((2, 2)), np.eye(2), np.eye(2), backend="numpy")
    b, _ = update(s, np.ones((2, 2)), np.eye(2), np.eye(2))
    assert_allclose(a.P, b.P, **TOL)
