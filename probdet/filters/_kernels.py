"""Batched Kalman kernels over any leading batch shape; the public modules validate and wrap them.

Every array carries its batch on the leading axes and broadcasts by ``np.matmul`` rules: ``x`` is
``(..., n)``, ``P`` is ``(..., n, n)`` (symmetric), ``F`` and ``Q`` broadcast against ``P``, ``H`` is
``(..., m, n)`` and ``R`` is ``(..., m, m)``. No kernel mutates its inputs.

Speed (the filters run on hundreds of tiny matrices per frame, where numpy's per-call overhead
dominates): a matrix shared by the whole batch is applied as one BLAS product on the flattened
batch; stacked products never take a transposed view (numpy's slow path); and the innovation
covariance ``S`` (m <= 4) is factored by an explicit batched Cholesky whose loops run over the
m x m entries, never over filters. One consequence of the flat BLAS products: a filter's result
can differ in the last bit with the size of the batch it runs in (BLAS blocks rows by
position); it never depends on the values of the other filters.
"""

from __future__ import annotations

import numpy as np

from probdet.errors import InputError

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


def predict_arrays(x: np.ndarray, P: np.ndarray, F: np.ndarray, Q: np.ndarray,
                   Bu: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """``x' = F x + Bu`` and ``P' = F P F^T + Q`` (re-symmetrised), batched."""
    x_new = _mv(F, x)
    if Bu is not None:
        x_new = x_new + Bu
    if F.ndim == 2:  # F P F^T = ((P F^T)^T F^T)^T for symmetric P; the transpose goes in symmetrise
        P_new = _mm(_t(_mm(P, F.T)), F.T)
    else:
        P_new = np.matmul(np.matmul(F, P), _t(F))
    P_new += Q
    return x_new, symmetrise(P_new)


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

    ``K`` comes from a Cholesky solve with ``S`` (no inverse), ``log|S|`` from the same factor.
    ``measured`` None means every row. Returns a dict with ``x, P`` (posterior) and
    ``y, S, K, d2, log_likelihood``; ``y``, ``d2`` and ``log_likelihood`` are NaN where no
    measurement was applied, ``S`` and ``K`` are always the predicted innovation covariance and the
    gain that a measurement would have had.
    """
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
