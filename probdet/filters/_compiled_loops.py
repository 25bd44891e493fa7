"""The Numba loops behind :mod:`probdet.filters._compiled`: one loop per kernel over the flat filter batch.

Each kernel is one loop over the filters with the reference's formulas inside, per filter: the
Joseph-form update (``y = z - H x``, ``S = H P H^T + R``, its Cholesky factor ``L``, the solve
``S [K^T | S^-1 y] = [H P | y]`` by forward and back substitution, ``d2 = |L^-1 y|^2``,
``log|S| = 2 sum log L_ii``, ``P+ = A P A^T + K R K^T`` with ``A = I - K H`` formed first), the
prediction (``F P`` and the upper triangle of ``(F P) F^T + Q``), and one whole IMM cycle (mixing,
prediction, update, model probabilities in the log domain), the compiled form of
``imm_update(imm_predict(...))``. Covariances leave exactly symmetric (upper triangle mirrored).

Sizes and switches: the state and measurement dimensions, the number of models, and the switches
(``F`` is the identity, ``T`` mixes, ``z`` is the innovation) reach the loops as the lengths of
tuples (``dims_n``, ``flag_mix``, ...), which are part of a kernel's type, so each combination
gets its own machine code with constant loop bounds (the small loops unroll, the switches cost
nothing), and the cache on disk (``cache=True``) keys each by its own signature.
Only :mod:`probdet.filters._compiled` imports this module.
"""

from __future__ import annotations

import math

import numpy as np

from probdet._jit import jit
from probdet.filters import _reference

_LOG_2PI = _reference.LOG_2PI


_jit = jit(error_model="numpy")


@_jit
def _update_loop(
    dims_n,
    dims_m,
    x,
    P,
    z,
    H,
    R,
    measured,
    flag_given,  # pragma: no cover - compiled
    xo,
    Po,
    yo,
    So,
    Ko,
    d2o,
    llo,
):
    """Fill the outputs for every filter (``given``: ``z`` is the innovation); returns the index of the
    first filter whose ``S`` is not positive definite, or -1."""
    n, m, given = len(dims_n), len(dims_m), len(flag_given) == 1
    B = x.shape[0]
    kh, kr = H.shape[0], R.shape[0]
    HP = np.empty((m, n + 1))  # rows of [H P | y]
    L = np.empty((m, m))
    W = np.empty((m, n + 1))
    X = np.empty((m, n + 1))
    A = np.empty((n, n))
    AP = np.empty((n, n))
    KR = np.empty((n, m))
    for b in range(B):
        hb, rb = b % kh, b % kr
        meas = measured[b]
        for i in range(m):  # H P (P symmetric) and the innovation
            hx = 0.0
            for k in range(n):
                hx += H[hb, i, k] * x[b, k]
            HP[i, n] = (z[b, i] if given else z[b, i] - hx) if meas else 0.0
            for j in range(n):
                s = 0.0
                for k in range(n):
                    s += H[hb, i, k] * P[b, k, j]
                HP[i, j] = s
        for i in range(m):  # S = H P H^T + (R + R^T) / 2, exactly symmetric
            for j in range(i + 1):
                s = 0.5 * (R[rb, i, j] + R[rb, j, i])
                for k in range(n):
                    s += HP[i, k] * H[hb, j, k]
                So[b, i, j] = s
                So[b, j, i] = s
        for i in range(m):  # Cholesky-Banachiewicz
            for j in range(i + 1):
                s = So[b, i, j]
                for k in range(j):
                    s -= L[i, k] * L[j, k]
                if i == j:
                    if not s > 0.0:
                        return b
                    L[i, i] = math.sqrt(s)
                else:
                    L[i, j] = s / L[j, j]
        for c in range(n + 1):  # L W = [H P | y], then L^T X = W
            for i in range(m):
                s = HP[i, c]
                for k in range(i):
                    s -= L[i, k] * W[k, c]
                W[i, c] = s / L[i, i]
            for i in range(m - 1, -1, -1):
                s = W[i, c]
                for k in range(i + 1, m):
                    s -= L[k, i] * X[k, c]
                X[i, c] = s / L[i, i]
        for i in range(n):  # K = (S^-1 H P)^T
            for j in range(m):
                Ko[b, i, j] = X[j, i]
        if not meas:
            for i in range(n):
                xo[b, i] = x[b, i]
                for j in range(n):
                    Po[b, i, j] = P[b, i, j]
            for i in range(m):
                yo[b, i] = math.nan
            d2o[b] = math.nan
            llo[b] = math.nan
            continue
        d2 = 0.0
        det_l = 1.0  # |L|: one logarithm per filter, unless the product leaves the float range
        for i in range(m):
            d2 += W[i, n] * W[i, n]
            det_l *= L[i, i]
            yo[b, i] = HP[i, n]
        if 1e-300 < det_l < 1e300:
            logdet = 2.0 * math.log(det_l)
        else:
            logdet = 0.0
            for i in range(m):
                logdet += 2.0 * math.log(L[i, i])
        d2o[b] = d2
        llo[b] = -0.5 * (d2 + logdet + m * _LOG_2PI)
        for i in range(n):
            s = x[b, i]
            for j in range(m):
                s += Ko[b, i, j] * HP[j, n]
            xo[b, i] = s
        for i in range(n):  # A = I - K H
            for j in range(n):
                s = 1.0 if i == j else 0.0
                for k in range(m):
                    s -= Ko[b, i, k] * H[hb, k, j]
                A[i, j] = s
        for i in range(n):  # A P
            for j in range(n):
                s = 0.0
                for k in range(n):
                    s += A[i, k] * P[b, k, j]
                AP[i, j] = s
        for i in range(n):  # K R
            for j in range(m):
                s = 0.0
                for k in range(m):
                    s += Ko[b, i, k] * R[rb, k, j]
                KR[i, j] = s
        for i in range(n):  # A P A^T + K R K^T, upper triangle, mirrored
            for j in range(i, n):
                s = 0.0
                for k in range(n):
                    s += AP[i, k] * A[j, k]
                for k in range(m):
                    s += KR[i, k] * Ko[b, j, k]
                Po[b, i, j] = s
                Po[b, j, i] = s
    return -1


