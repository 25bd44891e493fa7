"""The batched Kalman prediction and update in plain numpy: the specification the compiled twins follow.

Every array carries its batch on the leading axes and broadcasts by ``np.matmul`` rules: ``x`` is
``(..., n)``, ``P`` is ``(..., n, n)`` (symmetric), ``F`` and ``Q`` broadcast against ``P``, ``z`` is
``(..., m)``, ``H`` is ``(..., m, n)`` and ``R`` is ``(..., m, m)``. No kernel mutates its inputs.

- Prediction: ``x' = F x + B u``, ``P' = F P F^T + Q``, symmetrised.
- Update (Joseph form): ``y = z - H x``, ``S = H P H^T + R`` (symmetrised), its Cholesky factor
  ``S = L L^T``, the solves ``L W = [H P | y]`` and ``L^T X = W`` (so ``K^T = S^-1 H P``, never an
  inverse), ``d2 = |L^-1 y|^2``, ``log|S| = 2 sum log L_ii``,
  ``P+ = (I - K H) P (I - K H)^T + K R K^T``, symmetrised. Rows that get no measurement keep
  ``x`` and ``P`` bit for bit and report NaN ``y``, ``d2``, ``log_likelihood``.

:mod:`probdet.filters._compiled` holds the same two kernels as compiled loops over the filters;
:mod:`probdet.filters._dispatch` chooses between them.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["NotPositiveDefiniteError", "LOG_2PI", "symmetrise", "predict_arrays", "update_arrays", "not_pd"]

LOG_2PI = math.log(2.0 * math.pi)


class NotPositiveDefiniteError(np.linalg.LinAlgError):
    """A covariance that must be positive definite (the innovation covariance ``S``) is not."""


def symmetrise(A: np.ndarray) -> np.ndarray:
    """``(A + A^T) / 2`` over the last two axes (exactly symmetric)."""
    return 0.5 * (A + np.swapaxes(A, -1, -2))


def not_pd(S: np.ndarray) -> NotPositiveDefiniteError:
    """The error naming the filter (batch index) of (..., m, m) ``S`` with the smallest eigenvalue."""
    with np.errstate(invalid="ignore"):
        ok = np.isfinite(S).all(axis=(-2, -1))
        eig_min = np.where(ok, np.linalg.eigvalsh(np.where(ok[..., None, None], S, 1.0))[..., 0], np.nan)
    bad = np.unravel_index(int(np.argmin(np.where(np.isnan(eig_min), -np.inf, eig_min))), eig_min.shape)
    return NotPositiveDefiniteError(
        f"innovation covariance S of filter {tuple(int(i) for i in bad)} is not positive definite "
        f"(smallest eigenvalue {float(eig_min[bad]):.3g}); check that R is positive definite "
        f"and P is finite"
    )


def predict_arrays(
    x: np.ndarray, P: np.ndarray, F: np.ndarray, Q: np.ndarray, Bu: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray]:
    """``x' = F x + Bu`` and ``P' = F P F^T + Q`` (symmetrised), batched; shapes in the module docstring."""
    x_new = (F @ x[..., None])[..., 0]
    if Bu is not None:
        x_new = x_new + Bu
    P_new = symmetrise(F @ P @ np.swapaxes(F, -1, -2) + Q)
    return np.broadcast_to(x_new, P_new.shape[:-1]).copy(), P_new


def update_arrays(
    x: np.ndarray,
    P: np.ndarray,
    z: np.ndarray,
    H: np.ndarray,
    R: np.ndarray,
    measured: np.ndarray | None,
    innovation: bool = False,
) -> dict[str, np.ndarray]:
    """Joseph-form update of every filter; ``measured`` (...) False rows keep ``x``, ``P`` (None: all).

    ``innovation`` True says ``z`` already is the innovation ``y`` (an extended filter's
    ``residual(z, h(x))``). Returns ``x, P`` (posterior) and ``y, S, K, d2, log_likelihood``; ``S``
    and ``K`` are those a measurement would have had, for every row. Raises
    NotPositiveDefiniteError naming the first filter whose ``S`` is not positive definite.
    """
    n, m = x.shape[-1], z.shape[-1]
    batch = np.broadcast_shapes(
        x.shape[:-1], P.shape[:-2], z.shape[:-1], H.shape[:-2], R.shape[:-2], () if measured is None else measured.shape
    )
    x, z = np.broadcast_to(x, batch + (n,)), np.broadcast_to(z, batch + (m,))
    P, H = np.broadcast_to(P, batch + (n, n)), np.broadcast_to(H, batch + (m, n))
    y = z.copy() if innovation else z - (H @ x[..., None])[..., 0]
    if measured is not None:
        y = np.where(measured[..., None], y, 0.0)
    HP = H @ P
    S = symmetrise(HP @ np.swapaxes(H, -1, -2) + R)
    if not np.isfinite(S).all():
        raise not_pd(S)
    try:
        L = np.linalg.cholesky(S)
    except np.linalg.LinAlgError:
        raise not_pd(S) from None
    W = np.linalg.solve(L, np.concatenate([HP, y[..., None]], axis=-1))  # L W = [H P | y]
    X = np.linalg.solve(np.swapaxes(L, -1, -2), W)  # L^T X = W: X = S^-1 [H P | y]
    K = np.swapaxes(X[..., :n], -1, -2)
    d2 = np.square(W[..., n]).sum(axis=-1)
    log_det = 2.0 * np.log(np.diagonal(L, axis1=-2, axis2=-1)).sum(axis=-1)
    A = np.eye(n) - K @ H
    P_post = symmetrise(A @ P @ np.swapaxes(A, -1, -2) + K @ R @ np.swapaxes(K, -1, -2))
    out = {
        "x": x + (K @ y[..., None])[..., 0],
        "P": P_post,
        "y": y,
        "S": S,
        "K": K,
        "d2": d2,
        "log_likelihood": -0.5 * (d2 + log_det + m * LOG_2PI),
    }
    if measured is not None:
        out["x"] = np.where(measured[..., None], out["x"], x)
        out["P"] = np.where(measured[..., None, None], out["P"], P)
        out["y"] = np.where(measured[..., None], y, np.nan)
        for key in ("d2", "log_likelihood"):
            out[key] = np.where(measured, out[key], np.nan)
    return out
