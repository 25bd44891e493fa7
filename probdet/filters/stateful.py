"""filterpy's ``KalmanFilter`` and ``IMMEstimator`` interfaces over N batched filters.

Thin stateful shells: all maths is in :mod:`.kalman` and :mod:`.imm`.
"""

from __future__ import annotations

import numpy as np

from probdet.errors import InputError
from probdet.filters.imm import IMMState, IMMUpdateResult, combine, imm_predict, imm_update, mixing_probabilities
from probdet.filters.kalman import GaussianState, MeasurementFunction, Residual, UpdateResult, predict, update

__all__ = ["BatchKalmanFilter", "BatchIMMEstimator"]


class BatchKalmanFilter:
    """``N`` linear Kalman filters with filterpy's attribute names, batched on the leading axis.

    A thin stateful shell over :func:`probdet.filters.predict` and :func:`probdet.filters.update`
    for users who expect filterpy's ``KalmanFilter``: assign ``x, P, F, Q, H, R`` (and ``B``), call
    :meth:`predict` and :meth:`update`, read ``y, S, K, log_likelihood, mahalanobis``.
    Differences from filterpy: states are rows (``x`` is ``(N, dim_x)``, not a column); matrices
    may be shared ``(a, b)`` or per filter ``(N, a, b)``; ``update(z, mask=...)`` takes one
    measurement per filter and leaves filters whose ``mask`` is False at their prior, with NaN
    ``y``, ``log_likelihood`` and ``mahalanobis`` (filterpy's ``update(None)`` reports ``y = 0``).

    One filter (``N = 1``, the default) takes filterpy's single-track shapes: ``x`` may be assigned
    as ``(dim_x,)`` or ``(dim_x, 1)`` (with any ``N``: the same state for every filter), ``P`` as
    ``(dim_x, dim_x)``, ``z`` given as ``(dim_z,)``, ``(dim_z, 1)`` or, for ``dim_z = 1``, a scalar;
    ``Q`` and ``R`` may be scalars (times the identity). ``x`` always reads back as ``(N, dim_x)``.

    Extended filters: ``update(z, H=HJacobian, h=Hx, residual_z=...)`` with vectorised hooks,
    ``H(x)`` and ``h(x)`` of the (N, dim_x) prior means (filterpy's ``ExtendedKalmanFilter.update``
    with ``HJacobian``, ``Hx`` and ``residual``); see :func:`probdet.filters.update`.

    Parameters
    ----------
    dim_x, dim_z : int
        State and measurement dimensions.
    N : int, optional
        Number of filters (1: one filter, as filterpy's ``KalmanFilter``).
    dim_u : int, optional
        Control dimension (``B`` starts as None, as in filterpy).
    backend : {"numpy", "numba"}, optional
        The kernels to run (None: the fastest available), as in :func:`probdet.filters.predict`.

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

    One track, as in filterpy:

    >>> one = BatchKalmanFilter(dim_x=2, dim_z=1)
    >>> one.x = np.array([[0.0], [1.0]])
    >>> one.F, one.H, one.R = np.array([[1.0, 1.0], [0.0, 1.0]]), np.array([[1.0, 0.0]]), 0.5
    >>> one.predict()
    >>> one.update(1.2)
    >>> one.x.shape, one.y.shape
    ((1, 2), (1, 1))
    """

    def __init__(self, dim_x: int, dim_z: int, N: int = 1, dim_u: int = 0, *, backend: str | None = None) -> None:
        if dim_x < 1 or dim_z < 1 or N < 0 or dim_u < 0:
            raise InputError(
                f"need dim_x >= 1, dim_z >= 1, N >= 0, dim_u >= 0; got dim_x={dim_x}, "
                f"dim_z={dim_z}, N={N}, dim_u={dim_u}"
            )
        self.dim_x, self.dim_z, self.dim_u, self.N = dim_x, dim_z, dim_u, N
        self.backend = backend
        self._x = np.zeros((N, dim_x))
        self._P = np.tile(np.eye(dim_x), (N, 1, 1))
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
    def x(self) -> np.ndarray:
        """State means, (N, dim_x); assign (N, dim_x), or (dim_x,) / (dim_x, 1) for every filter."""
        return self._x

    @x.setter
    def x(self, value: np.ndarray) -> None:
        v = np.asarray(value, dtype=float)
        if v.shape != (self.N, self.dim_x):
            if v.shape not in ((self.dim_x,), (self.dim_x, 1)):
                raise InputError(
                    f"x must have shape (N, dim_x) = ({self.N}, {self.dim_x}), ({self.dim_x},) "
                    f"or ({self.dim_x}, 1), got {v.shape}"
                )
            v = np.tile(v.reshape(self.dim_x), (self.N, 1))
        self._x = v

    @property
    def P(self) -> np.ndarray:
        """State covariances, (N, dim_x, dim_x); assign that, or (dim_x, dim_x) for every filter."""
        return self._P

    @P.setter
    def P(self, value: np.ndarray) -> None:
        v = np.asarray(value, dtype=float)
        n = self.dim_x
        if v.shape != (self.N, n, n):
            if v.shape != (n, n):
                raise InputError(
                    f"P must have shape (N, dim_x, dim_x) = ({self.N}, {n}, {n}) or ({n}, {n}), got {v.shape}"
                )
            v = np.tile(v, (self.N, 1, 1))
        self._P = v

    @property
    def state(self) -> GaussianState:
        """The current ``x``, ``P`` as a :class:`GaussianState` value."""
        return GaussianState(self.x, self.P)

    def _store(self, state: GaussianState) -> None:
        self._x, self._P = state.x, state.P

    def _square(self, A: np.ndarray, dim: int) -> np.ndarray:
        """``A``, a scalar taken as ``A`` times the (dim, dim) identity (filterpy accepts ``R = 5``)."""
        A = np.asarray(A, dtype=float)
        return A * np.eye(dim) if A.ndim == 0 else A

    def _measurements(self, z: np.ndarray | float | None) -> tuple[np.ndarray, np.ndarray | None]:
        """``z`` as (N, dim_z) and the mask it implies (None: one of filterpy's ``update(None)``)."""
        N, m = self.N, self.dim_z
        if z is None:
            return np.full((N, m), np.nan), np.zeros(N, dtype=bool)
        v = np.asarray(z, dtype=float)
        if v.shape == (N, m) or (v.shape == (N,) and m == 1):
            return v.reshape(N, m), None
        if N == 1 and v.shape in ((m,), (m, 1), () if m == 1 else (m,)):
            return v.reshape(1, m), None
        raise InputError(
            f"z must have shape (N, dim_z) = ({N}, {m})"
            + (f", ({m},) or ({m}, 1)" if N == 1 else "")
            + f" or None, got {v.shape}"
        )

    def predict(
        self,
        u: np.ndarray | None = None,
        B: np.ndarray | None = None,
        F: np.ndarray | None = None,
        Q: np.ndarray | None = None,
        *,
        mask: np.ndarray | None = None,
    ) -> None:
        """Predict every filter (filterpy's ``predict(u, B, F, Q)``); ``mask`` as in :func:`predict`."""
        s = predict(
            self.state,
            self.F if F is None else F,
            self._square(self.Q if Q is None else Q, self.dim_x),
            self.B if B is None else B,
            u,
            mask=mask,
            backend=self.backend,
        )
        self._store(s)
        self.x_prior, self.P_prior = s.x.copy(), s.P.copy()

    def update(
        self,
        z: np.ndarray | float | None,
        R: np.ndarray | None = None,
        H: np.ndarray | MeasurementFunction | None = None,
        *,
        mask: np.ndarray | None = None,
        h: MeasurementFunction | None = None,
        residual_z: Residual | None = None,
    ) -> None:
        """Update every filter with its row of ``z`` (N, dim_z); ``mask`` False rows are skipped.

        ``z`` None skips every filter (filterpy's ``update(None)``). ``H`` may be a Jacobian
        function ``H(x)``, ``h(x)`` the measurement function and ``residual_z(a, b)`` the residual,
        all vectorised over the (N, dim_x) prior means (:func:`probdet.filters.update`).
        """
        zz, none_mask = self._measurements(z)
        if none_mask is not None:
            mask = none_mask
        R = self._square(self.R if R is None else R, self.dim_z)
        s, res = update(
            self.state, zz, self.H if H is None else H, R, mask=mask, h=h, residual_z=residual_z, backend=self.backend
        )
        self._store(s)
        self.result = res
        self.y, self.S, self.K = res.y, res.S, res.K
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


