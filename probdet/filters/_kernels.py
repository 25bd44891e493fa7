"""Batched Kalman kernels over any leading batch shape; the public modules validate and wrap them.

Every array carries its batch on the leading axes and broadcasts by ``np.matmul`` rules: ``x`` is
``(..., n)``, ``P`` is ``(..., n, n)``, ``F`` and ``Q`` broadcast against ``P``, ``H`` is
``(..., m, n)`` and ``R`` is ``(..., m, m)``. No kernel mutates its inputs.
"""

from __future__ import annotations

import numpy as np

from probdet.errors import InputError

__all__ = ["NotPositiveDefiniteError", "symmetrise", "predict_arrays", "update_arrays", "LOG_2PI"]

LOG_2PI = float(np.log(2.0 * np.pi))


class NotPositiveDefiniteError(InputError):
    """A covariance that must be positive definite (the innovation covariance ``S``) is not."""


def symmetrise(A: np.ndarray) -> np.ndarray:
    """``(A + A^T) / 2`` over the last two axes."""
    return 0.5 * (A + np.swapaxes(A, -1, -2))


def _t(A: np.ndarray) -> np.ndarray:
    return np.swapaxes(A, -1, -2)


def predict_arrays(x: np.ndarray, P: np.ndarray, F: np.ndarray, Q: np.ndarray,
                   Bu: np.ndarray | None) -> tuple[np.ndarray, np.ndarray]:
    """``x' = F x + Bu`` and ``P' = F P F^T + Q`` (re-symmetrised), batched."""
    x_new = (F @ x[..., None])[..., 0]
    if Bu is not None:
        x_new = x_new + Bu
    P_new = symmetrise(F @ P @ _t(F) + Q)
    return x_new, P_new


def _cholesky(S: np.ndarray) -> np.ndarray:
    """Cholesky factors of (..., m, m) ``S``; a non-positive-definite one is named by its batch index."""
    try:
        return np.linalg.cholesky(S)
    except np.linalg.LinAlgError:
        eig_min = np.linalg.eigvalsh(S)[..., 0]
        bad = np.unravel_index(int(np.argmin(eig_min)), eig_min.shape)
        raise NotPositiveDefiniteError(
            f"innovation covariance S of filter {tuple(int(i) for i in bad)} is not positive definite "
            f"(smallest eigenvalue {float(eig_min[bad]):.3g}); check that R is positive definite "
            f"and P is finite") from None


def update_arrays(x: np.ndarray, P: np.ndarray, z: np.ndarray, H: np.ndarray, R: np.ndarray,
                  measured: np.ndarray) -> dict[str, np.ndarray]:
    """Joseph-form measurement update, batched; rows where ``measured`` is False keep ``x``, ``P``.

    ``K`` comes from one ``solve`` with ``S`` (no inverse), ``log|S|`` from its Cholesky factor.
    Returns a dict with ``x, P`` (posterior) and ``y, S, K, d2, log_likelihood``; ``y``, ``d2`` and
    ``log_likelihood`` are NaN where no measurement was applied, ``S`` and ``K`` are always the
    predicted innovation covariance and the gain that a measurement would have had.
    """
    n = x.shape[-1]
    Hx = (H @ x[..., None])[..., 0]
    meas = measured[..., None]
    y = np.where(meas, z - Hx, 0.0)
    PHt = P @ _t(H)  # (..., n, m)
    S = symmetrise(H @ PHt + R)
    m = S.shape[-1]
    L = _cholesky(S)
    rhs = np.concatenate([_t(PHt), y[..., None]], axis=-1)  # [H P | y], (..., m, n + 1)
    sol = np.linalg.solve(S, rhs)
    K = _t(sol[..., :n])  # P H^T S^-1, (..., n, m)
    d2 = np.maximum(np.einsum("...i,...i->...", y, sol[..., n]), 0.0)
    logdet = 2.0 * np.log(np.diagonal(L, axis1=-2, axis2=-1)).sum(-1)
    ll = -0.5 * (d2 + logdet + m * LOG_2PI)
    x_post = x + (K @ y[..., None])[..., 0]
    I_KH = np.eye(n) - K @ H
    P_post = symmetrise(I_KH @ P @ _t(I_KH) + K @ R @ _t(K))
    return {
        "x": np.where(meas, x_post, x),
        "P": np.where(meas[..., None], P_post, P),
        "y": np.where(meas, y, np.nan),
        "S": S,
        "K": K,
        "d2": np.where(measured, d2, np.nan),
        "log_likelihood": np.where(measured, ll, np.nan),
    }