@_jit
def _predict_loop(dims_n, x, P, F, Q, Bu, flag_identity, xo, Po):  # pragma: no cover - compiled
    """``F``, ``Q`` and ``Bu`` are (K, ...) with K dividing B: filter b uses entry ``b % K``;
    ``identity``: ``F`` is exactly I (a static model), no products."""
    n, identity = len(dims_n), len(flag_identity) == 1
    B = x.shape[0]
    kf, kq, ku = F.shape[0], Q.shape[0], Bu.shape[0]
    FP = np.empty((n, n))
    for b in range(B):
        fb, qb, ub = b % kf, b % kq, b % ku
        if identity:
            for i in range(n):
                xo[b, i] = x[b, i] + Bu[ub, i]
                for j in range(i, n):
                    s = P[b, i, j] + 0.5 * (Q[qb, i, j] + Q[qb, j, i])
                    Po[b, i, j] = s
                    Po[b, j, i] = s
            continue
        for i in range(n):
            s = Bu[ub, i]
            for k in range(n):
                s += F[fb, i, k] * x[b, k]
            xo[b, i] = s
            for j in range(n):
                s = 0.0
                for k in range(n):
                    s += F[fb, i, k] * P[b, k, j]
                FP[i, j] = s
        for i in range(n):  # (F P) F^T + Q, upper triangle, mirrored
            for j in range(i, n):
                s = 0.5 * (Q[qb, i, j] + Q[qb, j, i])
                for k in range(n):
                    s += FP[i, k] * F[fb, j, k]
                Po[b, i, j] = s
                Po[b, j, i] = s