def _stack_models(mats: list[np.ndarray], N: int) -> np.ndarray:
    """Each model's matrix, shared (a, b) or per filter (N, a, b), as one (1 or N, M, a, b) array."""
    mats = [np.asarray(a, dtype=float) for a in mats]
    if all(a.ndim == 2 for a in mats):
        return np.stack(mats)[None]
    return np.stack([np.broadcast_to(a, (N,) + a.shape[-2:]) for a in mats], axis=1)


class BatchIMMEstimator:
    """filterpy's ``IMMEstimator`` interface over ``N`` tracks; all maths is in :mod:`.imm`.

    Parameters
    ----------
    filters : sequence of BatchKalmanFilter
        One per model (M >= 2), all with the same ``N`` and ``dim_x``; each holds its model's
        ``F, Q, H, R`` (``B`` too when ``predict(u)`` is used) and its model-conditioned ``x, P``.
    mu : ndarray, shape (M,) or (N, M)
        Initial model probabilities (normalised here, as filterpy does).
    M : ndarray, shape (M, M) or (N, M, M)
        Markov transition matrix, ``M[i, j] = P(model j next | model i now)``.

    Attributes
    ----------
    x, P : ndarray, shapes (N, dim_x), (N, dim_x, dim_x)
        Combined estimate. After :meth:`predict` it is weighted by the predicted model
        probabilities ``cbar`` (filterpy weights by the previous ``mu``); after :meth:`update`
        by ``mu``, as filterpy.
    mu : ndarray, shape (N, M)
        Model probabilities after the last update (unchanged by predict, as in filterpy).
    cbar, omega : ndarray, shapes (N, M), (N, M, M)
        Predicted model probabilities and mixing weights for the next predict.
    likelihood : ndarray, shape (N, M)
        Each model's likelihood of the last measurement (NaN where masked).
    log_likelihood : ndarray, shape (N,)
        Log-likelihood of the last measurement under the IMM mixture (NaN where masked).

    Examples
    --------
    >>> fs = [BatchKalmanFilter(dim_x=1, dim_z=1, N=4) for _ in range(2)]
    >>> for f, q in zip(fs, [1e-4, 1.0]):  # a nearly static and a random-walk model
    ...     f.H, f.Q, f.R = np.eye(1), q * np.eye(1), 0.01 * np.eye(1)
    >>> imm = BatchIMMEstimator(fs, mu=np.array([0.5, 0.5]), M=np.array([[0.97, 0.03], [0.03, 0.97]]))
    >>> for z in [0.0, 1.0, 2.0, 3.0]:  # a track that moves one unit per step
    ...     imm.predict()
    ...     imm.update(np.full(4, z))
    >>> bool(imm.mu[0, 1] > 0.99)  # the random walk explains it
    True
    """

    def __init__(self, filters: list[BatchKalmanFilter], mu: np.ndarray, M: np.ndarray) -> None:
        if len(filters) < 2:
            raise InputError("filters must contain at least two filters")
        N, n = filters[0].N, filters[0].dim_x
        if any(f.N != N or f.dim_x != n for f in filters):
            raise InputError("all filters must have the same N and dim_x")
        self.filters = list(filters)
        self.N = N
        mu = np.broadcast_to(np.asarray(mu, dtype=float), (N, len(filters)))
        self.mu = mu / mu.sum(axis=1, keepdims=True)
        self.M = np.asarray(M, dtype=float)
        self.likelihood = np.zeros((N, len(filters)))
        self.log_likelihood = np.full(N, np.nan)
        self.result: IMMUpdateResult | None = None
        self.cbar, self.omega = mixing_probabilities(self.mu, self.M)
        self._combine(self.mu)
        self.x_prior, self.P_prior = self.x.copy(), self.P.copy()
        self.x_post, self.P_post = self.x.copy(), self.P.copy()

    def _gather(self, mu: np.ndarray) -> IMMState:
        return IMMState(
            np.stack([f.x for f in self.filters], axis=1), np.stack([f.P for f in self.filters], axis=1), mu
        )

    def _scatter(self, s: IMMState) -> None:
        for j, f in enumerate(self.filters):
            f.x, f.P = s.x[:, j], s.P[:, j]

    def _combine(self, mu: np.ndarray) -> None:
        c = combine(self._gather(mu))
        self.x, self.P = c.x, c.P

    def predict(self, u: np.ndarray | None = None, *, mask: np.ndarray | None = None) -> None:
        """Mix, then predict every model with its own ``F, Q`` (and ``B`` with ``u``)."""
        B = None if u is None else _stack_models([f.B for f in self.filters], self.N)
        s = imm_predict(
            self._gather(self.mu),
            _stack_models([f.F for f in self.filters], self.N),
            _stack_models([f._square(f.Q, f.dim_x) for f in self.filters], self.N),
            self.M,
            B,
            u,
            mask=mask,
            backend=self.filters[0].backend,
        )
        self._scatter(s)
        for f in self.filters:
            f.x_prior, f.P_prior = f.x.copy(), f.P.copy()
        self.cbar = s.mu
        self._combine(s.mu)
        self.x_prior, self.P_prior = self.x.copy(), self.P.copy()

    def update(
        self,
        z: np.ndarray | float | None,
        *,
        mask: np.ndarray | None = None,
        H: MeasurementFunction | None = None,
        h: MeasurementFunction | None = None,
        residual_z: Residual | None = None,
    ) -> None:
        """Update every model with ``z`` (N, dim_z) and the model probabilities ``mu``.

        ``z`` takes the shapes :meth:`BatchKalmanFilter.update` takes. An extended update passes
        ``H(x)`` (the Jacobian), ``h(x)`` and ``residual_z(a, b)``, vectorised over the (N M, dim_x)
        model-conditioned means (track-major), as :func:`probdet.filters.imm_update`; each model's
        ``R`` stays its own.
        """
        f0 = self.filters[0]
        z, none_mask = f0._measurements(z)
        if none_mask is not None:
            mask = none_mask
        R = _stack_models([f._square(f.R, f.dim_z) for f in self.filters], self.N)
        s, res = imm_update(
            self._gather(self.cbar),
            z,
            _stack_models([f.H for f in self.filters], self.N) if H is None else H,
            R,
            mask=mask,
            h=h,
            residual_z=residual_z,
            backend=f0.backend,
        )
        self._scatter(s)
        for j, f in enumerate(self.filters):
            f.result = UpdateResult(
                res.y[:, j], res.S[:, j], res.K[:, j], res.d2[:, j], res.log_likelihood[:, j], res.mask
            )
            f.y, f.S, f.K = f.result.y, f.result.S, f.result.K
            f.x_post, f.P_post = f.x.copy(), f.P.copy()
        self.result = res
        self.mu = s.mu
        self.likelihood = np.exp(res.log_likelihood)
        self.log_likelihood = res.log_likelihood_mixture
        self.cbar, self.omega = mixing_probabilities(self.mu, self.M)
        self._combine(self.mu)
        self.x_post, self.P_post = self.x.copy(), self.P.copy()
