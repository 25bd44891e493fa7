"""The compiled twins of the reference kernels (:mod:`probdet.filters._reference`), with Numba.

The public wrappers :func:`predict_arrays`, :func:`update_arrays` and :func:`imm_cycle` take the
reference's arguments, flatten the batch, and pass every matrix as a flat C-contiguous float64
stack of K entries, K dividing the batch, filter b taking entry ``b % K`` (K = 1: shared; K = B:
one each; K = M: per model of an (N, M) batch), so shared matrices are never copied out. The
loops themselves, one per kernel, are in :mod:`probdet.filters._compiled_loops`.

Only :mod:`probdet.filters._dispatch` imports this module, at the first call that takes the
compiled path; ``import probdet.filters`` never imports Numba.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np

from probdet.filters import _reference
from probdet.filters._compiled_loops import _cycle_loop, _predict_loop, _update_loop

__all__ = ["predict_arrays", "update_arrays", "imm_cycle"]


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