@_jit
def _cycle_loop(
    dims_n,
    dims_m,
    dims_M,
    x,
    P,
    mu,
    T,
    F,
    Q,
    Bu,
    z,
    H,
    R,  # pragma: no cover - compiled
    measured,
    flag_identity,
    flag_mix,
):
    """x (N, M, n), P (N, M, n, n), mu (N, M), T (M, M), z (N, m), measured (N,); F, Q, Bu, H, R flat
    (K, ...) over the N M filters (entry b % K); ``mix`` False: T is the identity. Returns the flat
    index (track * M + model) of the first filter whose S is not positive definite (-1: none) and the
    outputs."""
    n, m, M, mix = len(dims_n), len(dims_m), len(dims_M), len(flag_mix) == 1
    N = mu.shape[0]
    B = N * M
    cbar, x0, P0 = np.empty((N, M)), np.empty((N, M, n)), np.empty((N, M, n, n))
    xp, Pp, zz, mm = np.empty((B, n)), np.empty((B, n, n)), np.empty((B, m)), np.empty(B, dtype=np.bool_)
    xo, Po, yo, So, Ko = (
        np.empty((B, n)),
        np.empty((B, n, n)),
        np.empty((B, m)),
        np.empty((B, m, m)),
        np.empty((B, n, m)),
    )
    d2o, llo, muo, llmix = np.empty(B), np.empty(B), np.empty((N, M)), np.empty(N)
    for t in range(N):
        for j in range(M):
            c = 0.0
            for i in range(M):
                c += T[i, j] * mu[t, i]
            cbar[t, j] = c if mix else mu[t, j]
            if not mix:
                for a in range(n):
                    x0[t, j, a] = x[t, j, a]
                    for b in range(n):
                        P0[t, j, a, b] = P[t, j, a, b]
                continue
            for a in range(n):  # x0_j = sum_i omega_ij x_i
                s = 0.0
                for i in range(M):
                    w = (T[i, j] * mu[t, i] / c) if c > 0.0 else (1.0 if i == j else 0.0)
                    s += w * x[t, i, a]
                x0[t, j, a] = s
            for a in range(n):  # P0_j = sum_i omega_ij (P_i + dx dx^T), upper triangle, mirrored
                for b in range(a, n):
                    s = 0.0
                    for i in range(M):
                        w = (T[i, j] * mu[t, i] / c) if c > 0.0 else (1.0 if i == j else 0.0)
                        da = x[t, i, a] - x0[t, j, a]
                        db = x[t, i, b] - x0[t, j, b]
                        s += w * (0.5 * (P[t, i, a, b] + P[t, i, b, a]) + da * db)
                    P0[t, j, a, b] = s
                    P0[t, j, b, a] = s
        for j in range(M):
            mm[t * M + j] = measured[t]
            for i in range(m):
                zz[t * M + j, i] = z[t, i]
    _predict_loop(dims_n, x0.reshape((B, n)), P0.reshape((B, n, n)), F, Q, Bu, flag_identity, xp, Pp)
    bad = _update_loop(dims_n, dims_m, xp, Pp, zz, H, R, mm, (), xo, Po, yo, So, Ko, d2o, llo)
    if bad >= 0:
        return bad, xo, Po, yo, So, Ko, d2o, llo, muo, cbar, llmix
    for t in range(N):
        if not measured[t]:
            for j in range(M):
                muo[t, j] = cbar[t, j]
            llmix[t] = math.nan
            continue
        top = -math.inf
        for j in range(M):  # log-sum-exp of log cbar_j + log L_j; a model of probability 0 stays at 0
            lj = math.log(cbar[t, j]) + llo[t * M + j] if cbar[t, j] > 0.0 else -math.inf
            muo[t, j] = lj
            top = max(top, lj)
        total = 0.0
        for j in range(M):
            muo[t, j] = math.exp(muo[t, j] - top)
            total += muo[t, j]
        for j in range(M):
            muo[t, j] /= total
        llmix[t] = top + math.log(total)
    return -1, xo, Po, yo, So, Ko, d2o, llo, muo, cbar, llmix
