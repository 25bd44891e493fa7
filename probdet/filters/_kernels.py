"""Batched Kalman kernels over any leading batch shape; the public modules validate and wrap them.

Every array carries its batch on the leading axes and broadcasts by ``np.matmul`` rules: ``x`` is
``(..., n)``, ``P`` is ``(..., n, n)`` (symmetric), ``F`` and ``Q`` broadcast against ``P``, ``H`` is
``(..., m, n)`` and ``R`` is ``(..., m, m)``. No kernel mutates its inputs.

Speed (the filters run on hundreds of tiny matrices per frame, where numpy's per-call overhead
dominates):

- the prediction and the update run as compiled loops over the filters
  (:mod:`probdet.filters._compiled`, with Numba); the numpy kernels here are their reference and
  the fallback without Numba: a matrix shared by the whole batch is applied as one BLAS product on
  the flattened batch, stacked products never take a transposed view (numpy's slow path), and
  ``S`` (m <= 4) is factored by an explicit batched Cholesky whose loops run over the m x m
  entries, never over filters;
- in numpy, with a shared ``F``, the prediction copies ``P`` once to the component-major shape
  ``(n, n, ...)``, so that every entry is a contiguous array over the batch, and multiplies it by
  ``F`` with BLAS over the whole batch (an identity ``F``, a static model, skips the products).

One consequence of the numpy path's BLAS products over the whole batch: a filter's predicted
covariance can differ in the last bit with the size of the batch it runs in (BLAS blocks rows by
position); it never depends on the values of the other filters.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from probdet.errors import InputError
from probdet.filters import _compiled

__all__ = ["NotPositiveDefiniteError", "symmetrise", "predict_arrays", "update_arrays", "LOG_2PI"]

LOG_2PI = float(np.log(2.0 * np.pi))
_SMALL_M = 4  # largest measurement dimension factored by the explicit batched Cholesky


class NotPositiveDefiniteError(InputError):
    """A covariance that must be positive definite (the innovation covariance ``S``) is not."""


def symmetrise(A: np.ndarray) -> np.ndarray:
    """``(A + A^T) / 2`` over the last two axes (exactly symmetric)."""
    return 0.5 * (A + np.swapaxes(A, -1, -2))


def _t(A: np.ndarray) -> np.ndarray:
    """Transpose of the last two axes: a view of one matrix, a contiguous copy of a stack."""
    return A.T if A.ndim == 2 else np.ascontiguousarray(np.swapaxes(A, -1, -2))


def _mm(A: np.ndarray, B: np.ndarray) -> np.ndarray:
    """``A @ B`` over a batch; a shared right operand becomes one BLAS product on the flat batch."""
    if B.ndim == 2 and A.ndim > 2:
        A = np.ascontiguousarray(A)
        return (A.reshape(-1, A.shape[-1]) @ B).reshape(A.shape[:-1] + (B.shape[-1],))
    return np.matmul(A, B)


def _mv(A: np.ndarray, v: np.ndarray) -> np.ndarray:
    """``A v`` for (..., r, c) ``A`` and (..., c) ``v``."""
    if A.ndim == 2:
        return v @ A.T
    return np.matmul(A, v[..., None])[..., 0]


@lru_cache(maxsize=64)
def _front(k: int, nd: int) -> tuple[int, ...]:
    """Axis order that moves the last ``k`` of ``nd`` axes to the front (row-major to component-major)."""
    return tuple(range(nd - k, nd)) + tuple(range(nd - k))


@lru_cache(maxsize=64)
def _back(k: int, nd: int) -> tuple[int, ...]:
    """Axis order that moves the first ``k`` of ``nd`` axes to the back (component-major to row-major)."""
    return tuple(range(k, nd)) + tuple(range(k))


@lru_cache(maxsize=32)
def _eye_bytes(n: int) -> bytes:
    """The bytes of the n x n float64 identity."""
    return np.eye(n).tobytes()


def _is_identity(F: np.ndarray) -> bool:
    """True if the 2-D float64 ``F`` is exactly the identity (a byte comparison: no arithmetic)."""
    return F.shape[0] == F.shape[1] and F.dtype == np.float64 and F.tobytes() == _eye_bytes(F.shape[0])


def _batch_shape(*shapes: tuple[int, ...]) -> tuple[int, ...]:
    """Broadcast of batch shapes; the common case (all equal or empty) without numpy."""
    full = max(shapes, key=len)
    if all(s == full or s == () for s in shapes):
        return full
    return tuple(np.broadcast_shapes(*shapes))


@lru_cache(maxsize=32)
def _triangles(n: int) -> tuple[np.ndarray, np.ndarray]:
    """Flat indices of the strict upper triangle of an n x n matrix and of its mirror image."""
    i, j = np.triu_indices(n, 1)
    return i * n + j, j * n + i


def _mirror(T: np.ndarray) -> np.ndarray:
    """Make the contiguous component-major ``T`` (n, n, ...) exactly symmetric in place (upper wins)."""
    n = T.shape[0]
    if n == 2:
        T[1, 0] = T[0, 1]
    elif n > 2:
        upper, lower = _triangles(n)
        flat = T.reshape((n * n,) + T.shape[2:])
        flat[lower] = flat[upper]
    return T


def predict_arrays(x: np.ndarray, P: np.ndarray, F: np.ndarray, Q: np.ndarray,
                   Bu: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """``x' = F x + Bu`` and ``P' = F P F^T + Q`` (re-symmetrised), batched.

    With Numba, one compiled loop over the filters (:func:`probdet.filters._compiled.predict_flat`);
    the numpy paths below are its reference and the fallback.
    """
    if _compiled.AVAILABLE:
        return _predict_compiled(x, P, F, Q, Bu)
    return _predict_numpy(x, P, F, Q, Bu)


@lru_cache(maxsize=32)
def _no_control(n: int) -> np.ndarray:
    """The (1, n) zero control term (shared; the kernels never write to it)."""
    return np.zeros((1, n))


def _periodic(A: np.ndarray, batch: tuple[int, ...], tail: int) -> np.ndarray:
    """``A`` (..., *core) broadcasting against ``batch`` as a flat C-contiguous float64 stack (K, *core)
    whose entry ``b % K`` belongs to flat filter b: K = 1 when shared, the product of the trailing
    batch axes ``A`` varies along when those are all it varies along, else the whole batch."""
    core = A.shape[A.ndim - tail:]
    lead = A.shape[:A.ndim - tail]
    while lead and lead[0] == 1:
        lead = lead[1:]
    if not lead or lead == batch[len(batch) - len(lead):]:
        return np.ascontiguousarray(A, dtype=np.float64).reshape((math.prod(lead),) + core)
    return np.ascontiguousarray(np.broadcast_to(A, batch + core), dtype=np.float64).reshape(
        (math.prod(batch),) + core)


def _predict_compiled(x: np.ndarray, P: np.ndarray, F: np.ndarray, Q: np.ndarray,
                      Bu: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """:func:`predict_arrays` by the compiled loop on the flat batch."""
    n = x.shape[-1]
    batch = _batch_shape(x.shape[:-1], P.shape[:-2], F.shape[:-2], Q.shape[:-2],
                         () if Bu is None else Bu.shape[:-1])
    B = math.prod(batch)
    Buf = _no_control(n) if Bu is None else _periodic(Bu, batch, 1)
    x_new, P_new = _compiled.predict_flat(_flat(x, batch, B, 1), _flat(P, batch, B, 2),
                                          _periodic(F, batch, 2), _periodic(Q, batch, 2), Buf,
                                          F.ndim == 2 and _is_identity(F))
    return x_new.reshape(batch + (n,)), P_new.reshape(batch + (n, n))


def _predict_numpy(x: np.ndarray, P: np.ndarray, F: np.ndarray, Q: np.ndarray,
                   Bu: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """:func:`predict_arrays` in numpy."""
    if F.ndim == 2 and P.ndim > 2:
        return _predict_shared(x, P, F, Q, Bu)
    x_new = _mv(F, x)
    if Bu is not None:
        x_new = x_new + Bu
    if F.ndim == 2:  # F P F^T = ((P F^T)^T F^T)^T for symmetric P; the transpose goes in symmetrise
        P_new = _mm(_t(_mm(P, F.T)), F.T)
    else:
        P_new = np.matmul(np.matmul(F, P), _t(F))
    P_new += Q
    return x_new, symmetrise(P_new)


def _predict_shared(x: np.ndarray, P: np.ndarray, F: np.ndarray, Q: np.ndarray,
                    Bu: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """:func:`_predict_numpy` for an ``F`` (n, n) shared by the batch of ``P`` (..., n, n).

    ``P`` goes component-major, ``T[i, j] = P[..., i, j]``: ``F T`` is one BLAS product over the
    whole batch and ``(F T) F^T`` one product per row of ``F T``; an identity ``F`` (a static model)
    skips both. The result is made exactly symmetric by copying its upper triangle onto the lower
    one (cheaper than averaging the two, and as accurate to within rounding).
    """
    n = F.shape[0]
    batch = P.shape[:-2]
    if _is_identity(F):
        x_new = x.copy() if Bu is None else x + Bu
        FPF = P.transpose(_front(2, P.ndim)).copy()  # (n, n, ...), a fresh array: modified below
    else:
        x_new = _mv(F, x)
        if Bu is not None:
            x_new = x_new + Bu
        flat = math.prod(batch)
        T = np.ascontiguousarray(P.transpose(_front(2, P.ndim)))  # T[i, j] = P[..., i, j]; read only
        FP = (F @ T.reshape(n, n * flat)).reshape(n, n, flat)  # FP[i, k] = (F P)_ik
        FPF = np.matmul(F, FP).reshape(T.shape)  # FPF[i, j] = sum_k (F P)_ik F_jk
    if Q.ndim == 2:
        FPF += Q.reshape(Q.shape + (1,) * len(batch))
    else:
        FPF += Q.transpose(_front(2, Q.ndim))
    return x_new, _mirror(FPF).transpose(_back(2, FPF.ndim)).copy()


def _not_pd(S: np.ndarray) -> NotPositiveDefiniteError:
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(S).all(axis=(-2, -1))
        eig_min = np.where(ok, np.linalg.eigvalsh(np.where(ok[..., None, None], S, 1.0))[..., 0], np.nan)
    bad = np.unravel_index(int(np.argmin(np.where(np.isnan(eig_min), -np.inf, eig_min))), eig_min.shape)
    return NotPositiveDefiniteError(
        f"innovation covariance S of filter {tuple(int(i) for i in bad)} is not positive definite "
        f"(smallest eigenvalue {float(eig_min[bad]):.3g}); check that R is positive definite "
        f"and P is finite")


def _factor(S: np.ndarray) -> dict[tuple[int, int], np.ndarray]:
    """Lower Cholesky factor entries ``L[i, j]`` (each of the batch shape) of (..., m, m) ``S``.

    Cholesky-Banachiewicz with its loops over the m x m entries, vectorised over the batch;
    raises NotPositiveDefiniteError naming the first bad filter.
    """
    m = S.shape[-1]
    L: dict[tuple[int, int], np.ndarray] = {}
    for i in range(m):
        for j in range(i + 1):
            s = S[..., i, j]
            for k in range(j):
                s = s - L[i, k] * L[j, k]
            if i == j:
                if not np.min(s, initial=np.inf) > 0.0:
                    raise _not_pd(S)
                L[i, i] = np.sqrt(s)
            else:
                L[i, j] = s / L[j, j]
    return L


def _cholesky_solve(S: np.ndarray, rhs_m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Solve ``S X = rhs`` with ``S = L L^T``; the right-hand sides come row-first.

    Parameters
    ----------
    S : (..., m, m)
    rhs_m : (m, ..., r)
        Row i of every right-hand side at ``rhs_m[i]`` (contiguous rows keep the substitution
        cheap).

    Returns
    -------
    X, W : (m, ..., r)
        ``S^-1 rhs`` and ``L^-1 rhs``, row-first.
    logdet : (...)
        ``log|S|``.
    """
    m = S.shape[-1]
    if m > _SMALL_M:
        try:
            Lm = np.linalg.cholesky(S)
        except np.linalg.LinAlgError:
            raise _not_pd(S) from None
        rhs = np.moveaxis(rhs_m, 0, -2)
        W = np.linalg.solve(Lm, rhs)
        X = np.linalg.solve(_t(Lm), W)
        logdet = 2.0 * np.log(np.diagonal(Lm, axis1=-2, axis2=-1)).sum(-1)
        return np.moveaxis(X, -2, 0), np.moveaxis(W, -2, 0), logdet
    L = {k: v[..., None] for k, v in _factor(S).items()}
    W = np.empty_like(rhs_m)
    for i in range(m):  # forward substitution, L W = rhs
        w = rhs_m[i]
        for k in range(i):
            w = w - L[i, k] * W[k]
        np.divide(w, L[i, i], out=W[i])
    X = np.empty_like(rhs_m)
    for i in reversed(range(m)):  # back substitution, L^T X = W
        v = W[i]
        for k in range(i + 1, m):
            v = v - L[k, i] * X[k]
        np.divide(v, L[i, i], out=X[i])
    logdet = np.log(L[0, 0][..., 0])
    for i in range(1, m):
        logdet = logdet + np.log(L[i, i][..., 0])
    return X, W, 2.0 * logdet


