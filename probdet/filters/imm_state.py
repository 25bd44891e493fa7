"""The state value and update result of the batched IMM estimator (:mod:`probdet.filters.imm`).

:class:`IMMState` holds ``N`` tracks under ``M`` models: means (N, M, n), covariances (N, M, n, n)
and model probabilities (N, M); :class:`IMMUpdateResult` holds what one :func:`~probdet.filters.imm.imm_update`
computed per track and model.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from probdet.errors import InputError

__all__ = ["IMMState", "IMMUpdateResult"]


@dataclass(frozen=True, slots=True)
class IMMState:
    """Model-conditioned estimates and model probabilities of ``N`` tracks under ``M`` models.

    Attributes
    ----------
    x : ndarray, shape (N, M, n)
        Mean of each track under each model.
    P : ndarray, shape (N, M, n, n)
        Covariance of each track under each model.
    mu : ndarray, shape (N, M)
        Model probabilities (rows sum to 1): posterior after :func:`imm_update`, predicted
        (``cbar``) after :func:`imm_predict`.
    """

    x: np.ndarray
    P: np.ndarray
    mu: np.ndarray

    def __post_init__(self) -> None:
        x = np.asarray(self.x, dtype=float)
        P = np.asarray(self.P, dtype=float)
        mu = np.asarray(self.mu, dtype=float)
        if x.ndim != 3:
            raise InputError(f"x must have shape (N, M, n), got {x.shape}")
        if P.shape != x.shape + (x.shape[2],):
            raise InputError(f"P must have shape (N, M, n, n) = {x.shape + (x.shape[2],)}, got {P.shape}")
        if mu.shape != x.shape[:2]:
            raise InputError(f"mu must have shape (N, M) = {x.shape[:2]}, got {mu.shape}")
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "P", P)
        object.__setattr__(self, "mu", mu)

    @property
    def N(self) -> int:
        """Number of tracks."""
        return self.x.shape[0]

    @property
    def M(self) -> int:
        """Number of models."""
        return self.x.shape[1]

    @property
    def n(self) -> int:
        """State dimension."""
        return self.x.shape[2]

    @classmethod
    def broadcast(cls, x: np.ndarray, P: np.ndarray, mu: np.ndarray, N: int) -> IMMState:
        """``N`` tracks starting alike: ``x`` (n,) or (M, n), ``P`` (n, n) or (M, n, n), ``mu`` (M,)."""
        mu = np.asarray(mu, dtype=float)
        if mu.ndim != 1 or mu.size < 2 or np.any(mu < 0) or mu.sum() <= 0:
            raise InputError(f"mu must be (M,) non-negative with M >= 2 and a positive sum, got {mu}")
        M = mu.size
        x = np.broadcast_to(np.asarray(x, dtype=float), (M, np.shape(x)[-1]))
        P = np.broadcast_to(np.asarray(P, dtype=float), (M,) + np.shape(P)[-2:])
        return cls(np.tile(x, (N, 1, 1)), np.tile(P, (N, 1, 1, 1)), np.tile(mu / mu.sum(), (N, 1)))


@dataclass(frozen=True, slots=True)
class IMMUpdateResult:
    """Per-track, per-model results of one :func:`imm_update` (model axis second).

    Attributes
    ----------
    y : ndarray, shape (N, M, m)
        Innovation of each model; NaN where ``mask`` is False.
    S : ndarray, shape (N, M, m, m)
        Innovation covariance of each model.
    K : ndarray, shape (N, M, n, m)
        Kalman gain of each model.
    d2 : ndarray, shape (N, M)
        Squared Mahalanobis distance of each model's innovation; NaN where masked.
    log_likelihood : ndarray, shape (N, M)
        ``log N(y_j; 0, S_j)`` of each model [nats]; NaN where masked.
    log_likelihood_mixture : ndarray, shape (N,)
        ``log sum_j cbar_j N(y_j; 0, S_j)``, the measurement's likelihood under the IMM; NaN where
        masked.
    mask : ndarray, shape (N,), bool
        True where a measurement was applied.
    """

    y: np.ndarray
    S: np.ndarray
    K: np.ndarray
    d2: np.ndarray
    log_likelihood: np.ndarray
    log_likelihood_mixture: np.ndarray
    mask: np.ndarray
