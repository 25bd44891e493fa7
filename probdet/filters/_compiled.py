"""The compiled twins of the reference kernels (:mod:`probdet.filters._reference`), with Numba.

Each kernel is one loop over the filters with the reference's formulas inside, per filter: the
Joseph-form update (``y = z - H x``, ``S = H P H^T + R``, its Cholesky factor ``L``, the solve
``S [K^T | S^-1 y] = [H P | y]`` by forward and back substitution, ``d2 = |L^-1 y|^2``,
``log|S| = 2 sum log L_ii``, ``P+ = A P A^T + K R K^T`` with ``A = I - K H`` formed first), the
prediction (``F P`` and the upper triangle of ``(F P) F^T + Q``), and one whole IMM cycle (mixing,
prediction, update, model probabilities in the log domain), the compiled form of
``imm_update(imm_predict(...))``. Covariances leave exactly symmetric (upper triangle mirrored).

The public wrappers :func:`predict_arrays`, :func:`update_arrays` and :func:`imm_cycle` take the
reference's arguments, flatten the batch, and pass every matrix as a flat C-contiguous float64
stack of K entries, K dividing the batch, filter b taking entry ``b % K`` (K = 1: shared; K = B:
one each; K = M: per model of an (N, M) batch), so shared matrices are never copied out.

Sizes and switches: the state and measurement dimensions, the number of models, and the switches
(``F`` is the identity, ``T`` mixes, ``z`` is the innovation) reach the loops as the lengths of
tuples (``dims_n``, ``flag_mix``, ...), which are part of a kernel's type, so each combination
gets its own machine code with constant loop bounds (the small loops unroll, the switches cost
nothing), and the cache on disk (``cache=True``) keys each by its own signature. Only
:mod:`probdet.filters._dispatch` imports this module, at the first call that takes the compiled
path; ``import probdet.filters`` never imports Numba.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np

from probdet._jit import jit
from probdet.filters import _reference

__all__ = ["predict_arrays", "update_arrays", "imm_cycle"]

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


@cache
def _dims(k: int) -> tuple[int, ...]:
    """The tuple whose length carries a size into a kernel's type."""
    return (0,) * k


_ON, _OFF = (0,), ()  # a switch: its length (1 or 0) is part of the kernel's type


def _batch_shape(*shapes: tuple[int, ...]) -> tuple[int, ...]:
    """Broadcast of batch shapes; the common case (all equal or empty) without numpy."""
    full = max(shapes, key=len)
    if all(s == full or s == () for s in shapes):
        return full
    return tuple(np.broadcast_shapes(*shapes))


def _flat(A: np.ndarray, batch: tuple[int, ...], B: int, tail: int) -> np.ndarray:
    """``A`` (..., *core) broadcast to ``batch`` as a flat C-contiguous float64 (B, *core); a view when
    it is one already."""
    core = A.shape[A.ndim - tail :]
    if A.shape[: A.ndim - tail] != batch:
        A = np.broadcast_to(A, batch + core)
    return np.ascontiguousarray(A, dtype=np.float64).reshape((B,) + core)


def _periodic(A: np.ndarray, batch: tuple[int, ...], tail: int) -> np.ndarray:
    """``A`` (..., *core) broadcasting against ``batch`` as a flat stack (K, *core) whose entry ``b % K``
    belongs to flat filter b: K = 1 when shared, the product of the trailing batch axes ``A`` varies
    along when those are all it varies along, else the whole batch."""
    core = A.shape[A.ndim - tail :]
    lead = A.shape[: A.ndim - tail]
    while lead and lead[0] == 1:
        lead = lead[1:]
    if not lead or lead == batch[len(batch) - len(lead) :]:
        return np.ascontiguousarray(A, dtype=np.float64).reshape((math.prod(lead),) + core)
    return np.ascontiguousarray(np.broadcast_to(A, batch + core), dtype=np.float64).reshape((math.prod(batch),) + core)


@cache
def _eye_bytes(n: int) -> bytes:
    return np.eye(n).tobytes()


def is_identity(F: np.ndarray) -> bool:
    """True if the 2-D float64 ``F`` is exactly the identity (a byte comparison: no arithmetic)."""
    return F.ndim == 2 and F.shape[0] == F.shape[1] and F.dtype == np.float64 and F.tobytes() == _eye_bytes(F.shape[0])


@cache
def _no_control(n: int) -> np.ndarray:
    """The (1, n) zero control term (shared; the kernels never write to it)."""
    return np.zeros((1, n))


