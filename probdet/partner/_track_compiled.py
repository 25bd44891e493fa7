"""Compiled twins of the partner position filters' per-frame kernels (:mod:`probdet.partner.track`).

A one-hour interaction log holds some 15,000 frames of one or two face reports, each a call of a
few people's filters, so the cost is that of the calls, not of the arithmetic. These twins do a
frame in one compiled call, one loop over the tracks and modes with the formulas of the numpy
forms inside:

- :func:`predict_loop`: the IMM mixing and each mode's prediction, the twin of
  :func:`probdet.partner.track._predict_numpy` (:func:`probdet.filters.imm_predict`);
- :func:`faces_loop`: the gating and greedy matching of a frame's face reports to the tracks,
  the new tracks, and each taken track's extended Kalman (Joseph-form) and mode-probability
  update, the twin of :func:`probdet.partner.track._faces_numpy` (the association of
  :func:`probdet.partner.association.associate` and :func:`probdet.filters.imm_update` with the
  face model as its measurement hook).

Both return what their numpy forms return, to rounding (tests/partner/test_partner_track.py
holds them to 1e-9). Only :mod:`probdet.partner.track` imports this module (see :mod:`probdet._jit`).
"""

from __future__ import annotations

import math

import numpy as np

from probdet._jit import jit

__all__ = ["predict_loop", "faces_loop"]

_LOG_2PI = math.log(2.0 * math.pi)
_PX, _PY, _VX, _VY, _HX, _HY, _U = range(7)


@jit(error_model="numpy")
def predict_loop(x, P, mu, F, Q, T):  # pragma: no cover - compiled
    """(N, M, n) states, (N, M, n, n) covariances and (N, M) mode probabilities after IMM mixing with the
    transition ``T`` (M, M) and each mode's motion ``F``, ``Q`` (M, n, n); covariances symmetrised."""
    N, M, n = x.shape
    xo = np.empty_like(x)
    Po = np.empty_like(P)
    muo = np.empty_like(mu)
    omega = np.empty((M, M))
    x0 = np.empty(n)
    P0 = np.empty((n, n))
    FP = np.empty((n, n))
    cbar = np.empty(M)
    for t in range(N):
        for j in range(M):
            c = 0.0
            for i in range(M):
                c += mu[t, i] * T[i, j]
            cbar[j] = c
        for j in range(M):
            for i in range(M):
                if cbar[j] > 0:
                    omega[i, j] = T[i, j] * mu[t, i] / cbar[j]
                else:
                    omega[i, j] = 1.0 if i == j else 0.0
        for j in range(M):
            for a in range(n):
                s = 0.0
                for i in range(M):
                    s += omega[i, j] * x[t, i, a]
                x0[a] = s
            for a in range(n):
                for b in range(n):
                    s = 0.0
                    for i in range(M):
                        s += omega[i, j] * P[t, i, a, b]
                    d = 0.0
                    for i in range(M):
                        d += omega[i, j] * (x[t, i, a] - x0[a]) * (x[t, i, b] - x0[b])
                    P0[a, b] = s + d
            for a in range(n):
                for b in range(a):
                    v = 0.5 * (P0[a, b] + P0[b, a])
                    P0[a, b] = v
                    P0[b, a] = v
            for a in range(n):
                s = 0.0
                for b in range(n):
                    s += F[j, a, b] * x0[b]
                xo[t, j, a] = s
                for b in range(n):
                    s = 0.0
                    for k in range(n):
                        s += F[j, a, k] * P0[k, b]
                    FP[a, b] = s
            for a in range(n):
                for b in range(a + 1):
                    s = 0.0
                    for k in range(n):
                        s += FP[a, k] * F[j, b, k]
                    s += 0.5 * (Q[j, a, b] + Q[j, b, a])
                    Po[t, j, a, b] = s
                    Po[t, j, b, a] = s
        for j in range(M):
            muo[t, j] = cbar[j]
    return xo, Po, muo


@jit(error_model="numpy")
def _face_model(xm, H):  # pragma: no cover - compiled
    """Predicted (bearing [rad], range [m]) of the face of state ``xm`` (n,); fills its Jacobian ``H`` (2, n)."""
    X = xm[_PX] + xm[_HX]
    Y = xm[_PY] + xm[_HY]
    r2 = max(X * X + Y * Y, 1e-6)
    r = math.sqrt(r2)
    g = math.exp(xm[_U])
    H[:, :] = 0.0
    H[0, _PX] = -Y / r2
    H[0, _HX] = -Y / r2
    H[1, _PX] = g * X / r
    H[1, _HX] = g * X / r
    H[0, _PY] = X / r2
    H[0, _HY] = X / r2
    H[1, _PY] = g * Y / r
    H[1, _HY] = g * Y / r
    H[1, _U] = g * r
    return math.atan2(Y, X), g * r


