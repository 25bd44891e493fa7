"""Filter consistency: NEES and NIS with their two-sided chi-square bounds over Monte Carlo runs.

A filter is consistent when its errors match the covariance it reports (Bar-Shalom, Li and
Kirubarajan 2001, Sec. 5.4). With ``e = x_true - x`` the normalised estimation error squared
``NEES = e^T P^-1 e`` is chi-square with ``n`` degrees of freedom, and the normalised innovation
squared ``NIS = y^T S^-1 y`` is chi-square with ``m``. Averaged over ``K`` independent Monte Carlo
runs, ``K * mean`` is chi-square with ``K n`` dof, so at confidence ``1 - a`` the average lies in
``chi2.ppf([a/2, 1 - a/2], K n) / K`` (``scipy.special.chdtri``, imported on first use). Averages
above the interval mean an overconfident filter (covariance too small), below it an underconfident
one.

These functions take plain arrays, so they check any filter's outputs (this package's, filterpy's,
GTSAM marginals).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from probdet.errors import InputError

__all__ = ["nees", "nis", "chi2_interval", "ConsistencyResult", "average_test", "nees_test", "nis_test"]


def _normalised_square(e: np.ndarray, C: np.ndarray, name_e: str, name_c: str) -> np.ndarray:
    e = np.asarray(e, dtype=float)
    C = np.asarray(C, dtype=float)
    d = e.shape[-1] if e.ndim else 0
    if e.ndim < 1 or C.shape[-2:] != (d, d):
        raise InputError(f"{name_e} must be (..., d) and {name_c} (..., d, d), got {e.shape} and {C.shape}")
    ok = np.isfinite(e).all(-1)
    e0 = np.where(ok[..., None], e, 0.0)
    C0 = np.where(ok[..., None, None], C, np.eye(d))
    q = np.einsum("...i,...i->...", e0, np.linalg.solve(C0, e0[..., None])[..., 0])
    return np.where(ok, q, np.nan)


def nees(x_true: np.ndarray, x: np.ndarray, P: np.ndarray) -> np.ndarray:
    """Normalised estimation error squared ``(x_true - x)^T P^-1 (x_true - x)``.

    Parameters
    ----------
    x_true, x : ndarray, shape (..., n)
        True and estimated states (any batch: runs, steps, tracks).
    P : ndarray, shape (..., n, n)
        Covariance the filter reports for ``x``.

    Returns
    -------
    ndarray, shape (...)
        NEES, chi-square with n dof for a consistent filter; NaN where ``x`` or ``x_true`` is not
        finite (a missing estimate).

    Examples
    --------
    >>> float(nees(np.array([1.0, 2.0]), np.zeros(2), np.diag([1.0, 4.0])))
    2.0
    """
    return _normalised_square(np.asarray(x_true, dtype=float) - np.asarray(x, dtype=float), P, "x", "P")


def nis(y: np.ndarray, S: np.ndarray) -> np.ndarray:
    """Normalised innovation squared ``y^T S^-1 y`` (the update's ``d2``), shape (...).

    ``y`` (..., m) and ``S`` (..., m, m) as an update reports them; NaN where ``y`` is NaN (a
    masked filter), so the output of :func:`probdet.filters.update` can be passed as it is.
    """
    return _normalised_square(y, S, "y", "S")


def _check_confidence(confidence: float) -> float:
    if not 0.0 < confidence < 1.0:
        raise InputError(f"confidence={confidence} must be in (0, 1)")
    return float(confidence)


def chi2_interval(dof: int, runs: np.ndarray | int, confidence: float = 0.95) -> tuple[np.ndarray, np.ndarray]:
    """Two-sided interval of the average of ``runs`` chi-square(``dof``) values.

    Returns ``chi2.ppf([a/2, 1 - a/2], runs * dof) / runs`` with ``a = 1 - confidence``, as two
    arrays shaped like ``runs``; NaN where ``runs`` is 0.

    Examples
    --------
    Bar-Shalom's example: 50 runs of a 2-dof NEES, 95 percent:

    >>> lo, hi = chi2_interval(2, 50)
    >>> round(float(lo), 1), round(float(hi), 1)
    (1.5, 2.6)
    """
    a = 1.0 - _check_confidence(confidence)
    if int(dof) != dof or dof < 1:
        raise InputError(f"dof={dof} must be a positive integer")
    from scipy.special import chdtri  # chi2.ppf(p, k) = chdtri(k, 1 - p); SciPy loads on first use

    K = np.asarray(runs, dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        lo = np.where(K > 0, chdtri(np.maximum(K, 1) * dof, 1.0 - a / 2.0) / K, np.nan)
        hi = np.where(K > 0, chdtri(np.maximum(K, 1) * dof, a / 2.0) / K, np.nan)
    return lo, hi


@dataclass(frozen=True, slots=True)
class ConsistencyResult:
    """An average NEES or NIS against its chi-square interval.

    Attributes
    ----------
    mean : ndarray
        Average over the runs (and any other averaged axes), shape of what was not averaged.
    lower, upper : ndarray
        The interval at ``confidence``, same shape (NaN where no value was finite).
    inside : ndarray of bool
        ``lower <= mean <= upper``.
    runs : ndarray of int
        Number of finite values averaged per entry.
    dof : int
        Degrees of freedom of one value (n for NEES, m for NIS).
    confidence : float
    """

    mean: np.ndarray
    lower: np.ndarray
    upper: np.ndarray
    inside: np.ndarray
    runs: np.ndarray
    dof: int
    confidence: float

    @property
    def fraction_inside(self) -> float:
        """Fraction of entries (e.g. time steps) whose average lies inside its interval."""
        return float(np.mean(self.inside))


def average_test(
    values: np.ndarray, dof: int, *, confidence: float = 0.95, axis: int | tuple[int, ...] = 0
) -> ConsistencyResult:
    """Average chi-square values over ``axis`` and test the average against its interval.

    Parameters
    ----------
    values : ndarray
        NEES or NIS values, e.g. shape (K runs, T steps); NaN entries are left out (each entry's
        interval uses its own count of finite values).
    dof : int
        Degrees of freedom of one value.
    confidence : float, optional
        Two-sided confidence of the interval, in (0, 1).
    axis : int or tuple of int, optional
        Axes to average: the runs (default), or runs and steps together for one overall test
        (valid for NIS, whose sequence is white for a consistent filter).

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> r = average_test(rng.chisquare(2, size=(50, 100)), dof=2)
    >>> r.mean.shape, bool(r.fraction_inside > 0.85)
    ((100,), True)
    """
    v = np.asarray(values, dtype=float)
    ok = np.isfinite(v)
    runs = ok.sum(axis=axis)
    total = np.where(ok, v, 0.0).sum(axis=axis)
    with np.errstate(divide="ignore", invalid="ignore"):
        mean = np.where(runs > 0, total / np.maximum(runs, 1), np.nan)
    lo, hi = chi2_interval(dof, runs, confidence)
    inside = (mean >= lo) & (mean <= hi)
    return ConsistencyResult(mean, lo, hi, inside, runs, int(dof), float(confidence))


def nees_test(
    x_true: np.ndarray, x: np.ndarray, P: np.ndarray, *, confidence: float = 0.95, axis: int | tuple[int, ...] = 0
) -> ConsistencyResult:
    """:func:`nees` of (K, ..., n) runs, averaged over ``axis`` and tested (dof = n)."""
    return average_test(nees(x_true, x, P), np.shape(x)[-1], confidence=confidence, axis=axis)


def nis_test(
    y: np.ndarray, S: np.ndarray, *, confidence: float = 0.95, axis: int | tuple[int, ...] = 0
) -> ConsistencyResult:
    """:func:`nis` of (K, ..., m) innovations, averaged over ``axis`` and tested (dof = m)."""
    return average_test(nis(y, S), np.shape(y)[-1], confidence=confidence, axis=axis)