def predict_arrays(
    x: np.ndarray, P: np.ndarray, F: np.ndarray, Q: np.ndarray, Bu: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`probdet.filters._reference.predict_arrays`, compiled."""
    n = x.shape[-1]
    batch = _batch_shape(x.shape[:-1], P.shape[:-2], F.shape[:-2], Q.shape[:-2], () if Bu is None else Bu.shape[:-1])
    B = math.prod(batch)
    xo, Po = np.empty((B, n)), np.empty((B, n, n))
    _predict_loop(
        _dims(n),
        _flat(x, batch, B, 1),
        _flat(P, batch, B, 2),
        _periodic(F, batch, 2),
        _periodic(Q, batch, 2),
        _no_control(n) if Bu is None else _periodic(Bu, batch, 1),
        _ON if is_identity(F) else _OFF,
        xo,
        Po,
    )
    return xo.reshape(batch + (n,)), Po.reshape(batch + (n, n))


@cache
def _shapes(n: int, m: int) -> dict[str, tuple[int, ...]]:
    """Each output's shape per filter."""
    return {"x": (n,), "P": (n, n), "y": (m,), "S": (m, m), "K": (n, m), "d2": (), "log_likelihood": ()}


def update_arrays(
    x: np.ndarray,
    P: np.ndarray,
    z: np.ndarray,
    H: np.ndarray,
    R: np.ndarray,
    measured: np.ndarray | None,
    innovation: bool = False,
) -> dict[str, np.ndarray]:
    """:func:`probdet.filters._reference.update_arrays`, compiled (an indefinite ``S`` is handed to the
    reference, which names the filter and raises)."""
    n, m = x.shape[-1], z.shape[-1]
    batch = _batch_shape(
        x.shape[:-1], P.shape[:-2], z.shape[:-1], H.shape[:-2], R.shape[:-2], () if measured is None else measured.shape
    )
    B = math.prod(batch)
    mf = (
        np.ones(B, dtype=bool)
        if measured is None
        else np.ascontiguousarray(np.broadcast_to(measured, batch), dtype=bool).reshape(B)
    )
    out = {
        "x": np.empty((B, n)),
        "P": np.empty((B, n, n)),
        "y": np.empty((B, m)),
        "S": np.empty((B, m, m)),
        "K": np.empty((B, n, m)),
        "d2": np.empty(B),
        "log_likelihood": np.empty(B),
    }
    bad = _update_loop(
        _dims(n),
        _dims(m),
        _flat(x, batch, B, 1),
        _flat(P, batch, B, 2),
        _flat(z, batch, B, 1),
        _periodic(H, batch, 2),
        _periodic(R, batch, 2),
        mf,
        _ON if innovation else _OFF,
        *out.values(),
    )
    if bad >= 0:
        return _reference.update_arrays(x, P, z, H, R, measured, innovation)
    if len(batch) == 1:  # already (N, ...)
        return out
    shapes = _shapes(n, m)
    return {k: v.reshape(batch + shapes[k]) for k, v in out.items()}


def imm_cycle(
    x: np.ndarray,
    P: np.ndarray,
    mu: np.ndarray,
    T: np.ndarray,
    F: np.ndarray,
    Q: np.ndarray,
    Bu: np.ndarray | None,
    z: np.ndarray,
    H: np.ndarray,
    R: np.ndarray,
    measured: np.ndarray,
) -> dict[str, np.ndarray] | None:
    """One IMM cycle of N tracks under M models, compiled: ``imm_update(imm_predict(...))``.

    ``x`` (N, M, n), ``P`` (N, M, n, n), ``mu`` (N, M) the last posterior, ``T`` (M, M), ``z`` (N, m),
    ``measured`` (N,) bool; ``F``, ``Q``, ``Bu``, ``H``, ``R`` broadcasting against the (N, M) batch.
    Returns ``x, P, y, S, K, d2, log_likelihood`` shaped (N, M, ...), ``mu`` (N, M) the posterior
    model probabilities and ``log_likelihood_mixture`` (N,); None when some filter's innovation
    covariance is not positive definite (the caller runs the reference, which names it).
    """
    N, M, n = x.shape
    m = z.shape[1]
    batch = (N, M)
    c = np.ascontiguousarray
    bad, *arrays = _cycle_loop(
        _dims(n),
        _dims(m),
        _dims(M),
        c(x, dtype=np.float64),
        c(P, dtype=np.float64),
        c(mu, dtype=np.float64),
        c(T, dtype=np.float64),
        _periodic(F, batch, 2),
        _periodic(Q, batch, 2),
        _no_control(n) if Bu is None else _periodic(Bu, batch, 1),
        c(z, dtype=np.float64),
        _periodic(H, batch, 2),
        _periodic(R, batch, 2),
        c(measured, dtype=bool),
        _ON if is_identity(F) else _OFF,
        _OFF if is_identity(T) else _ON,
    )
    if bad >= 0:
        return None
    names = ("x", "P", "y", "S", "K", "d2", "log_likelihood", "mu", "cbar", "log_likelihood_mixture")
    out = dict(zip(names, arrays, strict=True))
    for k, v in _shapes(n, m).items():
        out[k] = out[k].reshape(batch + v)
    return out