@jit(error_model="numpy")
def _wrap(a):  # pragma: no cover - compiled
    return np.remainder(a + math.pi, 2 * math.pi) - math.pi


@jit(error_model="numpy")
def _associate(x, P, mu, zb, zr, bvar, rvar, gate):  # pragma: no cover - compiled
    """(M,) track taken by each report, -1 for none: gate and greedy matching (see ``associate``)."""
    N, M, n = x.shape
    R = zb.shape[0]
    T = N * M
    H = np.empty((2, n))
    HP = np.empty((2, n))
    ztb = np.empty(T)
    ztr = np.empty(T)
    S00 = np.empty(T)
    S01 = np.empty(T)
    S10 = np.empty(T)
    S11 = np.empty(T)
    half = np.empty(T)
    for t in range(T):
        tr, md = t // M, t % M
        ztb[t], ztr[t] = _face_model(x[tr, md], H)
        for i in range(2):
            for j in range(n):
                s = 0.0
                for k in range(n):
                    s += H[i, k] * P[tr, md, k, j]
                HP[i, j] = s
        v = np.zeros((2, 2))
        for i in range(2):
            for j in range(2):
                s = 0.0
                for k in range(n):
                    s += HP[i, k] * H[j, k]
                v[i, j] = s
        S00[t], S01[t], S10[t], S11[t] = v[0, 0], v[0, 1], v[1, 0], v[1, 1]
        half[t] = min(math.sqrt(gate * (v[0, 0] + bvar)) * (1.0 + 1e-9), math.pi)
    D2 = np.full((R, T), np.inf)
    LL = np.full((R, T), -np.inf)
    for m in range(R):
        w = _wrap(zb[m])
        for t in range(T):
            inside = False
            for turn in (-2.0 * math.pi, 0.0, 2.0 * math.pi):
                e = w + turn
                if ztb[t] - half[t] <= e <= ztb[t] + half[t]:
                    inside = True
            if not inside:
                continue
            nu0 = _wrap(zb[m] - ztb[t])
            nu1 = zr[m] - ztr[t]
            s00, s01, s10, s11 = S00[t] + bvar, S01[t] + 0.0, S10[t] + 0.0, S11[t] + rvar[m]
            det = s00 * s11 - s01 * s10
            d2 = (s11 * nu0**2 - (s01 + s10) * nu0 * nu1 + s00 * nu1**2) / det
            D2[m, t] = d2
            LL[m, t] = -0.5 * d2 - 0.5 * math.log(det) - _LOG_2PI
    gated = np.zeros((R, N), dtype=np.bool_)
    score = np.empty((R, N))
    rank = np.empty((R, N))
    for m in range(R):
        top = -np.inf
        for t in range(T):
            top = max(top, LL[m, t])
        if not math.isfinite(top):
            top = 0.0
        for tr in range(N):
            d2min = np.inf
            q = 0.0
            for md in range(M):
                d2min = min(d2min, D2[m, tr * M + md])
                q += math.exp(LL[m, tr * M + md] - top) * mu[tr, md]
            gated[m, tr] = d2min <= gate
            score[m, tr] = math.log(max(q, 1e-300))
            rank[m, tr] = score[m, tr] + top
    return _match(gated, score, rank)


@jit(error_model="numpy")
def _match(gated, score, rank):  # pragma: no cover - compiled
    """The twin of :func:`probdet.partner.association.match`."""
    R, N = gated.shape
    take = np.full(R, -1)
    open_r = np.ones(R, dtype=np.bool_)
    open_t = np.ones(N, dtype=np.bool_)
    best = np.empty(R, dtype=np.int64)
    ok = np.zeros(R, dtype=np.bool_)
    while True:
        anyok = False
        for m in range(R):
            ok[m] = False
            best[m] = -1
            if not open_r[m]:
                continue
            bs = -np.inf
            for tr in range(N):
                if gated[m, tr] and open_t[tr] and (best[m] < 0 or score[m, tr] > bs):
                    bs, best[m] = score[m, tr], tr
            ok[m] = best[m] >= 0 and math.isfinite(bs)
            anyok = anyok or ok[m]
        if not anyok:
            return take
        top = np.full(N, -np.inf)
        for m in range(R):
            if ok[m]:
                top[best[m]] = max(top[best[m]], rank[m, best[m]])
        first = np.full(N, R)
        for m in range(R):
            if ok[m] and rank[m, best[m]] == top[best[m]]:
                first[best[m]] = min(first[best[m]], m)
        for m in range(R):
            if ok[m] and first[best[m]] == m:
                take[m] = best[m]
                open_r[m] = False
                open_t[best[m]] = False


