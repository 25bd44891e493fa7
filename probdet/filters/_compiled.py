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
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np

try:
    import numba
except ImportError:  # pragma: no cover - numba is a dependency; this keeps numpy as the fallback
    numba = None

__all__ = ["AVAILABLE", "update_flat", "predict_flat"]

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
