"""NEES, NIS, their chi-square intervals, and the gate, against independent computations."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.special import gammaincinv

from probdet.errors import InputError
from probdet.filters import (
    GaussianState,
    average_test,
    chi2_gate,
    chi2_interval,
    chi2_threshold,
    nees,
    nees_test,
    nis,
    nis_test,
    predict,
    update,
)


def test_nees_nis_against_explicit_inverse() -> None:
    rng = np.random.default_rng(404)
    A = rng.normal(size=(7, 5, 3, 3))
    P = A @ np.swapaxes(A, -1, -2) + 0.1 * np.eye(3)
    x_true, x = rng.normal(size=(7, 5, 3)), rng.normal(size=(7, 5, 3))
    e = x_true - x
    expected = np.einsum("...i,...ij,...j->...", e, np.linalg.inv(P), e)
    assert_allclose(nees(x_true, x, P), expected, rtol=1e-10)
    y = rng.normal(size=(7, 5, 3))
    y[2, 1] = np.nan  # a masked filter
    got = nis(y, P)
    assert np.isnan(got[2, 1]) and np.isfinite(np.delete(got.ravel(), 2 * 5 + 1)).all()
    ok = np.isfinite(got)
    assert_allclose(got[ok], np.einsum("...i,...ij,...j->...", y, np.linalg.inv(P), y)[ok], rtol=1e-10)


@pytest.mark.parametrize(("dof", "runs", "confidence"), [(1, 1, 0.95), (2, 50, 0.95), (4, 100, 0.99), (3, 7, 0.5)])
def test_interval_against_inverse_incomplete_gamma(dof: int, runs: int, confidence: float) -> None:
    """chi2.ppf(q, k) = 2 P^-1(k/2, q), the inverse regularised lower incomplete gamma function."""
    a = 1 - confidence
    lo, hi = chi2_interval(dof, runs, confidence)
    assert_allclose(lo, 2 * gammaincinv(runs * dof / 2, a / 2) / runs, rtol=1e-10)
    assert_allclose(hi, 2 * gammaincinv(runs * dof / 2, 1 - a / 2) / runs, rtol=1e-10)


def test_interval_textbook_values() -> None:
    """Bar-Shalom, Li, Kirubarajan (2001) Sec. 5.4, 50 runs at 95 percent.

    NEES of 2 dof: [1.5, 2.6]; NIS of 1 dof: [0.65, 1.43].
    """
    lo, hi = chi2_interval(2, 50, 0.95)
    assert (round(float(lo), 1), round(float(hi), 1)) == (1.5, 2.6)
    lo, hi = chi2_interval(1, 50, 0.95)
    assert (round(float(lo), 2), round(float(hi), 2)) == (0.65, 1.43)


def test_average_test_counts_only_finite_values() -> None:
    v = np.array([[1.0, 2.0], [3.0, np.nan], [5.0, np.nan]])
    r = average_test(v, dof=1)
    assert_allclose(r.mean, [3.0, 2.0])
    assert list(r.runs) == [3, 1]
    lo, hi = chi2_interval(1, np.array([3, 1]))
    assert_allclose(r.lower, lo) and assert_allclose(r.upper, hi)
    assert list(r.inside) == [bool(lo[0] <= 3.0 <= hi[0]), bool(lo[1] <= 2.0 <= hi[1])]
    empty = average_test(np.full((2, 1), np.nan), dof=1)
    assert np.isnan(empty.mean[0]) and not empty.inside[0]


def _fleet(rng: np.random.Generator, runs: int, steps: int, r_assumed: float, q_assumed: float):
    """Constant-velocity targets in the plane, position measured; one Monte Carlo run per filter."""
    dt, q, r = 0.5, 0.2, 0.3
    F = np.eye(4)
    F[0, 2] = F[1, 3] = dt
    G = np.array([[dt**2 / 2, 0], [0, dt**2 / 2], [dt, 0], [0, dt]])
    Q = G @ G.T * q
    H = np.eye(2, 4)
    P0 = np.diag([1.0, 1.0, 0.5, 0.5])
    truth = rng.multivariate_normal(np.zeros(4), P0, size=runs)
    s = GaussianState.broadcast(np.zeros(4), P0, N=runs)
    xs, Ps, xt, ys, Ss = [], [], [], [], []
    for _ in range(steps):
        truth = truth @ F.T + rng.multivariate_normal(np.zeros(4), Q, size=runs)
        z = truth @ H.T + rng.normal(scale=np.sqrt(r), size=(runs, 2))
        s = predict(s, F, Q * q_assumed / q)
        s, res = update(s, z, H, r_assumed * np.eye(2))
        xs.append(s.x)
        Ps.append(s.P)
        xt.append(truth)
        ys.append(res.y)
        Ss.append(res.S)
    return (np.stack(xt, 1), np.stack(xs, 1), np.stack(Ps, 1), np.stack(ys, 1), np.stack(Ss, 1), r)


def test_monte_carlo_correct_filter_is_consistent_and_overconfident_is_not() -> None:
    rng = np.random.default_rng(5150)
    xt, x, P, y, S, r = _fleet(rng, runs=50, steps=80, r_assumed=0.3, q_assumed=0.2)
    per_step = nees_test(xt, x, P, confidence=0.95)  # average over the 50 runs, per step
    assert per_step.mean.shape == (80,)
    assert per_step.fraction_inside >= 0.85  # 0.95 expected; binomial 80 steps, correlated in time
    assert 3.6 < float(per_step.mean.mean()) < 4.4  # E[NEES] = n = 4
    overall_nis = nis_test(y, S, axis=(0, 1))  # white innovations: one test over runs and steps
    assert bool(overall_nis.inside) and overall_nis.runs == 50 * 80

    rng = np.random.default_rng(5150)
    xt, x, P, y, S, _ = _fleet(rng, runs=50, steps=80, r_assumed=0.3 / 4, q_assumed=0.2 / 4)
    over = nees_test(xt, x, P, confidence=0.95)
    assert over.fraction_inside <= 0.05
    assert bool(np.all(over.mean[~over.inside] > over.upper[~over.inside]))  # too small a covariance
    assert not bool(nis_test(y, S, axis=(0, 1)).inside)


def test_gate_threshold_and_coverage() -> None:
    assert_allclose(chi2_threshold(0.99, 2), 2 * gammaincinv(1.0, 0.99), rtol=1e-12)  # = -2 ln 0.01
    assert_allclose(chi2_threshold(0.99, 2), -2 * np.log(0.01), rtol=1e-12)
    rng = np.random.default_rng(77)
    d2 = (rng.normal(size=(20000, 3)) ** 2).sum(1)
    frac = chi2_gate(d2, 0.9, 3).mean()
    assert abs(frac - 0.9) < 4 * np.sqrt(0.9 * 0.1 / 20000)
    assert list(chi2_gate(np.array([np.nan, 0.0]), 0.5, 1)) == [False, True]
    with pytest.raises(InputError, match="confidence=1.2 must be in"):
        chi2_gate(d2, 1.2, 2)
    with pytest.raises(InputError, match="dof=0"):
        chi2_threshold(0.9, 0)