@jit(error_model="numpy")
def faces_loop(x, P, mu, zb, zr, bvar, ra, rb, gate, P0, mu0):  # pragma: no cover - compiled
    """Tracks (x, P, mu) after one frame's face reports ``zb``, ``zr`` (R,): ``(take, x, P, mu, ok)``.

    ``take`` (R,) is each report's track (new tracks appended in report order, at the report's
    position with covariance ``P0`` (n, n) and mode probabilities ``mu0`` (M,)); ``ok`` is False when
    some innovation covariance is not positive definite (the numpy form then names it).
    """
    N, M, n = x.shape
    R = zb.shape[0]
    rvar = np.empty(R)
    for m in range(R):
        s = ra + rb * zr[m] * zr[m]
        rvar[m] = s * s
    take = _associate(x, P, mu, zb, zr, bvar, rvar, gate) if N > 0 else np.full(R, -1)
    births = 0
    for m in range(R):
        if take[m] < 0:
            take[m] = N + births
            births += 1
    xo = np.empty((N + births, M, n))
    Po = np.empty((N + births, M, n, n))
    muo = np.empty((N + births, M))
    xo[:N] = x
    Po[:N] = P
    muo[:N] = mu
    for m in range(R):
        j = take[m]
        if j >= N:
            for md in range(M):
                xo[j, md, :] = 0.0
                xo[j, md, _PX] = zr[m] * math.cos(zb[m])
                xo[j, md, _PY] = zr[m] * math.sin(zb[m])
                Po[j, md] = P0
                muo[j, md] = mu0[md]
    H = np.empty((2, n))
    HP = np.empty((2, n + 1))
    L = np.empty((2, 2))
    W = np.empty((2, n + 1))
    X = np.empty((2, n + 1))
    K = np.empty((n, 2))
    A = np.empty((n, n))
    AP = np.empty((n, n))
    Rm = np.zeros((2, 2))
    ll = np.empty(M)
    for m in range(R):
        j = take[m]
        Rm[0, 0], Rm[1, 1] = bvar, rvar[m]
        for md in range(M):
            xm = xo[j, md].copy()
            Pm = Po[j, md].copy()
            zpb, zpr = _face_model(xm, H)
            y0, y1 = _wrap(zb[m] - zpb), zr[m] - zpr
            for i in range(2):
                HP[i, n] = y0 if i == 0 else y1
                for c in range(n):
                    s = 0.0
                    for k in range(n):
                        s += H[i, k] * Pm[k, c]
                    HP[i, c] = s
            S = np.empty((2, 2))
            for i in range(2):
                for c in range(i + 1):
                    s = Rm[i, c]
                    for k in range(n):
                        s += HP[i, k] * H[c, k]
                    S[i, c] = s
                    S[c, i] = s
            if not S[0, 0] > 0:
                return take, xo, Po, muo, False
            L[0, 0] = math.sqrt(S[0, 0])
            L[1, 0] = S[1, 0] / L[0, 0]
            s = S[1, 1] - L[1, 0] * L[1, 0]
            if not s > 0:
                return take, xo, Po, muo, False
            L[1, 1] = math.sqrt(s)
            for c in range(n + 1):
                W[0, c] = HP[0, c] / L[0, 0]
                W[1, c] = (HP[1, c] - L[1, 0] * W[0, c]) / L[1, 1]
                X[1, c] = W[1, c] / L[1, 1]
                X[0, c] = (W[0, c] - L[1, 0] * X[1, c]) / L[0, 0]
            for i in range(n):
                K[i, 0], K[i, 1] = X[0, i], X[1, i]
            d2 = W[0, n] * W[0, n] + W[1, n] * W[1, n]
            ll[md] = -0.5 * (d2 + 2.0 * math.log(L[0, 0] * L[1, 1]) + 2 * _LOG_2PI)
            for i in range(n):
                xo[j, md, i] = xm[i] + K[i, 0] * y0 + K[i, 1] * y1
            for i in range(n):
                for c in range(n):
                    A[i, c] = (1.0 if i == c else 0.0) - K[i, 0] * H[0, c] - K[i, 1] * H[1, c]
            for i in range(n):
                for c in range(n):
                    s = 0.0
                    for k in range(n):
                        s += A[i, k] * Pm[k, c]
                    AP[i, c] = s
            for i in range(n):
                for c in range(i + 1):
                    s = 0.0
                    for k in range(n):
                        s += AP[i, k] * A[c, k]
                    s += K[i, 0] * Rm[0, 0] * K[c, 0] + K[i, 1] * Rm[1, 1] * K[c, 1]
                    Po[j, md, i, c] = s
                    Po[j, md, c, i] = s
        top = -np.inf
        for md in range(M):
            ll[md] = math.log(muo[j, md]) + ll[md] if muo[j, md] > 0 else -np.inf
            top = max(top, ll[md])
        total = 0.0
        for md in range(M):
            ll[md] = math.exp(ll[md] - top)
            total += ll[md]
        for md in range(M):
            muo[j, md] = ll[md] / total
    return take, xo, Po, muo, True
