"""Robust floor colour statistics: a minimum-covariance-determinant estimate and the floor's texture support.

The free-space rectangle that eq. 9 learns the floor from holds, besides the plain floor, a glossy
floor's highlights, cast shadows, the edge of a pool of light or a stray object: a classical covariance
of those pixels is stretched by them, and a person within the stretched ellipsoid passes as floor.
:func:`mcd_mean_cov` estimates the mean and covariance from the ``h`` most central pixels (the
minimum-covariance-determinant estimator of Rousseeuw and Van Driessen 1999: concentration steps from
deterministic starts, the consistency factor of the raw estimate, one reweighting step at the 0.975
chi-square quantile).

:func:`support_covariance` turns such a covariance into the one eq. 9 should use with the scan's
thresholds. A floor pixel is ``mu + t + n``: ``t`` the floor's own texture and light (planks, tiles, a
brightness gradient), spread ``T``, bounded (its support is the ellipsoid of Mahalanobis radius
``z`` of ``T``), and ``n`` the sensor noise, variance ``n2`` per channel. The scan's thresholds (3-8)
are in units of eq. 9's spread: they are right for the noise, but along a texture axis whose spread is
tens of grey levels they accept 8 such spreads, hundreds of grey levels, far beyond any floor pixel.
The returned ``n2 I + (z / sigma_ref)^2 T`` keeps eq. 9's metric for the noise and puts the texture's
support edge at distance ``sigma_ref``: a pixel beyond the floor's texture support fails the start
threshold, whatever the texture's spread.
"""

from __future__ import annotations

import numpy as np
from scipy.stats import chi2

from probdet.errors import InputError

__all__ = ["mcd_mean_cov", "support_covariance"]


def _mean_cov(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    mu = x.mean(axis=0)
    d = x - mu
    return mu, d.T @ d / max(x.shape[0] - 1, 1)


def _mahalanobis2(x: np.ndarray, mu: np.ndarray, cov: np.ndarray, ridge: float) -> np.ndarray:
    """Squared Mahalanobis distances (N,) of ``x`` (N, p) to (mu, cov + ridge I)."""
    L = np.linalg.cholesky(cov + ridge * np.eye(cov.shape[0]))
    z = np.linalg.solve(L, (x - mu).T)
    return np.einsum("ij,ij->j", z, z)


def mcd_mean_cov(
    data: np.ndarray, *, h: float = 0.75, max_steps: int = 50, ridge: float = 1e-6
) -> tuple[np.ndarray, np.ndarray]:
    """Minimum-covariance-determinant mean and covariance of ``data``, reweighted.

    Parameters
    ----------
    data : ndarray, shape (N, p)
        Samples, e.g. colours [8-bit units].
    h : float
        Share of the samples the raw estimate is computed from, in (0.5, 1]; 1 gives the classical
        mean and covariance.
    max_steps : int
        Most concentration steps per start.
    ridge : float
        Added to the covariance's diagonal when computing distances (a constant colour) [units^2].

    Returns
    -------
    mean : ndarray, shape (p,)
    cov : ndarray, shape (p, p)
        [units^2]. The concentration steps start from the samples nearest the coordinate-wise median
        and from those nearest the classical mean in the classical metric; the start ending with the
        smaller determinant wins. Its covariance is scaled by ``median(d^2) / chi2_p(0.5)`` (consistency
        at the normal), then mean and covariance are recomputed from the samples within the 0.975
        chi-square quantile.

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> x = np.vstack([rng.normal(0.0, 1.0, (800, 3)), rng.normal(20.0, 1.0, (200, 3))])
    >>> mu, cov = mcd_mean_cov(x)
    >>> bool(np.all(np.abs(mu) < 0.2) and np.allclose(np.diag(cov), 1.0, atol=0.2))
    True
    """
    x = np.asarray(data, dtype=float)
    if x.ndim != 2 or x.shape[0] < x.shape[1] + 2:
        raise InputError(f"robust colour statistics need (N, p) data with N >= p + 2, got shape {x.shape}")
    if not 0.5 < h <= 1.0:
        raise InputError(f"robust share h={h} must be in (0.5, 1]")
    n, p = x.shape
    if h == 1.0:
        return _mean_cov(x)
    m = max(int(np.ceil(h * n)), p + 1)
    mu0, cov0 = _mean_cov(x)
    med = np.median(x, axis=0)
    starts = [
        np.argsort(np.einsum("ij,ij->i", x - med, x - med))[:m],
        np.argsort(_mahalanobis2(x, mu0, cov0, ridge))[:m],
    ]
    ends = []
    for idx in starts:  # two starts
        subset = np.sort(idx)
        for _ in range(max_steps):  # concentration steps: each lowers the determinant
            mu, cov = _mean_cov(x[subset])
            new = np.sort(np.argsort(_mahalanobis2(x, mu, cov, ridge))[:m])
            if np.array_equal(new, subset):
                break
            subset = new
        mu, cov = _mean_cov(x[subset])
        ends.append((float(np.linalg.det(cov + ridge * np.eye(p))), mu, cov))
    _, mu, cov = min(ends, key=lambda end: end[0])  # the first of equal determinants, as before
    d2 = _mahalanobis2(x, mu, cov, ridge)
    cov = cov * (np.median(d2) / chi2.ppf(0.5, p))
    inliers = _mahalanobis2(x, mu, cov, ridge) <= chi2.ppf(0.975, p)
    if inliers.sum() < p + 2:
        return mu, cov
    return _mean_cov(x[inliers])


def support_covariance(cov: np.ndarray, *, support: float, sigma_ref: float, noise_var: float) -> np.ndarray:
    """Eq. 9's covariance with the floor's texture support at distance ``sigma_ref`` (module docstring).

    Parameters
    ----------
    cov : ndarray, shape (3, 3)
        The floor's colour covariance (texture and noise) [8-bit units^2].
    support : float
        Mahalanobis radius z of the texture's support in its own spread [1], e.g. 3.37 (the 0.99
        quantile of a 3-dof chi distribution).
    sigma_ref : float
        The eq. 9 threshold that the support edge is to meet: the scan's start threshold [1].
    noise_var : float
        The sensor noise's variance per channel [8-bit units^2]; at most the smallest eigenvalue of
        ``cov`` is used as noise.

    Returns
    -------
    ndarray, shape (3, 3)
        ``n2 I + (support / sigma_ref)^2 (cov - n2 I)`` with ``n2 = min(noise_var, smallest eigenvalue)``.
    """
    if not (support > 0 and sigma_ref > 0 and noise_var >= 0):
        raise InputError(f"need support={support} > 0, sigma_ref={sigma_ref} > 0, noise_var={noise_var} >= 0")
    c = np.asarray(cov, dtype=float)
    n2 = min(float(noise_var), float(np.linalg.eigvalsh(c)[0]))
    eye = np.eye(c.shape[0])
    return n2 * eye + (support / sigma_ref) ** 2 * (c - n2 * eye)
