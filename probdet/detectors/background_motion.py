"""The background's motion in a panorama, from image flow only (the "previous" method, step 3).

Per column band, a robust (Tukey-weighted least squares) polynomial in the row is fitted to the flow of the
textured pixels; bands without enough samples take their neighbours' coefficients, and the band models are
interpolated linearly (circularly) in bearing between band centres.
"""

from __future__ import annotations

import numpy as np

__all__ = ["RIDGE", "interp_matrix", "fill_bands", "robust_band_fit"]

RIDGE = 0.01  # weight (in samples x t^2) pulling a band's slope and curvature in the row to zero


def interp_matrix(pos: np.ndarray, n: int) -> np.ndarray:
    """(M,) positions in band units (band k centred at k, n bands around the circle) -> (M, n) weights."""
    k0 = np.floor(pos)
    w = pos - k0
    i0 = k0.astype(int) % n
    i1 = (i0 + 1) % n
    A = np.zeros((pos.shape[0], n))
    rows = np.arange(pos.shape[0])
    np.add.at(A, (rows, i0), 1.0 - w)
    np.add.at(A, (rows, i1), w)
    return A


def fill_bands(coef: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Fill the invalid columns of a (K, bands) array from the valid bands beside them in bearing.

    Each pass gives every invalid band with a valid neighbour (bands wrap around) the mean of
    its valid neighbours, until all are filled; without any valid band the result is zero. The
    loop runs over passes (at most half the number of bands), never over pixels.
    """
    if not valid.any():
        return np.zeros(coef.shape)
    g = np.where(valid[None, :], coef, 0.0)
    v = valid.astype(float)
    while not (v > 0).all():
        num = np.roll(g * v, 1, axis=1) + np.roll(g * v, -1, axis=1)
        den = np.roll(v, 1) + np.roll(v, -1)
        new = (v == 0) & (den > 0)
        g = np.where(new[None, :], num / np.maximum(den, 1e-12), g)
        v = np.where(new, 1.0, v)
    return g


def robust_band_fit(
    row: np.ndarray,
    band: np.ndarray,
    flow: np.ndarray,
    phi_rows: np.ndarray,
    n_bands: int,
    *,
    iterations: int,
    tukey: float,
    ridge: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Per-band robust least squares ``flow ~ phi_rows[row] @ beta[band]`` by iteratively reweighted LS.

    Parameters
    ----------
    row : ndarray of int, shape (M,)
        Panorama row of each sample.
    band : ndarray of int, shape (M,)
        Column band of each sample, in [0, n_bands), sorted (non-decreasing).
    flow : ndarray, shape (M, 2)
        Flow of each sample [px].
    phi_rows : ndarray, shape (rows, K)
        Basis functions of each panorama row (powers of the normalised row).
    iterations, tukey, ridge
        IRLS passes, started from weights against the median flow of each band's near,
        middle and far third of the rows; Tukey biweight
        cut-off in robust sigmas (1.4826 x the median residual norm over all samples, at least
        0.05 px); ridge weight pulling the non-constant coefficients to zero (keeps a band whose
        samples lie on few rows solvable).

    Returns
    -------
    beta : ndarray, shape (n_bands, K, 2)
        Coefficients per band and flow component (zero for a band without samples).
    count : ndarray of int, shape (n_bands,)
        Samples per band.
    """
    k = phi_rows.shape[1]
    count = np.bincount(band, minlength=n_bands)
    starts = np.minimum(np.cumsum(count) - count, max(band.size - 1, 0))
    iu, ju = np.triu_indices(k)
    phi_t = np.ascontiguousarray(phi_rows[row].T)  # (K, M)
    flat = band * phi_rows.shape[0] + row  # index of each sample in a (bands x rows) table
    # the normal equations' products per sample, once: K (K + 1) / 2 for A, 2 K for the right side
    prod = np.concatenate([phi_t[iu] * phi_t[ju], phi_t * flow[:, 0], phi_t * flow[:, 1]])  # (S, M)
    reg = np.diag(np.r_[0.0, np.full(k - 1, ridge)]) + 1e-9 * np.eye(k)
    # robust start: weights from the residuals to the median flow of each band's third of the
    # rows (near, middle, far floor), so that neither a moving object nor the depth trend wins
    cell = band * 3 + np.minimum(3 * row // phi_rows.shape[0], 2)
    cell_count = np.bincount(cell, minlength=3 * n_bands)
    order = np.argsort(cell, kind="stable")
    med = np.zeros((3 * n_bands, 2))
    for c in range(2):  # two flow components
        med[:, c] = _band_median(flow[order, c], cell[order], cell_count)
    w = _tukey_weights(flow - med[cell], tukey)
    beta = np.zeros((n_bands, k, 2))
    for _ in range(iterations):  # IRLS passes, each vectorised over all samples and bands
        sums = np.add.reduceat(prod * w, starts, axis=1) * (count > 0)  # (S, bands); samples sorted
        A = np.zeros((n_bands, k, k))
        A[:, iu, ju] = sums[: iu.size].T
        A[:, ju, iu] = A[:, iu, ju]
        y = np.stack([sums[iu.size : iu.size + k].T, sums[iu.size + k :].T], axis=2)  # (bands, K, 2)
        beta = np.linalg.solve(A + reg[None], y)
        model = np.einsum("rk,bkc->brc", phi_rows, beta).reshape(-1, 2)  # each band's curve per row
        w = _tukey_weights(flow - np.take(model, flat, axis=0), tukey)
    return beta, count


def _tukey_weights(e: np.ndarray, tukey: float) -> np.ndarray:
    """Tukey biweights of (M, 2) residuals [px]; scale 1.4826 x their median norm, at least 0.05 px."""
    norm = np.hypot(e[:, 0], e[:, 1])
    u = norm / (tukey * max(1.4826 * float(np.median(norm)), 0.05))
    return np.where(u < 1.0, (1.0 - u * u) ** 2, 0.0)


def _band_median(values: np.ndarray, band: np.ndarray, count: np.ndarray) -> np.ndarray:
    """Median of (M,) ``values`` per group, for samples sorted by group; 0 for an empty group."""
    lo, hi = float(values.min()), float(values.max())
    key = band + (values - lo) / ((hi - lo) * 1.000001 + 1e-12)  # in [band, band + 1): one sort
    v = values[np.argsort(key)]
    start = np.cumsum(count) - count
    ok = count > 0
    med = np.zeros(count.size)
    med[ok] = 0.5 * (v[(start + (count - 1) // 2)[ok]] + v[(start + count // 2)[ok]])
    return med
