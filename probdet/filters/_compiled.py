"""The Joseph-form Kalman update compiled with Numba: one loop over the filters, small loops inside.

The numpy kernels of :mod:`probdet.filters._kernels` pay numpy's per-call overhead some fifty
times per update whatever the batch; for the hundreds of tiny filters of a detector frame that
overhead is most of the cost. Here each filter's update is a few hundred floating-point operations
in compiled loops: ``y = z - H x``, ``S = H P H^T + R``, its Cholesky factor ``L``, the solve
``S [K^T | S^-1 y] = [H P | y]`` by forward and back substitution (never an inverse),
``d2 = |L^-1 y|^2``, ``log|S| = 2 sum log L_ii``, and ``P+ = A P A^T + K R K^T`` with
``A = I - K H`` formed first, the product form the numpy paths use (exactly symmetric: the upper
triangle is copied onto the lower).

:func:`predict_flat` is the prediction ``x' = F x + Bu``, ``P' = F P F^T + Q`` the same way: per
filter ``F P`` and the upper triangle of ``(F P) F^T``, mirrored.

:func:`update_flat` takes flat batches: ``x`` (B, n), ``P`` (B, n, n), ``z`` (B, m), ``H``
(K, m, n) and ``R`` (K', m, m), each K dividing B with filter b taking entry ``b % K`` (1: shared
by all filters; B: one each; M: per model of an (N, M) batch), and ``measured`` (B,), all
C-contiguous float64 (bool for ``measured``). :data:`AVAILABLE` is False when Numba cannot be
imported; the numpy kernels are then used.

:func:`imm_cycle_flat` is one whole IMM cycle of N tracks under M models in one compiled call: the
mixing, the two loops above over the N M model-conditioned filters, and the model-probability
update in the log domain (what :func:`probdet.filters.imm_step` runs).
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np

try:
    import numba
except ImportError:  # pragma: no cover - numba is a dependency; this keeps numpy as the fallback
    numba = None

__all__ = ["AVAILABLE", "update_flat", "predict_flat", "imm_cycle_flat"]

AVAILABLE = numba is not None
_LOG_2PI = math.log(2.0 * math.pi)


@cache
def _kernel(n: int, m: int):
    """The update loop compiled for n states and m measurements (compile-time constants, so that
    the small loops unroll; about a second to compile, once per process and size)."""

    def loop(x, P, z, H, R, measured, xo, Po, yo, So, Ko, d2o, llo):  # pragma: no cover - compiled
        """Fill the outputs for every filter; returns the index of the first filter whose ``S`` is not
        positive definite, or -1."""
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
                HP[i, n] = (z[b, i] - hx) if meas else 0.0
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

    return numba.njit(nogil=True, error_model="numpy")(loop)


def update_flat(x: np.ndarray, P: np.ndarray, z: np.ndarray, H: np.ndarray, R: np.ndarray,
                measured: np.ndarray) -> tuple[dict[str, np.ndarray], int]:
    """The Joseph-form update of B filters (shapes in the module docstring).

    Returns the outputs ``x, P, y, S, K, d2, log_likelihood`` (flat, B leading) and the index of
    the first filter whose innovation covariance is not positive definite (-1: none; the outputs
    are then incomplete).
    """
    B, n = x.shape
    m = z.shape[1]
    out = {"x": np.empty((B, n)), "P": np.empty((B, n, n)), "y": np.empty((B, m)),
           "S": np.empty((B, m, m)), "K": np.empty((B, n, m)), "d2": np.empty(B),
           "log_likelihood": np.empty(B)}
    bad = _kernel(n, m)(x, P, z, H, R, measured, out["x"], out["P"], out["y"], out["S"], out["K"],
                       out["d2"], out["log_likelihood"])
    return out, int(bad)


@cache
def _predict_kernel(n: int, identity: bool):
    """The prediction loop compiled for n states; ``identity`` (a static model, ``F = I``) skips the
    products."""

    def loop(x, P, F, Q, Bu, xo, Po):  # pragma: no cover - compiled
        """``F``, ``Q`` and ``Bu`` are (K, ...) with K dividing B: filter b uses entry ``b % K``."""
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

    return numba.njit(nogil=True, error_model="numpy")(loop)


def predict_flat(x: np.ndarray, P: np.ndarray, F: np.ndarray, Q: np.ndarray, Bu: np.ndarray,
                 identity: bool) -> tuple[np.ndarray, np.ndarray]:
    """The prediction of B filters: ``x`` (B, n), ``P`` (B, n, n); ``F``, ``Q`` (K, n, n) and ``Bu``
    (K, n), each with its own K dividing B, filter b taking entry ``b % K`` (K = 1: shared; K = B:
    per filter; K = M for the M models of an (N, M) batch). ``identity`` says ``F`` is exactly the
    identity. All C-contiguous float64; returns ``x'`` (B, n) and the exactly symmetric ``P'``
    (B, n, n) (``Q`` enters as ``(Q + Q^T) / 2``, as the numpy path's re-symmetrisation has it)."""
    B, n = x.shape
    xo, Po = np.empty((B, n)), np.empty((B, n, n))
    _predict_kernel(n, identity)(x, P, F, Q, Bu, xo, Po)
    return xo, Po


@cache
def _cycle_kernel(n: int, m: int, M: int, identity: bool, mix: bool):
    """One IMM cycle compiled for n states, m measurements and M models; ``identity``: every F is I;
    ``mix``: the transition matrix is not the identity (else each model keeps its own estimate)."""
    predict = _predict_kernel(n, identity)
    update = _kernel(n, m)

    def loop(x, P, mu, T, F, Q, Bu, z, H, R, measured):  # pragma: no cover - compiled
        """x (N, M, n), P (N, M, n, n), mu (N, M), T (M, M), z (N, m), measured (N,); F, Q, Bu, H,
        R flat (K, ...) over the N M filters (entry b % K). Returns the flat index (track * M +
        model) of the first filter whose S is not positive definite (-1: none) and the outputs."""
        N = x.shape[0]
        B = N * M
        cbar, x0, P0 = np.empty((N, M)), np.empty((N, M, n)), np.empty((N, M, n, n))
        xp, Pp, zz, mm = np.empty((B, n)), np.empty((B, n, n)), np.empty((B, m)), np.empty(B, dtype=np.bool_)
        xo, Po, yo, So, Ko = np.empty((B, n)), np.empty((B, n, n)), np.empty((B, m)), np.empty((B, m, m)), \
            np.empty((B, n, m))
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
        predict(x0.reshape((B, n)), P0.reshape((B, n, n)), F, Q, Bu, xp, Pp)
        bad = update(xp, Pp, zz, H, R, mm, xo, Po, yo, So, Ko, d2o, llo)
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

    return numba.njit(nogil=True, error_model="numpy")(loop)


def imm_cycle_flat(x: np.ndarray, P: np.ndarray, mu: np.ndarray, T: np.ndarray, F: np.ndarray, Q: np.ndarray,
                   Bu: np.ndarray, z: np.ndarray, H: np.ndarray, R: np.ndarray, measured: np.ndarray,
                   identity: bool, mix: bool) -> tuple[dict[str, np.ndarray], int]:
    """One IMM cycle of N tracks under M models.

    ``x`` (N, M, n), ``P`` (N, M, n, n), ``mu`` (N, M) the last posterior, ``T`` (M, M) the
    transition matrix, ``z`` (N, m), ``measured`` (N,) bool; ``F``, ``Q`` (K, n, n), ``Bu`` (K, n),
    ``H`` (K, m, n) and ``R`` (K, m, m) flat over the N M model-conditioned filters (track-major),
    each with its own K dividing N M, filter b taking entry ``b % K``. All C-contiguous float64.

    Returns the outputs (flat over the N M filters: ``x, P, y, S, K, d2, log_likelihood``; per
    track: ``mu`` (N, M) the posterior model probabilities, ``cbar`` (N, M) the predicted ones,
    ``log_likelihood_mixture`` (N,)) and the flat index of the first filter whose innovation
    covariance is not positive definite (-1: none; the outputs are then incomplete).
    """
    N, M, n = x.shape
    bad, *arrays = _cycle_kernel(n, z.shape[1], M, identity, mix)(x, P, mu, T, F, Q, Bu, z, H, R, measured)
    names = ("x", "P", "y", "S", "K", "d2", "log_likelihood", "mu", "cbar", "log_likelihood_mixture")
    return dict(zip(names, arrays, strict=True)), int(bad)
