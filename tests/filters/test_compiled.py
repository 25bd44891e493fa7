"""The compiled update (probdet.filters._compiled) against the numpy path, which filterpy checks."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from probdet.filters import NotPositiveDefiniteError
from probdet.filters import _compiled as co
from probdet.filters import _kernels as kr

pytestmark = pytest.mark.skipif(not co.AVAILABLE, reason="numba is not installed")


def _spd(rng: np.random.Generator, shape: tuple[int, ...], k: int, scale: float = 1.0) -> np.ndarray:
    A = rng.normal(size=shape + (k, k))
    return scale * (A @ np.swapaxes(A, -1, -2) + 0.1 * np.eye(k))


@pytest.mark.parametrize("n,m", [(1, 1), (2, 2), (4, 2), (3, 1), (6, 3)])
@pytest.mark.parametrize("layout", ["shared", "per-filter", "two axes"])
def test_compiled_update_equals_the_numpy_path(n: int, m: int, layout: str) -> None:
    rng = np.random.default_rng(100 * n + 10 * m + len(layout))
    batch = (37, 2) if layout == "two axes" else (53,)
    x = rng.normal(size=batch + (n,))
    P = _spd(rng, batch, n)
    z = rng.normal(size=batch + (m,))
    measured = rng.random(batch) < 0.7
    if layout == "shared":
        H, R = rng.normal(size=(m, n)), _spd(rng, (), m, 0.1)
    elif layout == "per-filter":
        H, R = rng.normal(size=batch + (m, n)), _spd(rng, batch, m, 0.1)
    else:  # one H and R per model, broadcast over the tracks (the IMM's shapes)
        H, R = rng.normal(size=(2, m, n)), _spd(rng, (2,), m, 0.1)
    want = kr._update_general(x, P, z, H, R, measured)
    got = kr._update_compiled(x, P, z, H, R, measured)
    for key in want:
        assert got[key].shape == want[key].shape, key
        assert_allclose(got[key], want[key], rtol=1e-9, atol=1e-12, equal_nan=True, err_msg=key)
    np.testing.assert_array_equal(got["x"][~measured], x[~measured])  # unmeasured rows untouched
    np.testing.assert_array_equal(got["P"][~measured], P[~measured])
    assert np.isnan(got["d2"][~measured]).all() and np.isfinite(got["d2"][measured]).all()
    assert_allclose(got["P"], np.swapaxes(got["P"], -1, -2), rtol=0, atol=0)  # exactly symmetric


def test_compiled_update_refuses_an_indefinite_S_naming_the_filter() -> None:
    rng = np.random.default_rng(7)
    x, P = rng.normal(size=(5, 2)), np.tile(np.eye(2), (5, 1, 1))
    R = np.tile(0.1 * np.eye(2), (5, 1, 1))
    R[3] = -10.0 * np.eye(2)
    with pytest.raises(NotPositiveDefiniteError, match=r"filter \(3,\)"):
        kr.update_arrays(x, P, rng.normal(size=(5, 2)), np.eye(2), R, None)