def update_arrays(x: np.ndarray, P: np.ndarray, z: np.ndarray, H: np.ndarray, R: np.ndarray,
                  measured: np.ndarray | None) -> dict[str, np.ndarray]:
    """Joseph-form measurement update, batched; rows where ``measured`` is False keep ``x``, ``P``.

    ``K`` comes from a Cholesky solve with ``S``, never an inverse, and ``log|S|`` from the same
    factor. With Numba installed (a dependency) the update runs as one compiled loop over the
    filters (:mod:`probdet.filters._compiled`); the numpy update (:func:`_update_general`) remains
    the reference its tests hold it to, and the fallback. ``measured`` None means every row.
    Returns a dict with ``x, P`` (posterior) and ``y, S, K, d2, log_likelihood``; ``y``, ``d2``
    and ``log_likelihood`` are NaN where no measurement was applied, ``S`` and ``K`` are always
    the predicted innovation covariance and the gain that a measurement would have had.
    """
    if _compiled.AVAILABLE:
        return _update_compiled(x, P, z, H, R, measured)
    return _update_general(x, P, z, H, R, measured)


def _flat(A: np.ndarray, batch: tuple[int, ...], B: int, tail: int) -> np.ndarray:
    """``A`` (..., *core) with ``tail`` core axes, broadcast to ``batch``, as a flat C-contiguous float64
    (B, *core); a view when it is one already."""
    core = A.shape[A.ndim - tail:]
    if A.shape[:A.ndim - tail] != batch:
        A = np.broadcast_to(A, batch + core)
    return np.ascontiguousarray(A, dtype=np.float64).reshape((B,) + core)


