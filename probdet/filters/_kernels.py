"""Batched Kalman kernels over any leading batch shape; the public modules validate and wrap them.

Every array carries its batch on the leading axes and broadcasts by ``np.matmul`` rules: ``x`` is
``(..., n)``, ``P`` is ``(..., n, n)`` (symmetric), ``F`` and ``Q`` broadcast against ``P``, ``H`` is
``(..., m, n)`` and ``R`` is ``(..., m, m)``. No kernel mutates its inputs.

Speed (the filters run on hundreds of tiny matrices per frame, where numpy's per-call overhead
dominates, and an operation on arrays whose last axis is short costs several times one on long
contiguous rows):

- small updates (``m <= 2``, ``n <= 6``, the common tracking case) run component-major: ``P`` is
  copied once to shape ``(n, n, ...)`` so that every entry ``P[i, j]`` is a contiguous array over
  the batch. ``S`` is factored in closed form (``S = L D L^T`` written out on its entries), and a
  shared ``H`` that selects state entries (``H = I`` or rows of ``I``, recognised once per distinct
  ``H``) reads ``H P``, ``H P H^T`` and ``K H`` as slices. The Joseph form stays the product
  ``[A P | K R] [A | K]^T`` with ``A = I - K H``;
- with a shared ``F``, the prediction multiplies the component-major ``P`` by ``F`` with BLAS over
  the whole batch (an identity ``F``, a static model, skips the products);
- larger updates keep the row-major layout: a matrix shared by the whole batch is applied as one
  BLAS product on the flattened batch, stacked products never take a transposed view (numpy's
  slow path), and ``S`` (m <= 4) is factored by an explicit batched Cholesky whose loops run over
  the m x m entries, never over filters.

Both layouts give the same results to rounding (``tests/filters/test_closed_form.py`` holds one to
the other). One consequence of the BLAS products over the whole batch: a filter's result can
differ in the last bit with the size of the batch it runs in (BLAS blocks rows by position); it
never depends on the values of the other filters.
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
_CLOSED_N = 6  # largest state dimension of the component-major closed-form update (m <= 2)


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


_SELECTIONS: dict[tuple, tuple[int, ...] | None] = {}


def _selection(H: np.ndarray) -> tuple[int, ...] | None:
    """The state index each row of a shared ``H`` (m, n) picks, if every row is a row of the identity.

    Returns None for a per-filter ``H``, a state picked twice, or any other matrix. ``H = I`` and
    ``H = [I 0]`` (positions out of a position-velocity state) are the common cases. Answers are
    remembered by the bytes of ``H`` (an ``H`` usually stays the same from call to call).
    """
    if H.ndim != 2:
        return None
    key = (H.dtype.char, H.shape, H.tobytes())
    try:
        return _SELECTIONS[key]
    except KeyError:
        pass
    cols: list[int] | None = []
    for row in H.tolist():
        if row.count(1.0) != 1 or row.count(0.0) != H.shape[1] - 1:
            cols = None
            break
        cols.append(row.index(1.0))
    sel = tuple(cols) if cols is not None and len(set(cols)) == len(cols) else None
    if len(_SELECTIONS) >= 256:
        _SELECTIONS.clear()
    _SELECTIONS[key] = sel
    return sel


def _batch_shape(*shapes: tuple[int, ...]) -> tuple[int, ...]:
    """Broadcast of batch shapes; the common case (all equal or empty) without numpy."""
    full = max(shapes, key=len)
    if all(s == full or s == () for s in shapes):
        return full
    return tuple(np.broadcast_shapes(*shapes))


@lru_cache(maxsize=32)
def _eye_block(n: int, nb: int) -> np.ndarray:
    """The n x n identity shaped (n, n, 1, ...) with ``nb`` unit axes: component-major, read only."""
    eye = np.eye(n).reshape((n, n) + (1,) * nb)
    eye.flags.writeable = False
    return eye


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
    """``x' = F x + Bu`` and ``P' = F P F^T + Q`` (re-symmetrised), batched."""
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
    """:func:`predict_arrays` for an ``F`` (n, n) shared by the batch of ``P`` (..., n, n).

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

    ``K`` comes from a Cholesky (or, for m <= 2, closed-form ``L D L^T``) solve with ``S``, never an
    inverse, and ``log|S|`` from the same factor. With Numba installed (a dependency) the update
    runs as one compiled loop over the filters (:mod:`probdet.filters._compiled`); the numpy paths
    remain the reference its tests hold it to, and the fallback. ``measured`` None means every row. Returns a dict
    with ``x, P`` (posterior) and ``y, S, K, d2, log_likelihood``; ``y``, ``d2`` and
    ``log_likelihood`` are NaN where no measurement was applied, ``S`` and ``K`` are always the
    predicted innovation covariance and the gain that a measurement would have had.
    """
    if _compiled.AVAILABLE:
        return _update_compiled(x, P, z, H, R, measured)
    if 1 <= z.shape[-1] <= 2 and x.shape[-1] <= _CLOSED_N:
        return _update_closed(x, P, z, H, R, measured)
    return _update_general(x, P, z, H, R, measured)


def _flat_shared(A: np.ndarray, batch: tuple[int, ...], B: int) -> np.ndarray:
    """A (r, c) matrix shared by the batch as (1, r, c), or a stack as (B, r, c), C-contiguous float64."""
    if A.ndim == 2:
        return np.ascontiguousarray(A, dtype=np.float64)[None]
    return np.ascontiguousarray(np.broadcast_to(A, batch + A.shape[-2:]), dtype=np.float64).reshape(B, *A.shape[-2:])


def _update_compiled(x: np.ndarray, P: np.ndarray, z: np.ndarray, H: np.ndarray, R: np.ndarray,
                     measured: np.ndarray | None) -> dict[str, np.ndarray]:
    """:func:`update_arrays` by the compiled loop of :mod:`probdet.filters._compiled` on the flat batch."""
    n, m = x.shape[-1], z.shape[-1]
    batch = _batch_shape(x.shape[:-1], P.shape[:-2], z.shape[:-1], H.shape[:-2], R.shape[:-2],
                         () if measured is None else measured.shape)
    B = int(np.prod(batch, dtype=np.int64))
    xf = np.ascontiguousarray(np.broadcast_to(x, batch + (n,)), dtype=np.float64).reshape(B, n)
    Pf = np.ascontiguousarray(np.broadcast_to(P, batch + (n, n)), dtype=np.float64).reshape(B, n, n)
    zf = np.ascontiguousarray(np.broadcast_to(z, batch + (m,)), dtype=np.float64).reshape(B, m)
    mf = (np.ones(B, dtype=bool) if measured is None
          else np.ascontiguousarray(np.broadcast_to(measured, batch), dtype=bool).reshape(B))
    out, bad = _compiled.update_flat(xf, Pf, zf, _flat_shared(H, batch, B), _flat_shared(R, batch, B), mf)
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


def _update_closed(x: np.ndarray, P: np.ndarray, z: np.ndarray, H: np.ndarray, R: np.ndarray,
                   measured: np.ndarray | None) -> dict[str, np.ndarray]:
    """:func:`update_arrays` for m in (1, 2), component-major, with ``S`` factored in closed form.

    ``T = P`` component-major, shape (n, n, ...), so that each entry is a contiguous array over the
    batch. ``S = L D L^T`` with ``L = [[1, 0], [l, 1]]``, ``D = diag(d0, d1)``, ``l = S01 / S00``,
    ``d0 = S00``, ``d1 = S11 - l S01`` (the Cholesky factor without square roots); ``S`` is
    positive definite iff ``d0 > 0`` and ``d1 > 0``. Forward and back substitution on the entries
    solve ``S X = [H P | y]`` for the rows of ``K^T`` and for ``S^-1 y`` at once (``y`` rides along
    as one more column of ``H P``); ``d2 = y0^2 / d0 + w1^2 / d1`` with ``w = L^-1 y`` (a sum of
    non-negative terms) and ``log|S| = log(d0 d1)``.

    The Joseph form is the product form of the row-major path: ``A = I - K H`` is formed first,
    then ``A P A^T + K R K^T = [A P | K R] [A | K]^T``, two batched contractions. (Rewriting it as
    ``P - K H P + ...`` would be cheaper but trades the exact subtraction ``1 - K`` of a precisely
    measured entry for a cancellation of large terms, which loses accuracy when ``P >> R``.) A
    selecting ``H`` makes ``H P``, ``H P H^T`` and ``K H`` slices. Unmeasured rows carry a NaN
    innovation through the arithmetic (NaN raises no floating-point warning), which makes their
    ``y``, ``d2`` and log-likelihood NaN without further masking; their ``x`` and ``P`` are copied
    from the prior.
    """
    n, m = x.shape[-1], z.shape[-1]
    batch = P.shape[:-2]
    if (x.shape[:-1] != batch or z.shape[:-1] != batch or H.ndim > 2 or R.ndim > 2
            or (measured is not None and measured.shape != batch)):
        batch = _batch_shape(batch, x.shape[:-1], z.shape[:-1], H.shape[:-2], R.shape[:-2],
                             () if measured is None else measured.shape)
        if P.shape[:-2] != batch:
            P = np.broadcast_to(P, batch + (n, n))
        if x.shape[:-1] != batch:
            x = np.broadcast_to(x, batch + (n,))
    nb = len(batch)
    flat = math.prod(batch)
    front1, back1 = _front(1, nb + 1), _back(1, nb + 1)

    # innovation, component-major (m, ...), NaN where unmeasured
    sel = _selection(H)
    if sel is not None:
        c0 = sel[0]
        run = sel == tuple(range(c0, c0 + m))
        Hx = x[..., c0:c0 + m] if run else x[..., list(sel)]
    elif H.ndim == 2:
        Hx = _mv(H, x)
    else:
        Hx = np.matmul(H, x[..., None])[..., 0]
    yT = np.subtract(z.transpose(_front(1, z.ndim)), Hx.transpose(front1), out=np.empty((m,) + batch))
    if measured is not None:
        yT = np.where(measured, yT, np.nan)

    # T = P component-major; rows of [H P | y] (HPy[l], each (n + 1, ...)); H P H^T
    if sel is not None:  # H P is a set of rows of P: keep y in an extra column of T
        Tx = np.empty((n, n + 1) + batch)
        T = Tx[:, :n]
        np.copyto(T, P.transpose(_front(2, nb + 2)))
        if run:
            Tx[c0:c0 + m, n] = yT
        else:
            for j, c in enumerate(sel):
                Tx[c, n] = yT[j]
        HPy = [Tx[c] for c in sel]
        hph = [[T[i, j] for j in sel] for i in sel]
    else:
        T = np.ascontiguousarray(P.transpose(_front(2, nb + 2)))  # read only
        if H.ndim == 2:
            HP = (H @ T.reshape(n, n * flat)).reshape((m, n) + batch)
            HPH = np.matmul(H, HP.reshape(m, n, flat)).reshape((m, m) + batch)  # [j, l] = (H P H^T)_lj
        else:
            HT = H.transpose(_front(2, H.ndim))  # (m, n, ...)
            HP = np.einsum("lk...,jk...->lj...", HT, T)  # (H P)_lj = sum_k H_lk P_jk, P symmetric
            HPH = np.einsum("lk...,jk...->lj...", HP, HT)
        HPyA = np.empty((m, n + 1) + batch)
        HPyA[:, :n] = HP
        HPyA[:, n] = yT
        HPy = list(HPyA)
        hph = [[HPH[j, i] for j in range(m)] for i in range(m)]
    r = R.tolist() if R.ndim == 2 else [[R[..., i, j] for j in range(m)] for i in range(m)]

    # S (exactly symmetric) and its L D L^T factor
    S = np.empty(batch + (m, m))
    d0 = np.add(hph[0][0], r[0][0], out=S[..., 0, 0])
    if m == 2:
        if sel is not None:  # P symmetric: H P H^T is symmetric as it is read
            s01 = np.add(hph[0][1], (r[0][1] + r[1][0]) * 0.5, out=S[..., 0, 1])
        else:
            s01 = np.multiply(hph[0][1] + hph[1][0], 0.5, out=S[..., 0, 1])
            s01 += (r[0][1] + r[1][0]) * 0.5
        S[..., 1, 0] = s01
        s11 = np.add(hph[1][1], r[1][1], out=S[..., 1, 1])
    if not d0.min(initial=np.inf) > 0.0:
        raise _not_pd(S)
    inv_d0 = 1.0 / d0
    if m == 2:
        el = s01 * inv_d0
        d1 = s11 - el * s01
        if not d1.min(initial=np.inf) > 0.0:
            raise _not_pd(S)
        inv_d1 = 1.0 / d1

    # X = S^-1 [H P | y], component-major, as the last m columns of G = [A | K] (n + 1, n + m, ...):
    # Kx[:n, l] is row l of K^T, Kx[n] is S^-1 y (the extra row n of G is not part of the product)
    G = np.empty((n + 1, n + m) + batch)
    Kx = G[:, n:]
    K0 = Kx[:, 0]
    if m == 1:
        np.multiply(HPy[0], inv_d0, out=K0)
        d2 = yT[0] * K0[n]
        logdet = np.log(d0)
    else:
        K1 = Kx[:, 1]
        t = HPy[0] * el
        np.subtract(HPy[1], t, out=t)  # L^-1: t = row 1 - l row 0, t[n] = w1
        np.multiply(t, inv_d1, out=K1)  # row 1 of X
        np.multiply(HPy[0], inv_d0, out=K0)
        d2 = yT[0] * K0[n]
        d2 += t[n] * K1[n]  # y0^2 / d0 + w1^2 / d1
        np.multiply(K1, el, out=t)
        np.subtract(K0, t, out=K0)  # row 0 of X: back substitution
        logdet = np.log(d0 * d1)
    ll = (d2 + logdet + m * LOG_2PI) * -0.5
    Kc = Kx[:n]
    Ky = Kc[:, 0] * yT[0]
    if m == 2:
        Ky += Kc[:, 1] * yT[1]
    x_new = np.empty(batch + (n,))
    np.add(x, Ky.transpose(back1), out=x_new)

    # Joseph form in product form: A = I - K H formed first (1 - K of a measured entry is a single
    # exact subtraction, as in filterpy), then A P A^T + K R K^T = [A P | K R] [A | K]^T
    Kc3 = Kc if nb == 1 else Kc.reshape(n, m, flat)  # a copy for several batch axes
    A = G[:n, :n]
    eye = _eye_block(n, nb)
    if sel is not None and run:  # the columns sel of A are those of I minus K, the others those of I
        np.subtract(eye[:, c0:c0 + m], Kc, out=A[:, c0:c0 + m])
        if c0 > 0:
            A[:, :c0] = eye[:, :c0]
        if c0 + m < n:
            A[:, c0 + m:] = eye[:, c0 + m:]
    elif sel is not None:
        A[...] = eye
        for j, c in enumerate(sel):
            A[:, c] -= Kc[:, j]
    elif H.ndim == 2:
        A[...] = eye
        A -= np.matmul(H.T, Kc3).reshape((n, n) + batch)  # (K H)_ik = sum_l K_il H_lk
    else:
        A[...] = eye
        A -= np.einsum("il...,lk...->ik...", Kc, HT)
    W = np.empty((n, n + m) + batch)
    np.einsum("ik...,jk...->ij...", A, T, out=W[:, :n])  # (A P)_ij = sum_k A_ik P_jk, P symmetric
    if R.ndim == 2 and nb == 1:
        np.matmul(R.T, Kc, out=W[:, n:])  # (K R)_il = sum_k K_ik R_kl
    elif R.ndim == 2:
        W[:, n:] = np.matmul(R.T, Kc3).reshape(Kc.shape)
    else:
        for b in range(m):
            KR = W[:, n + b]
            np.multiply(Kc[:, 0], r[0][b], out=KR)
            for c in range(1, m):
                KR += Kc[:, c] * r[c][b]
    PJ = _mirror(np.einsum("ik...,jk...->ij...", W, G[:n]))
    if measured is not None:  # unmeasured rows: the prior, bit for bit
        PJ = np.where(measured, PJ, T)
        x_new = np.where(measured[..., None], x_new, x)
    back2 = _back(2, nb + 2)
    return {"x": x_new, "P": PJ.transpose(back2).copy(), "y": yT.transpose(back1).copy(),
            "S": S, "K": Kc.transpose(back2).copy(), "d2": d2, "log_likelihood": ll}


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
