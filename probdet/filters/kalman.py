"""A batched linear Kalman filter as pure functions over a state value.

``N`` independent filters are held as stacked arrays, ``x`` of shape ``(N, n)`` and ``P`` of shape
``(N, n, n)``, in a frozen :class:`GaussianState`. :func:`predict` and :func:`update` return a new
state and never touch their inputs (as GTSAM's ``state = kf.predict(state, F, B, u, Q)``); every
matrix is either shared by all filters (``(n, n)``) or given per filter (``(N, n, n)``). The names
and meanings are filterpy's where they overlap (``x, P, F, Q, B, u, H, R, z, y, S, K``);
:class:`probdet.filters.BatchKalmanFilter` wraps these functions behind filterpy's stateful
interface.

Numerics: the update is in Joseph form, ``P+ = (I - K H) P (I - K H)^T + K R K^T``, the gain comes
from a Cholesky solve ``S K^T = H P`` (never an explicit inverse), ``log|S|`` from the same
factor, and every covariance leaves exactly symmetric. ``P`` is assumed symmetric on input
(every state these functions return is).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from probdet.errors import InputError
from probdet.filters._dispatch import predict_arrays, update_arrays

__all__ = ["GaussianState", "UpdateResult", "predict", "update", "as_matrix", "MeasurementFunction", "Residual"]

#: ``h(x)``: predicted measurements (K, m) of states (K, n), vectorised over the K rows
MeasurementFunction = Callable[[np.ndarray], np.ndarray]
#: ``residual_z(a, b)``: the difference ``a - b`` of measurements (K, m), e.g. with angles wrapped
Residual = Callable[[np.ndarray, np.ndarray], np.ndarray]


@dataclass(frozen=True, slots=True)
class GaussianState:
    """Means and covariances of ``N`` independent Gaussian estimates (one row per filter).

    Attributes
    ----------
    x : ndarray, shape (N, n)
        State means, in the units of the user's state vector.
    P : ndarray, shape (N, n, n)
        State covariances (symmetric positive semi-definite), the square of those units.

    Examples
    --------
    >>> s = GaussianState.broadcast(np.zeros(2), np.eye(2), N=3)
    >>> s.x.shape, s.P.shape, s.N, s.n
    ((3, 2), (3, 2, 2), 3, 2)
    """

    x: np.ndarray
    P: np.ndarray

    def __post_init__(self) -> None:
        x = np.asarray(self.x, dtype=float)
        P = np.asarray(self.P, dtype=float)
        if x.ndim != 2:
            raise InputError(f"x must have shape (N, n), got {x.shape}")
        if P.shape != x.shape + (x.shape[1],):
            raise InputError(f"P must have shape (N, n, n) = {x.shape + (x.shape[1],)}, got {P.shape}")
        object.__setattr__(self, "x", x)
        object.__setattr__(self, "P", P)

    @classmethod
    def _of(cls, x: np.ndarray, P: np.ndarray) -> GaussianState:
        """A state of float arrays already known to have the shapes (N, n) and (N, n, n): no checks."""
        state = object.__new__(cls)
        object.__setattr__(state, "x", x)
        object.__setattr__(state, "P", P)
        return state

    @property
    def N(self) -> int:
        """Number of filters."""
        return self.x.shape[0]

    @property
    def n(self) -> int:
        """State dimension."""
        return self.x.shape[1]

    @classmethod
    def broadcast(cls, x: np.ndarray, P: np.ndarray, N: int) -> GaussianState:
        """``N`` copies of one estimate: ``x`` of shape (n,), ``P`` of shape (n, n)."""
        x = np.asarray(x, dtype=float)
        P = np.asarray(P, dtype=float)
        if x.ndim != 1 or P.shape != (x.size, x.size):
            raise InputError(f"need x of shape (n,) and P of shape (n, n), got {x.shape} and {P.shape}")
        return cls(np.tile(x, (N, 1)), np.tile(P, (N, 1, 1)))


@dataclass(frozen=True, slots=True)
class UpdateResult:
    """What one batched measurement update saw, per filter.

    Attributes
    ----------
    y : ndarray, shape (N, m)
        Innovation ``z - H x_prior`` (filterpy's ``y``; DESIGN.md's ``nu``); NaN rows where
        ``mask`` is False.
    S : ndarray, shape (N, m, m)
        Innovation covariance ``H P_prior H^T + R``; defined for every filter, masked ones included
        (it is what a gate around the prediction needs).
    K : ndarray, shape (N, n, m)
        Kalman gain ``P_prior H^T S^-1``; defined for every filter, applied only where ``mask``.
    d2 : ndarray, shape (N,)
        Squared Mahalanobis distance ``y^T S^-1 y`` (chi-square with m dof for a consistent
        filter); NaN where ``mask`` is False.
    log_likelihood : ndarray, shape (N,)
        ``log N(y; 0, S)`` [nats]; NaN where ``mask`` is False (no measurement, no evidence:
        ``np.nansum`` over steps gives each filter's total).
    mask : ndarray, shape (N,), bool
        True where a measurement was applied.
    """

    y: np.ndarray
    S: np.ndarray
    K: np.ndarray
    d2: np.ndarray
    log_likelihood: np.ndarray
    mask: np.ndarray

    @property
    def mahalanobis(self) -> np.ndarray:
        """Mahalanobis distance ``sqrt(d2)``, shape (N,), as filterpy's ``mahalanobis``; NaN if masked."""
        return np.sqrt(self.d2)

    @property
    def nu(self) -> np.ndarray:
        """The innovation ``y`` under DESIGN.md's name."""
        return self.y


def as_matrix(A: np.ndarray, name: str, N: int, rows: int, cols: int) -> np.ndarray:
    """``A`` as float, checked to be shared ``(rows, cols)`` or per filter ``(N, rows, cols)``.

    Examples
    --------
    >>> as_matrix(np.eye(2), "F", N=5, rows=2, cols=2).shape
    (2, 2)
    >>> as_matrix(np.eye(3), "F", N=5, rows=2, cols=2)
    Traceback (most recent call last):
    ...
    probdet.errors.InputError: F must have shape (2, 2) or (N, 2, 2) with N=5, got (3, 3)
    """
    A = np.asarray(A, dtype=float)
    if A.shape not in ((rows, cols), (N, rows, cols)):
        raise InputError(f"{name} must have shape ({rows}, {cols}) or (N, {rows}, {cols}) with N={N}, got {A.shape}")
    return A


def as_mask(mask: np.ndarray | None, N: int, name: str = "mask") -> np.ndarray:
    """``mask`` as a (N,) bool array (all True when None)."""
    if mask is None:
        return np.ones(N, dtype=bool)
    m = np.asarray(mask)
    if m.shape != (N,) or m.dtype != bool:
        raise InputError(f"{name} must be a bool array of shape ({N},), got {m.dtype} {m.shape}")
    return m


def as_measurements(z: np.ndarray, N: int) -> np.ndarray:
    """``z`` as a (N, m) float array (a (N,) one as m = 1); InputError for any other shape."""
    z = np.asarray(z, dtype=float)
    if z.ndim == 1:
        z = z[:, None]
    if z.ndim != 2 or z.shape[0] != N:
        raise InputError(f"z must have shape (N, m) with N={N}, got {z.shape}")
    return z


def check_measured_finite(z: np.ndarray, measured: np.ndarray) -> None:
    """Raise InputError naming the first row of (N, m) ``z`` that is to be applied but not finite."""
    if np.isfinite(z).all():
        return
    bad = measured & ~np.isfinite(z).all(axis=1)
    if bad.any():
        i = int(np.argmax(bad))
        raise InputError(
            f"z holds a non-finite value in row {i}, which is to be applied; "
            f"set mask[{i}] = False for a filter without a measurement"
        )


def control_term(B: np.ndarray | None, u: np.ndarray | None, N: int, n: int) -> np.ndarray | None:
    """``B u`` of shape (N, n) or (n,), or None without a control input; B alone is refused."""
    if u is None:
        return None
    if B is None:
        raise InputError("u was given without B; pass the control matrix B of shape (n, k) or (N, n, k)")
    B = np.asarray(B, dtype=float)
    if B.ndim not in (2, 3) or B.shape[-2] != n or (B.ndim == 3 and B.shape[0] != N):
        raise InputError(f"B must have shape ({n}, k) or (N, {n}, k) with N={N}, got {B.shape}")
    k = B.shape[-1]
    u = np.asarray(u, dtype=float)
    if u.shape not in ((k,), (N, k)):
        raise InputError(f"u must have shape ({k},) or (N, {k}) with N={N}, got {u.shape}")
    return (B @ u[..., None])[..., 0]


def predict(
    state: GaussianState,
    F: np.ndarray,
    Q: np.ndarray,
    B: np.ndarray | None = None,
    u: np.ndarray | None = None,
    *,
    mask: np.ndarray | None = None,
    backend: str | None = None,
) -> GaussianState:
    """Kalman prediction of every filter: ``x' = F x + B u``, ``P' = F P F^T + Q``.

    Parameters
    ----------
    state : GaussianState
        ``x`` (N, n) and ``P`` (N, n, n).
    F : ndarray, shape (n, n) or (N, n, n)
        State transition, shared or per filter.
    Q : ndarray, shape (n, n) or (N, n, n)
        Process noise covariance, shared or per filter.
    B : ndarray, shape (n, k) or (N, n, k), optional
        Control matrix (only used with ``u``).
    u : ndarray, shape (k,) or (N, k), optional
        Control input.
    mask : ndarray, shape (N,), bool, optional
        Filters to predict; the others keep their state unchanged (free slots of a
        :class:`probdet.filters.TrackBank`). All when None.
    backend : {"numpy", "numba"}, optional
        The kernel to run: the numpy reference or its compiled twin (which needs Numba); None
        takes :func:`probdet.filters.backend`, the compiled one when Numba can be imported.

    Returns
    -------
    GaussianState
        The prior, ``P`` re-symmetrised.

    Examples
    --------
    Constant velocity with dt = 1 s, two filters sharing F and Q:

    >>> s = GaussianState(np.array([[0.0, 1.0], [5.0, -2.0]]), np.tile(np.eye(2), (2, 1, 1)))
    >>> F = np.array([[1.0, 1.0], [0.0, 1.0]])
    >>> s1 = predict(s, F, 0.01 * np.eye(2))
    >>> s1.x
    array([[ 1.,  1.],
           [ 3., -2.]])
    >>> s1.P[0]
    array([[2.01, 1.  ],
           [1.  , 1.01]])
    """
    N, n = state.x.shape
    F = as_matrix(F, "F", N, n, n)
    Q = as_matrix(Q, "Q", N, n, n)
    x, P = predict_arrays(state.x, state.P, F, Q, None if u is None else control_term(B, u, N, n), backend)
    if mask is not None:
        keep = ~as_mask(mask, N)
        x = np.where(keep[:, None], state.x, x)
        P = np.where(keep[:, None, None], state.P, P)
    return GaussianState._of(x, P)


def innovation(
    x: np.ndarray,
    z: np.ndarray,
    H: np.ndarray,
    measured: np.ndarray,
    h: MeasurementFunction | None,
    residual_z: Residual | None,
) -> np.ndarray:
    """``residual_z(z, h(x))`` of (K, n) states and (K, m) measurements (``h(x) = H x`` and
    ``residual_z = np.subtract`` by default); unmeasured rows compare ``h(x)`` with itself."""
    K, m = z.shape
    if h is None:
        hx = (H @ x[..., None])[..., 0] if H.ndim == 3 else x @ H.T
    else:
        hx = np.asarray(h(x), dtype=float)
        if hx.shape != (K, m) and not (K == 1 and hx.shape == (m,)):
            raise InputError(f"h(x) must return the predicted measurements of shape ({K}, {m}), got {hx.shape}")
        hx = hx.reshape(K, m)
    z = np.where(measured[:, None], z, hx)
    if residual_z is None:
        return z - hx
    y = np.asarray(residual_z(z, hx), dtype=float)
    if y.shape != (K, m):
        raise InputError(f"residual_z(a, b) must return the innovations of shape ({K}, {m}), got {y.shape}")
    return y


def jacobian(H: np.ndarray | Callable[[np.ndarray], np.ndarray], x: np.ndarray, N: int, m: int, n: int) -> np.ndarray:
    """``H`` checked as shared (m, n) or per filter (N, m, n), or ``H(x)`` for a callable (a Jacobian)."""
    if callable(H):
        return as_matrix(H(x), "H(x)", N, m, n)
    return as_matrix(H, "H", N, m, n)


def update(
    state: GaussianState,
    z: np.ndarray,
    H: np.ndarray | Callable[[np.ndarray], np.ndarray],
    R: np.ndarray,
    *,
    mask: np.ndarray | None = None,
    h: MeasurementFunction | None = None,
    residual_z: Residual | None = None,
    backend: str | None = None,
) -> tuple[GaussianState, UpdateResult]:
    """Joseph-form Kalman update of every filter with its own measurement; extended with ``h`` and ``H(x)``.

    Parameters
    ----------
    state : GaussianState
        The prior, ``x`` (N, n) and ``P`` (N, n, n).
    z : ndarray, shape (N, m) (or (N,) when m = 1)
        One measurement per filter, in the units of ``H x``. Rows where ``mask`` is False are
        ignored and may hold NaN.
    H : ndarray, shape (m, n) or (N, m, n), or callable
        Measurement matrix, shared or per filter; or ``H(x)``, a function of the prior means
        ``x`` (N, n) returning the Jacobian of ``h`` there, (m, n) or (N, m, n) (an extended filter).
    R : ndarray, shape (m, m) or (N, m, m)
        Measurement noise covariance, shared or per filter.
    mask : ndarray, shape (N,), bool, optional
        **True where filter i receives** ``z[i]`` this step; False rows keep their prior
        unchanged. All True when None.
    h : callable, optional
        Measurement function ``h(x)``: (N, n) prior means to (N, m) predicted measurements,
        vectorised over the rows (default ``H x``). The innovation is ``residual_z(z, h(x))``.
    residual_z : callable, optional
        ``residual_z(a, b)`` of (N, m) measurements, ``a - b`` by default; e.g. with a bearing
        wrapped into [-pi, pi).
    backend : {"numpy", "numba"}, optional
        As in :func:`predict`.

    Returns
    -------
    state : GaussianState
        The posterior (the prior where ``mask`` is False).
    result : UpdateResult
        Innovation ``y``, its covariance ``S``, gain ``K``, squared Mahalanobis distance ``d2`` and
        log-likelihood per filter; ``y``, ``d2`` and ``log_likelihood`` are NaN where masked.

    Raises
    ------
    InputError
        Bad shapes, or a non-finite ``z`` in a row that is to be applied.
    NotPositiveDefiniteError
        ``S`` of some filter is not positive definite (the message names the filter).

    Examples
    --------
    Two scalar random walks; the second gets no measurement:

    >>> s = GaussianState(np.array([[0.0], [3.0]]), np.array([[[1.0]], [[1.0]]]))
    >>> post, res = update(s, np.array([1.0, np.nan]), np.eye(1), np.eye(1),
    ...                    mask=np.array([True, False]))
    >>> post.x.ravel(), post.P.ravel()
    (array([0.5, 3. ]), array([0.5, 1. ]))
    >>> res.d2, res.S.ravel()
    (array([0.5, nan]), array([2., 2.]))
    """
    N, n = state.x.shape
    z = as_measurements(z, N)
    m = z.shape[1]
    H = jacobian(H, state.x, N, m, n)
    R = as_matrix(R, "R", N, m, m)
    meas = as_mask(mask, N)
    check_measured_finite(z, meas)
    extended = h is not None or residual_z is not None
    if extended:
        z = innovation(state.x, z, H, meas, h, residual_z)
    out = update_arrays(state.x, state.P, z, H, R, None if mask is None else meas, extended, backend)
    result = UpdateResult(out["y"], out["S"], out["K"], out["d2"], out["log_likelihood"], meas)
    return GaussianState._of(out["x"], out["P"]), result