def _update_compiled(x: np.ndarray, P: np.ndarray, z: np.ndarray, H: np.ndarray, R: np.ndarray,
                     measured: np.ndarray | None) -> dict[str, np.ndarray]:
    """:func:`update_arrays` by the compiled loop of :mod:`probdet.filters._compiled` on the flat batch."""
    n, m = x.shape[-1], z.shape[-1]
    batch = _batch_shape(x.shape[:-1], P.shape[:-2], z.shape[:-1], H.shape[:-2], R.shape[:-2],
                         () if measured is None else measured.shape)
    B = math.prod(batch)
    mf = (np.ones(B, dtype=bool) if measured is None
          else np.ascontiguousarray(np.broadcast_to(measured, batch), dtype=bool).reshape(B))
    out, bad = _compiled.update_flat(_flat(x, batch, B, 1), _flat(P, batch, B, 2), _flat(z, batch, B, 1),
                                     _periodic(H, batch, 2), _periodic(R, batch, 2), mf)
    if bad >= 0:  # the numpy path names the filter and raises
        return _update_general(x, P, z, H, R, measured)
    shapes = {"x": (n,), "P": (n, n), "y": (m,), "S": (m, m), "K": (n, m), "d2": (), "log_likelihood": ()}
    return {k: v.reshape(batch + shapes[k]) for k, v in out.items()}


