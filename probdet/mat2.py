"""Closed-form 2x2 matrix algebra, batched over the leading axis.

Every floor point carries 2x2 covariances and Jacobians. ``np.linalg`` and multi-operand
``einsum`` pay a per-call overhead that dominates at these sizes; the explicit formulas here
are elementwise array arithmetic, exact up to rounding (tests hold them to ``np.linalg``).
"""

from __future__ import annotations

import numpy as np

__all__ = ["det2", "inv2", "outer2", "sandwich2", "sandwich2_t", "mahalanobis2", "eigh2"]


def det2(A: np.ndarray) -> np.ndarray:
    """Determinants (N,) of matrices (N, 2, 2)."""
    return A[:, 0, 0] * A[:, 1, 1] - A[:, 0, 1] * A[:, 1, 0]


def inv2(A: np.ndarray) -> np.ndarray:
    """Inverses (N, 2, 2) of matrices (N, 2, 2) (inf/NaN where singular, as the formula gives).

    Examples
    --------
    >>> inv2(np.array([[[2.0, 1.0], [1.0, 1.0]]]))[0].tolist()
    [[1.0, -1.0], [-1.0, 2.0]]
    """
    d = det2(A)
    out = np.empty_like(A, dtype=np.result_type(A, 1.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        inv_d = 1.0 / d
    out[:, 0, 0] = A[:, 1, 1] * inv_d
    out[:, 1, 1] = A[:, 0, 0] * inv_d
    out[:, 0, 1] = -A[:, 0, 1] * inv_d
    out[:, 1, 0] = -A[:, 1, 0] * inv_d
    return out


def sandwich2(A: np.ndarray, S: np.ndarray) -> np.ndarray:
    """``A S A^T`` (N, 2, 2) for A (N, 2, 2) and symmetric S (N, 2, 2) or (2, 2); symmetric output."""
    S = np.broadcast_to(S, A.shape)
    s00, s01, s11 = S[:, 0, 0], S[:, 0, 1], S[:, 1, 1]
    a00, a01, a10, a11 = A[:, 0, 0], A[:, 0, 1], A[:, 1, 0], A[:, 1, 1]
    # rows of A S
    m00, m01 = a00 * s00 + a01 * s01, a00 * s01 + a01 * s11
    m10, m11 = a10 * s00 + a11 * s01, a10 * s01 + a11 * s11
    out = np.empty(A.shape, dtype=np.result_type(A, S))
    out[:, 0, 0] = m00 * a00 + m01 * a01
    out[:, 1, 1] = m10 * a10 + m11 * a11
    out[:, 0, 1] = out[:, 1, 0] = m00 * a10 + m01 * a11
    return out


def outer2(v: np.ndarray) -> np.ndarray:
    """Outer products ``v v^T`` (N, 2, 2) of vectors (N, 2)."""
    out = np.empty((v.shape[0], 2, 2), dtype=v.dtype)
    out[:, 0, 0] = v[:, 0] * v[:, 0]
    out[:, 1, 1] = v[:, 1] * v[:, 1]
    out[:, 0, 1] = out[:, 1, 0] = v[:, 0] * v[:, 1]
    return out


def sandwich2_t(A: np.ndarray) -> np.ndarray:
    """``A A^T`` (N, 2, 2) for A (N, 2, 2)."""
    a00, a01, a10, a11 = A[:, 0, 0], A[:, 0, 1], A[:, 1, 0], A[:, 1, 1]
    out = np.empty(A.shape, dtype=A.dtype)
    out[:, 0, 0] = a00 * a00 + a01 * a01
    out[:, 1, 1] = a10 * a10 + a11 * a11
    out[:, 0, 1] = out[:, 1, 0] = a00 * a10 + a01 * a11
    return out


def mahalanobis2(S: np.ndarray, x: np.ndarray) -> np.ndarray:
    """Squared Mahalanobis distances ``x^T S^-1 x`` (...,) for symmetric S (..., 2, 2), x (..., 2)."""
    s00, s01, s11 = S[..., 0, 0], S[..., 0, 1], S[..., 1, 1]
    a, b = x[..., 0], x[..., 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        return (s11 * a * a - 2.0 * s01 * a * b + s00 * b * b) / (s00 * s11 - s01 * s01)


def eigh2(S: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Eigenvalues (N, 2), ascending, and unit eigenvectors (N, 2, 2) (columns) of symmetric S (N, 2, 2).

    The same convention as ``np.linalg.eigh``; an eigenvector's sign is arbitrary.
    """
    a, b, c = S[:, 0, 0], S[:, 0, 1], S[:, 1, 1]
    mean = 0.5 * (a + c)
    rad = np.hypot(0.5 * (a - c), b)
    lam = np.stack([mean - rad, mean + rad], axis=1)
    # the larger eigenvalue's direction: angle phi with tan(2 phi) = 2b / (a - c)
    phi = 0.5 * np.arctan2(2.0 * b, a - c)
    cs, sn = np.cos(phi), np.sin(phi)
    vec = np.empty(S.shape, dtype=lam.dtype)
    vec[:, 0, 1], vec[:, 1, 1] = cs, sn  # strong direction, second column
    vec[:, 0, 0], vec[:, 1, 0] = -sn, cs  # weak direction, first column
    return lam, vec
