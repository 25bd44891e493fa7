"""Which report goes to which track: candidate pairs by bearing, and one-to-one matching.

Helpers of the per-person position filters (:mod:`probdet.partner.track`) for the reports of
one frame, vectorised over reports and tracks.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

__all__ = ["bearing_pairs", "match", "associate"]

_ALL_PAIRS = 256  # up to this many (report, track) pairs, bearing_pairs compares them all at once


def bearing_pairs(zb: np.ndarray, tb: np.ndarray, half: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (report, track) whose bearings [rad], ``zb`` (M,) and ``tb`` (T,), differ by at most ``half`` (T,) [rad].

    Bearings are compared on the circle. Returns the report and track indices, (P,) each, in no
    set order; a pair may appear twice when ``half >= pi``. A few pairs are all compared at once;
    beyond that the cost is that of sorting the reports plus the number of pairs.

    Examples
    --------
    >>> r, t = bearing_pairs(np.array([0.0, 3.1, -3.1]), np.array([3.14, 0.0]), np.array([0.1, 0.5]))
    >>> sorted(zip(r.tolist(), t.tolist()))
    [(0, 1), (1, 0), (2, 0)]
    """
    wrap = np.remainder(zb + math.pi, 2 * math.pi) - math.pi
    h = np.minimum(half, math.pi)
    if zb.size * tb.size <= _ALL_PAIRS:  # a few people: every pair compared
        inside = np.zeros((zb.size, tb.size), dtype=bool)
        for turn in (-2 * math.pi, 0.0, 2 * math.pi):
            e = (wrap + turn)[:, None]
            inside |= (tb - h <= e) & (e <= tb + h)
        return np.nonzero(inside)
    order = np.argsort(wrap)
    ext = np.concatenate([wrap[order] - 2 * math.pi, wrap[order], wrap[order] + 2 * math.pi])
    lo = np.searchsorted(ext, tb - h, side="left")
    n = np.searchsorted(ext, tb + h, side="right") - lo
    pt = np.repeat(np.arange(tb.size), n)
    pos = np.arange(pt.size) - np.repeat(np.cumsum(n) - n - lo, n)
    return np.tile(order, 3)[pos], pt


def match(gated: np.ndarray, score: np.ndarray, rank: np.ndarray) -> np.ndarray:
    """(M,) track taken by each of M reports, -1 for none: each track takes at most one report.

    ``gated`` (M, N) says which pairs may match; ``score`` (M, N) ranks a report's tracks and
    ``rank`` (M, N) a track's reports. Mutually best pairs are matched, round after round, which
    is the greedy matching; with disjoint gates every report takes its best track. Ties go to
    the earlier report.

    Examples
    --------
    >>> g = np.ones((2, 2), dtype=bool)
    >>> sc = np.array([[0.0, -1.0], [-0.5, -3.0]])   # both prefer track 0; report 0 fits it better
    >>> match(g, sc, sc).tolist()
    [0, 1]
    """
    M, N = gated.shape
    if M == 1:  # one report (most frames): its best gated track
        cand = np.where(gated[0], score[0], -np.inf)
        best = int(np.argmax(cand)) if N else 0
        return np.array([best if N and np.isfinite(cand[best]) else -1])
    take = np.full(M, -1)
    open_r, open_t = np.ones(M, dtype=bool), np.ones(N, dtype=bool)
    rows = np.arange(M)
    while True:
        cand = np.where(gated & open_r[:, None] & open_t[None, :], score, -np.inf)
        best = np.argmax(cand, axis=1)
        ok = np.isfinite(cand[rows, best])
        if not ok.any():
            return take
        r = np.where(ok, rank[rows, best], -np.inf)
        top = np.full(N, -np.inf)
        np.maximum.at(top, best[ok], r[ok])
        win = ok & (r == top[best])
        first = np.full(N, M)
        np.minimum.at(first, best[win], rows[win])  # ties: the earlier report
        win &= first[best] == rows
        take[win] = best[win]
        open_r[win] = False
        open_t[best[win]] = False


def associate(
    zm: np.ndarray,
    R: np.ndarray,
    z: np.ndarray,
    HPH: np.ndarray,
    mu: np.ndarray,
    gate_chi2: float,
    bearing_var: float,
    residual: Callable[[np.ndarray, np.ndarray], np.ndarray],
) -> np.ndarray:
    """(R,) track taken by each of a frame's R reports, -1 for none: the gate, then the greedy :func:`match`.

    ``zm`` (R, 2) the reports (bearing [rad], range [m]) and ``R`` (R, 2, 2) their noise, whose bearing
    variance is ``bearing_var``; ``z`` (N M, 2) the reports predicted by each of N tracks' M modes (track-major)
    and ``HPH`` (N M, 2, 2) their covariances; ``mu`` (N, M) the mode probabilities; ``residual(a, b)`` the
    reports' difference (the bearing wrapped). A track is gated for a report when some mode's Mahalanobis
    distance is within ``gate_chi2``; each report ranks its tracks by the mode mixture's likelihood. Only pairs
    within a track-mode's bearing window are evaluated (:func:`bearing_pairs`; outside it the distance exceeds
    the gate).
    """
    N, M = mu.shape
    n_r = zm.shape[0]
    # d2 >= nu_b^2 / S_bb: only reports within a track-mode's bearing window can pass its gate
    half = np.sqrt(gate_chi2 * (HPH[:, 0, 0] + bearing_var)) * (1.0 + 1e-9)
    pr, pt = bearing_pairs(zm[:, 0], z[:, 0], half)
    nu = residual(zm[pr], z[pt])
    S = HPH[pt] + R[pr]
    det = S[:, 0, 0] * S[:, 1, 1] - S[:, 0, 1] * S[:, 1, 0]
    d2 = (
        S[:, 1, 1] * nu[:, 0] ** 2 - (S[:, 0, 1] + S[:, 1, 0]) * nu[:, 0] * nu[:, 1] + S[:, 0, 0] * nu[:, 1] ** 2
    ) / det
    D2, ll = np.full((n_r, N * M), np.inf), np.full((n_r, N * M), -np.inf)
    D2[pr, pt], ll[pr, pt] = d2, -0.5 * d2 - 0.5 * np.log(det) - math.log(2 * math.pi)
    gated = D2.reshape(n_r, N, M).min(axis=2) <= gate_chi2  # (R, N): some mode passes
    top = ll.max(axis=1, keepdims=True)
    top = np.where(np.isfinite(top), top, 0.0)
    e = np.exp(ll - top).reshape(n_r, N, M)
    score = np.log(np.maximum((e * mu[None]).sum(axis=2), 1e-300))
    return match(gated, score, score + top)