def _update_general(x: np.ndarray, P: np.ndarray, z: np.ndarray, H: np.ndarray, R: np.ndarray,
                    measured: np.ndarray | None) -> dict[str, np.ndarray]:
    """:func:`update_arrays` in the row-major layout, for any m (Cholesky solve) and n."""
    out = _update_unmasked(x, P, z, H, R, measured)
    if measured is None:
        return out
    meas = measured[..., None]
    out["x"] = np.where(meas, out["x"], x)
    out["P"] = np.where(meas[..., None], out["P"], P)
    out["y"] = np.where(meas, out["y"], np.nan)
    out["d2"] = np.where(measured, out["d2"], np.nan)
    out["log_likelihood"] = np.where(measured, out["log_likelihood"], np.nan)
    return out


def _update_unmasked(x: np.ndarray, P: np.ndarray, z: np.ndarray, H: np.ndarray, R: np.ndarray,
                     measured: np.ndarray | None) -> dict[str, np.ndarray]:
    """The update of every row; ``measured`` only zeroes the innovation of unmeasured rows."""
    n = x.shape[-1]
    y = z - _mv(H, x)
    if measured is not None:
        y = np.where(measured[..., None], y, 0.0)
    PHt = _mm(P, _t(H))  # (..., n, m), the full batch shape
    S = _mm(_t(PHt), _t(H))  # H P H^T, P symmetric
    S += R
    S = symmetrise(S)
    m = S.shape[-1]
    nd = PHt.ndim
    rhs_m = np.empty((m,) + PHt.shape[:-2] + (n + 1,))  # rows of [H P | y], row-first
    rhs_m[..., :n] = PHt.transpose((nd - 1,) + tuple(range(nd - 1)))
    rhs_m[..., n] = y.transpose((nd - 2,) + tuple(range(nd - 2)))
    X, W, logdet = _cholesky_solve(S, rhs_m)
    Kt_m = X[..., :n]  # rows of K^T = S^-1 H P, (m, ..., n)
    d2 = np.square(W[0, ..., n])
    Ky = Kt_m[0] * y[..., 0, None]
    for j in range(1, m):
        d2 = d2 + np.square(W[j, ..., n])
        Ky = Ky + Kt_m[j] * y[..., j, None]
    ll = -0.5 * (d2 + logdet + m * LOG_2PI)
    K = np.ascontiguousarray(Kt_m.transpose(tuple(range(1, nd - 1)) + (nd - 1, 0)))  # (..., n, m)
    Kt = np.ascontiguousarray(Kt_m.transpose(tuple(range(1, nd - 1)) + (0, nd - 1)))  # (..., m, n)
    A = np.eye(n) - _mm(K, H)
    P_post = np.matmul(np.matmul(A, P), _t(A))
    P_post += np.matmul(_mm(K, R), Kt)
    return {"x": x + Ky, "P": symmetrise(P_post), "y": y, "S": S, "K": K, "d2": d2,
            "log_likelihood": ll}
