"""Which report goes to which track: candidate pairs by bearing, and one-to-one matching.

Helpers of the per-person position filters (:mod:`probdet.partner.track`) for the reports of
one frame, vectorised over reports and tracks.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["bearing_pairs", "match"]


def bearing_pairs(zb: np.ndarray, tb: np.ndarray, half: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pairs (report, track) whose bearings [rad], ``zb`` (M,) and ``tb`` (T,), differ by at most ``half`` (T,) [rad].

    Bearings are compared on the circle. Returns the report and track indices, (P,) each, by
    track; a pair may appear twice when ``half >= pi``. The cost is that of sorting the reports
    plus the number of pairs.

    Examples
    --------
    >>> r, t = bearing_pairs(np.array([0.0, 3.1, -3.1]), np.array([3.14, 0.0]), np.array([0.1, 0.5]))
    >>> sorted(zip(r.tolist(), t.tolist()))
    [(0, 1), (1, 0), (2, 0)]
    """
    wrap = np.remainder(zb + math.pi, 2 * math.pi) - math.pi
    order = np.argsort(wrap)
    ext = np.concatenate([wrap[order] - 2 * math.pi, wrap[order], wrap[order] + 2 * math.pi])
    lo = np.searchsorted(ext, tb - np.minimum(half, math.pi), side="left")
    n = np.searchsorted(ext, tb + np.minimum(half, math.pi), side="right") - lo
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
