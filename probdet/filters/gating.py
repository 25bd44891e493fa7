"""Chi-square gates on squared Mahalanobis distances, from a confidence (never a bare 9.21).

The quantiles come from ``scipy.special.chdtri``, imported at the first call (importing the filters
loads no SciPy), and each (confidence, dof) is computed once per process.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from probdet.errors import InputError

__all__ = ["chi2_threshold", "chi2_gate", "chi2_cdf"]


def chi2_threshold(confidence: float, dof: int) -> float:
    """The gate ``chi2.ppf(confidence, dof)`` on a squared Mahalanobis distance (computed on first use).

    Examples
    --------
    >>> round(chi2_threshold(0.99, 2), 3)
    9.21
    """
    if not 0.0 < confidence < 1.0:
        raise InputError(f"confidence={confidence} must be in (0, 1)")
    if int(dof) != dof or dof < 1:
        raise InputError(f"dof={dof} must be a positive integer")
    return _quantile(float(confidence), int(dof))


@lru_cache(maxsize=256)
def _quantile(confidence: float, dof: int) -> float:
    """``chi2.ppf(confidence, dof)``, as the inverse of the upper tail ``chdtri(dof, 1 - confidence)``."""
    from scipy.special import chdtri

    return float(chdtri(dof, 1.0 - confidence))


def chi2_gate(d2: np.ndarray, confidence: float, dof: int) -> np.ndarray:
    """True where ``d2`` lies inside the ``confidence`` chi-square gate with ``dof`` degrees of freedom.

    Parameters
    ----------
    d2 : ndarray, any shape
        Squared Mahalanobis distances ``y^T S^-1 y`` (e.g. :attr:`UpdateResult.d2`).
    confidence : float
        Probability that a correct measurement falls inside the gate, in (0, 1).
    dof : int
        Measurement dimension.

    Returns
    -------
    ndarray of bool, shape of ``d2``
        ``d2 <= chi2.ppf(confidence, dof)``; False where ``d2`` is NaN (no measurement).

    Examples
    --------
    >>> chi2_gate(np.array([1.0, 9.0, 9.5, np.nan]), 0.99, 2)
    array([ True,  True, False, False])
    """
    d2 = np.asarray(d2, dtype=float)
    return np.less_equal(d2, chi2_threshold(confidence, dof), where=~np.isnan(d2), out=np.zeros(d2.shape, dtype=bool))


def chi2_cdf(d2: np.ndarray, dof: int) -> np.ndarray:
    """``chi2.cdf(d2, dof)``: the probability that a correct measurement lies closer than ``d2``.

    Parameters
    ----------
    d2 : ndarray, any shape
        Squared Mahalanobis distances (>= 0; NaN stays NaN).
    dof : int
        Measurement dimension.

    Returns
    -------
    ndarray, shape of ``d2``
        In [0, 1] (``scipy.special.chdtr``, imported at the first call).

    Examples
    --------
    >>> np.round(chi2_cdf(np.array([0.0, chi2_threshold(0.99, 2)]), 2), 6).tolist()
    [0.0, 0.99]
    """
    if int(dof) != dof or dof < 1:
        raise InputError(f"dof={dof} must be a positive integer")
    from scipy.special import chdtr

    return chdtr(int(dof), np.asarray(d2, dtype=float))
