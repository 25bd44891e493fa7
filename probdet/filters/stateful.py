"""filterpy's ``KalmanFilter`` interface over N batched filters; all maths is in :mod:`.kalman`."""

from __future__ import annotations

import numpy as np

from probdet.errors import InputError
from probdet.filters.kalman import GaussianState, UpdateResult, predict, update

__all__ = ["BatchKalmanFilter"]


class BatchKalmanFilter:
    """``N`` linear Kalman filters with filterpy's attribute names, batched on the leading axis.

    A thin stateful shell over :func:`probdet.filters.predict` and :func:`probdet.filters.update`
    for users who expect filterpy's ``KalmanFilter``: assign ``x, P, F, Q, H, R`` (and ``B``), call
    :meth:`predict` and :meth:`update`, read ``y, S, K, log_likelihood, mahalanobis``.
    Differences from filterpy: states are rows (``x`` is ``(N, dim_x)``, not a column); matrices
    may be shared ``(a, b)`` or per filter ``(N, a, b)``; ``update(z, mask=...)`` takes one
    measurement per filter and leaves filters whose ``mask`` is False at their prior, with NaN
    ``y``, ``log_likelihood`` and ``mahalanobis`` (filterpy's ``update(None)`` reports ``y = 0``).

    Parameters
    ----------
    dim_x, dim_z : int
        State and measurement dimensions.
    N : int
        Number of filters.
    dim_u : int, optional
        Control dimension (``B`` starts as None, as in filterpy).

    Examples
    --------
    >>> kf = BatchKalmanFilter(dim_x=2, dim_z=1, N=3)
    >>> kf.F = np.array([[1.0, 1.0], [0.0, 1.0]])
    >>> kf.H = np.array([[1.0, 0.0]])
    >>> kf.Q = 0.01 * np.eye(2)
    >>> kf.predict()
    >>> kf.update(np.array([[1.0], [2.0], [3.0]]))
    >>> kf.x.shape, kf.y.ravel(), kf.mahalanobis.round(3)  # |y| / sqrt(P_prior[0, 0] + R) = |y| / sqrt(3.01)
    ((3, 2), array([1., 2., 3.]), array([0.576, 1.153, 1.729]))
    """

    def __init__(self, dim_x: int, dim_z: int, N: int, dim_u: int = 0) -> None:
        if dim_x < 1 or dim_z < 1 or N < 0 or dim_u < 0:
            raise InputError(f"need dim_x >= 1, dim_z >= 1, N >= 0, dim_u >= 0; got dim_x={dim_x}, "
                             f"dim_z={dim_z}, N={N}, dim_u={dim_u}")
        self.dim_x, self.dim_z, self.dim_u, self.N = dim_x, dim_z, dim_u, N
        self.x = np.zeros((N, dim_x))
        self.P = np.tile(np.eye(dim_x), (N, 1, 1))
        self.F = np.eye(dim_x)
        self.Q = np.eye(dim_x)
        self.B: np.ndarray | None = None
        self.H = np.zeros((dim_z, dim_x))
        self.R = np.eye(dim_z)
        self.z = np.full((N, dim_z), np.nan)
        self.y = np.zeros((N, dim_z))
        self.S = np.zeros((N, dim_z, dim_z))
        self.K = np.zeros((N, dim_x, dim_z))
        self.result: UpdateResult | None = None
        self.x_prior, self.P_prior = self.x.copy(), self.P.copy()
        self.x_post, self.P_post = self.x.copy(), self.P.copy()

    @property
    def state(self) -> GaussianState:
        """The current ``x``, ``P`` as a :class:`GaussianState` value."""
        return GaussianState(self.x, self.P)

    def _store(self, state: GaussianState) -> None:
        self.x, self.P = state.x, state.P

    def predict(self, u: np.ndarray | None = None, B: np.ndarray | None = None,
                F: np.ndarray | None = None, Q: np.ndarray | None = None, *,
                mask: np.ndarray | None = None) -> None:
        """Predict every filter (filterpy's ``predict(u, B, F, Q)``); ``mask`` as in :func:`predict`."""
        s = predict(self.state, self.F if F is None else F, self.Q if Q is None else Q,
                    self.B if B is None else B, u, mask=mask)
        self._store(s)
        self.x_prior, self.P_prior = s.x.copy(), s.P.copy()

    def update(self, z: np.ndarray, R: np.ndarray | None = None, H: np.ndarray | None = None, *,
               mask: np.ndarray | None = None) -> None:
        """Update every filter with its row of ``z`` (N, dim_z); ``mask`` False rows are skipped."""
        s, res = update(self.state, z, self.H if H is None else H, self.R if R is None else R, mask=mask)
        self._store(s)
        self.result = res
        self.y, self.S, self.K = res.y, res.S, res.K
        zz = np.asarray(z, dtype=float).reshape(self.N, -1)
        self.z = np.where(res.mask[:, None], zz, np.nan)
        self.x_post, self.P_post = s.x.copy(), s.P.copy()

    def _last(self, name: str) -> np.ndarray:
        if self.result is None:
            return np.full(self.N, np.nan)
        return getattr(self.result, name)

    @property
    def log_likelihood(self) -> np.ndarray:
        """Log-likelihood of each filter's last measurement, shape (N,); NaN where masked."""
        return self._last("log_likelihood")

    @property
    def likelihood(self) -> np.ndarray:
        """``exp(log_likelihood)``, shape (N,) (not floored, unlike filterpy)."""
        return np.exp(self.log_likelihood)

    @property
    def mahalanobis(self) -> np.ndarray:
        """Mahalanobis distance ``sqrt(y^T S^-1 y)`` of the last measurement, shape (N,)."""
        return self._last("mahalanobis")

    @property
    def d2(self) -> np.ndarray:
        """Squared Mahalanobis distance of the last measurement, shape (N,)."""
        return self._last("d2")
