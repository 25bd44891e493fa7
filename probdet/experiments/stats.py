"""Means and 95 percent intervals over seeds: Student's t, or the percentile bootstrap."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

__all__ = ["Interval", "mean_interval", "INTERVAL_NAMES"]

INTERVAL_NAMES = {"t": "Student-t interval", "bootstrap": "percentile bootstrap interval"}


@dataclass(frozen=True, slots=True)
class Interval:
    """Mean of ``n`` finite values and its interval (NaN bounds when ``n < 2``; NaN mean when ``n == 0``)."""

    mean: float
    lo: float
    hi: float
    n: int


def mean_interval(
    values: np.ndarray,
    *,
    method: Literal["t", "bootstrap"] = "t",
    level: float = 0.95,
    bounds: tuple[float, float] | None = (0.0, 1.0),
    rng: np.random.Generator | None = None,
    n_boot: int = 4000,
) -> Interval:
    """Mean of ``values`` (K,) and its ``level`` interval; NaN values are left out.

    ``t``: mean +- t_{(1+level)/2, n-1} s / sqrt(n) with the sample standard deviation ``s``.
    ``bootstrap``: the percentiles of ``n_boot`` resampled means (``rng`` required). Bounds are
    clipped to ``bounds`` (ratios live in [0, 1]); None leaves them as computed.

    Examples
    --------
    >>> iv = mean_interval(np.array([0.7, 0.8, 0.9]))
    >>> round(iv.mean, 3), round(iv.lo, 3), round(iv.hi, 3), iv.n   # 0.8 -+ 4.303 * 0.1 / sqrt(3)
    (0.8, 0.552, 1.0, 3)
    """
    v = np.asarray(values, dtype=float).ravel()
    v = v[np.isfinite(v)]
    n = int(v.size)
    if n == 0:
        return Interval(math.nan, math.nan, math.nan, 0)
    mean = float(v.mean())
    if n < 2:
        return Interval(mean, math.nan, math.nan, n)
    if method == "t":
        from scipy.stats import t as student_t

        half = float(student_t.ppf(0.5 + level / 2, df=n - 1)) * float(v.std(ddof=1)) / math.sqrt(n)
        lo, hi = mean - half, mean + half
    elif method == "bootstrap":
        if rng is None:
            raise ValueError("the bootstrap needs rng (a numpy Generator)")
        means = v[rng.integers(0, n, size=(n_boot, n))].mean(axis=1)
        lo, hi = (float(q) for q in np.quantile(means, [0.5 - level / 2, 0.5 + level / 2]))
    else:
        raise ValueError(f"method must be 't' or 'bootstrap', got {method!r}")
    if bounds is not None:
        lo, hi = max(lo, bounds[0]), min(hi, bounds[1])
    return Interval(mean, lo, hi, n)
