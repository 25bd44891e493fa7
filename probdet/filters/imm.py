"""A batched Interacting Multiple Model (IMM) estimator as pure functions over a state value.

Each of ``N`` tracks runs ``M`` linear Kalman filters (the models: same state dimension ``n``,
their own ``F`` and ``Q``) and carries the probability of each model, ``mu`` of shape ``(N, M)``.
One cycle (Bar-Shalom, Li and Kirubarajan 2001, Sec. 11.6.6; filterpy's ``IMMEstimator``):

1. mixing: ``cbar = mu @ T`` and ``omega[i, j] = T[i, j] mu[i] / cbar[j]`` with the Markov
   transition matrix ``T[i, j] = P(model j at k | model i at k-1)`` (filterpy's ``M``); each model
   starts from the ``omega``-weighted mixture of all models' estimates (:func:`imm_predict`);
2. model-conditioned prediction with that model's ``F``, ``Q``; ``mu`` becomes ``cbar``;
3. model-conditioned Joseph-form update and ``mu_j <- cbar_j L_j / sum(cbar L)`` computed in the
   log domain (:func:`imm_update`);
4. combination into one Gaussian per track (:func:`combine`).

Shapes of matrices: in :func:`imm_predict` ``F``, ``Q`` (and ``B``) are shared ``(n, n)``, per
model ``(M, n, n)``, or fully general ``(N or 1, M or 1, n, n)``; in :func:`imm_update` ``H``, ``R``
are shared ``(m, n)``, per track ``(N, m, n)`` (same for every model) or ``(N or 1, M or 1, m, n)``.
"""

from __future__ import annotations

from typing import Literal

import numpy as np

from probdet.errors import InputError
from probdet.filters._dispatch import predict_arrays, resolve, update_arrays
from probdet.filters._reference import symmetrise
from probdet.filters.imm_state import IMMState, IMMUpdateResult
from probdet.filters.kalman import (
    GaussianState,
    MeasurementFunction,
    Residual,
    as_mask,
    as_measurements,
    check_measured_finite,
    innovation,
)

__all__ = ["IMMState", "IMMUpdateResult", "mixing_probabilities", "imm_predict", "imm_update", "imm_step", "combine"]


def _model_matrix(
    A: np.ndarray | None, name: str, N: int, M: int, rows: int, cols: int | None, three: Literal["model", "track"]
) -> np.ndarray:
    """``A`` as an array broadcasting against (N, M, rows, cols); ``cols=None`` accepts any."""
    A = np.asarray(A, dtype=float)
    tail_ok = A.ndim >= 2 and A.shape[-2] == rows and (cols is None or A.shape[-1] == cols)
    c = "k" if cols is None else cols
    if tail_ok and A.ndim == 2:
        return A
    if tail_ok and A.ndim == 3 and A.shape[0] == (M if three == "model" else N):
        return A if three == "model" else A[:, None]
    if tail_ok and A.ndim == 4 and A.shape[0] in (1, N) and A.shape[1] in (1, M):
        return A
    lead = "(M" if three == "model" else "(N"
    raise InputError(
        f"{name} must have shape ({rows}, {c}), {lead}, {rows}, {c}) or "
        f"(N|1, M|1, {rows}, {c}) with N={N}, M={M}, got {A.shape}"
    )


def _transition(T: np.ndarray, N: int, M: int) -> np.ndarray:
    T = np.asarray(T, dtype=float)
    if T.shape not in ((M, M), (N, M, M)):
        raise InputError(f"transition must have shape ({M}, {M}) or (N, {M}, {M}) with N={N}, got {T.shape}")
    if not (T.min() >= 0.0 and np.abs(T.sum(-1) - 1.0).max() <= 1e-9):
        raise InputError(
            "transition must be non-negative with rows summing to 1 (T[i, j] = P(model j next | model i now))"
        )
    return T


def _control(B: np.ndarray | None, u: np.ndarray | None, N: int, M: int, n: int) -> np.ndarray | None:
    """``B u`` broadcasting against (N, M, n), or None without a control input; B alone is refused."""
    if u is None:
        return None
    if B is None:
        raise InputError("u was given without B; pass the control matrix B of shape (n, k)")
    B = _model_matrix(B, "B", N, M, n, None, "model")
    u = np.asarray(u, dtype=float)
    if u.shape not in ((B.shape[-1],), (N, B.shape[-1])):
        raise InputError(f"u must have shape ({B.shape[-1]},) or (N, {B.shape[-1]}) with N={N}, got {u.shape}")
    u4 = u[None, None, :, None] if u.ndim == 1 else u[:, None, :, None]
    return (B @ u4)[..., 0]


def _measurement_inputs(
    z: np.ndarray, H: np.ndarray, R: np.ndarray, mask: np.ndarray | None, N: int, M: int, n: int
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """``z`` (N, m), ``H`` and ``R`` broadcasting against (N, M, ...) and the (N,) mask, checked: the
    measured rows of ``z`` must be finite."""
    z = as_measurements(z, N)
    m = z.shape[1]
    H = _model_matrix(H, "H", N, M, m, n, "track")
    R = _model_matrix(R, "R", N, M, m, m, "track")
    meas = as_mask(mask, N)
    check_measured_finite(z, meas)
    return z, H, R, meas


def mixing_probabilities(mu: np.ndarray, transition: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Predicted model probabilities ``cbar`` (N, M) and mixing weights ``omega`` (N, M, M).

    ``cbar[j] = sum_i T[i, j] mu[i]`` and ``omega[i, j] = T[i, j] mu[i] / cbar[j]`` (columns of
    ``omega`` sum to 1); where ``cbar[j] = 0`` model j keeps its own estimate (``omega[:, j] = e_j``).

    Examples
    --------
    >>> cbar, omega = mixing_probabilities(np.array([[0.9, 0.1]]), np.array([[0.95, 0.05], [0.1, 0.9]]))
    >>> cbar.round(3), omega[0].sum(axis=0)
    (array([[0.865, 0.135]]), array([1., 1.]))
    """
    mu = np.asarray(mu, dtype=float)
    N, M = mu.shape
    T = _transition(transition, N, M)
    cbar = (mu[:, None, :] @ T)[:, 0, :]
    num = T * mu[:, :, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        omega = num / cbar[:, None, :]
    zero = ~(cbar > 0)
    if zero.any():
        omega = np.where(zero[:, None, :], np.eye(M), omega)
    return cbar, omega


def imm_predict(
    state: IMMState,
    F: np.ndarray,
    Q: np.ndarray,
    transition: np.ndarray,
    B: np.ndarray | None = None,
    u: np.ndarray | None = None,
    *,
    mask: np.ndarray | None = None,
    backend: str | None = None,
) -> IMMState:
    """IMM mixing and model-conditioned prediction of every track.

    Parameters
    ----------
    state : IMMState
        Posterior of the last step (``mu`` the posterior model probabilities).
    F, Q : ndarray
        Transition and process noise per model: ``(n, n)`` shared, ``(M, n, n)`` per model, or
        ``(N|1, M|1, n, n)``.
    transition : ndarray, shape (M, M) or (N, M, M)
        Markov model-transition matrix, rows summing to 1 (filterpy's ``M``).
    B : ndarray, optional
        Control matrix ``(n, k)``, ``(M, n, k)`` or ``(N|1, M|1, n, k)``; only with ``u``.
    u : ndarray, shape (k,) or (N, k), optional
        Control input, the same for every model.
    mask : ndarray, shape (N,), bool, optional
        Tracks to predict (others keep their state; free slots of a TrackBank).
    backend : {"numpy", "numba"}, optional
        The prediction kernel, as in :func:`probdet.filters.predict` (None: the fastest available).

    Returns
    -------
    IMMState
        Model-conditioned priors; ``mu`` holds the predicted model probabilities ``cbar``.

    Examples
    --------
    A static and a drifting model of a 1-D position:

    >>> s = IMMState.broadcast(np.zeros(1), np.eye(1), np.array([0.5, 0.5]), N=2)
    >>> T = np.array([[0.9, 0.1], [0.1, 0.9]])
    >>> Q = np.array([[[0.0]], [[1.0]]])
    >>> p = imm_predict(s, np.eye(1), Q, T)
    >>> p.P[0, :, 0, 0], p.mu[0]
    (array([1., 2.]), array([0.5, 0.5]))
    """
    N, M, n = state.N, state.M, state.n
    F = _model_matrix(F, "F", N, M, n, n, "model")
    Q = _model_matrix(Q, "Q", N, M, n, n, "model")
    Bu = _control(B, u, N, M, n)
    T = np.asarray(transition, dtype=float)
    if T.shape == (M, M) and np.array_equal(T, np.eye(M)):
        # no switching: cbar = mu and omega = I, so mixing leaves every model's estimate as it is
        cbar = np.array(state.mu, dtype=float)
        x, P = predict_arrays(state.x, state.P, F, Q, Bu, backend)
    else:
        cbar, omega = mixing_probabilities(state.mu, transition)
        omega_t = np.ascontiguousarray(np.swapaxes(omega, 1, 2))  # (N, M_to, M_from)
        x0 = np.matmul(omega_t, state.x)  # x0_j = sum_i omega_ij x_i
        dx = state.x[:, None, :, :] - x0[:, :, None, :]  # (N, M_to, M_from, n)
        wdx = np.ascontiguousarray(np.swapaxes(omega_t[..., None] * dx, -1, -2))  # (N, M_to, n, M_from)
        P0 = np.matmul(omega_t, state.P.reshape(N, M, n * n)).reshape(N, M, n, n) + np.matmul(wdx, dx)
        x, P = predict_arrays(x0, symmetrise(P0), F, Q, Bu, backend)  # every array is already (N, M, ...)
    if mask is not None:
        keep = ~as_mask(mask, N)
        x = np.where(keep[:, None, None], state.x, x)
        P = np.where(keep[:, None, None, None], state.P, P)
        cbar = np.where(keep[:, None], state.mu, cbar)
    return IMMState(x, P, cbar)


def imm_update(
    state: IMMState,
    z: np.ndarray,
    H: np.ndarray | MeasurementFunction,
    R: np.ndarray,
    *,
    mask: np.ndarray | None = None,
    h: MeasurementFunction | None = None,
    residual_z: Residual | None = None,
    backend: str | None = None,
) -> tuple[IMMState, IMMUpdateResult]:
    """Model-conditioned Joseph-form updates and the model-probability update of every track.

    Parameters
    ----------
    state : IMMState
        Priors from :func:`imm_predict` (``mu`` the predicted model probabilities).
    z : ndarray, shape (N, m) (or (N,) when m = 1)
        One measurement per track; rows where ``mask`` is False are ignored and may hold NaN.
    H, R : ndarray
        Measurement matrix and noise: ``(m, n)`` / ``(m, m)`` shared, ``(N, m, n)`` / ``(N, m, m)``
        per track, or ``(N|1, M|1, m, n)`` / ``(N|1, M|1, m, m)`` per model. ``H`` may be a function
        ``H(x)`` of the (N M, n) model-conditioned means (track-major) returning the Jacobian,
        ``(m, n)`` or ``(N M, m, n)`` (an extended filter).
    mask : ndarray, shape (N,), bool, optional
        **True where track i receives** ``z[i]``; False rows keep their priors and their
        predicted ``mu``. All True when None.
    h, residual_z : callable, optional
        Measurement function ``h(x)`` of the (N M, n) means returning (N M, m), and the residual
        ``residual_z(a, b)`` of (N M, m) measurements, as in :func:`probdet.filters.update`.
    backend : {"numpy", "numba"}, optional
        The update kernel (None: the fastest available).

    Returns
    -------
    state : IMMState
        Posterior estimates per model and posterior model probabilities.
    result : IMMUpdateResult
        Per-model innovations, covariances, gains, distances and log-likelihoods.
    """
    N, M, n = state.N, state.M, state.n
    xf = state.x.reshape(N * M, n)
    if callable(H):
        H = np.asarray(H(xf), dtype=float)
        if H.ndim == 3 and H.shape[0] != N * M:
            raise InputError(f"H(x) must return a (m, n) or (N M, m, n) = ({N * M}, m, n) Jacobian, got {H.shape}")
        H = H.reshape((N, M) + H.shape[1:]) if H.ndim == 3 else H
    z, H, R, meas = _measurement_inputs(z, H, R, mask, N, M, n)
    extended = h is not None or residual_z is not None
    if extended:
        m = z.shape[1]
        Hf = np.broadcast_to(H, (N, M) + H.shape[-2:]).reshape(N * M, m, n)
        zf = np.repeat(z, M, axis=0)
        z = innovation(xf, zf, Hf, np.repeat(meas, M), h, residual_z).reshape(N, M, m)
    else:
        z = z[:, None, :]
    out = update_arrays(state.x, state.P, z, H, R, None if mask is None else meas[:, None], extended, backend)
    ll = out["log_likelihood"]
    with np.errstate(divide="ignore"):  # a model of probability 0 stays at 0
        log_joint = np.log(state.mu) + (ll if mask is None else np.where(meas[:, None], ll, 0.0))
    top = log_joint.max(axis=1, keepdims=True)  # log-sum-exp, stable
    w = np.exp(log_joint - top)
    total = w.sum(axis=1, keepdims=True)
    mu = w / total
    log_total = top[:, 0] + np.log(total[:, 0])
    if mask is not None:
        mu = np.where(meas[:, None], mu, state.mu)
    result = IMMUpdateResult(out["y"], out["S"], out["K"], out["d2"], ll, np.where(meas, log_total, np.nan), meas)
    return IMMState(out["x"], out["P"], mu), result


def imm_step(
    state: IMMState,
    F: np.ndarray,
    Q: np.ndarray,
    transition: np.ndarray,
    z: np.ndarray,
    H: np.ndarray | MeasurementFunction,
    R: np.ndarray,
    *,
    B: np.ndarray | None = None,
    u: np.ndarray | None = None,
    mask: np.ndarray | None = None,
    h: MeasurementFunction | None = None,
    residual_z: Residual | None = None,
    backend: str | None = None,
) -> tuple[IMMState, IMMUpdateResult]:
    """One whole IMM cycle: :func:`imm_predict` then :func:`imm_update`, with their arguments.

    ``mask`` (N,) here marks the tracks that get a measurement; every track is predicted. This is
    the dispatch point of the IMM cycle: its numpy form *is* ``imm_update(imm_predict(...))``;
    its compiled twin (backend ``"numba"``, the default when Numba is installed) is one compiled
    call over the tracks (mixing, the model-conditioned prediction and Joseph-form update, the
    model probabilities), for batches of a few hundred tracks, where the two calls' per-call
    overhead is most of the cost; the results equal the two calls' (tests hold them to 1e-9). An
    extended update (``h``, ``residual_z`` or a callable ``H``) and a per-track transition matrix
    take the two calls.

    Parameters
    ----------
    state : IMMState
        Posterior of the last step: ``x`` (N, M, n), ``P`` (N, M, n, n), ``mu`` (N, M).
    F, Q : ndarray
        Per model, as in :func:`imm_predict`: ``(n, n)``, ``(M, n, n)`` or ``(N|1, M|1, n, n)``.
    transition : ndarray, shape (M, M) or (N, M, M)
        Markov model-transition matrix, rows summing to 1.
    z : ndarray, shape (N, m)
        One measurement per track (rows where ``mask`` is False are ignored).
    H, R : ndarray
        As in :func:`imm_update`: ``(m, n)`` / ``(m, m)``, per track ``(N, m, n)`` / ``(N, m, m)``, or
        ``(N|1, M|1, ...)``.
    B, u : ndarray, optional
        Control matrix and input, as in :func:`imm_predict`.
    mask : ndarray, shape (N,), bool, optional
        True where track i receives ``z[i]``.
    h, residual_z : callable, optional
        As in :func:`imm_update`.
    backend : {"numpy", "numba"}, optional
        The numpy composition or the compiled cycle (None: the fastest available).

    Returns
    -------
    state : IMMState
        Posterior estimates per model and posterior model probabilities, shapes as ``state``.
    result : IMMUpdateResult
        As :func:`imm_update`'s.

    Examples
    --------
    >>> s = IMMState.broadcast(np.zeros(1), np.eye(1), np.array([0.5, 0.5]), N=3)
    >>> T = np.array([[0.9, 0.1], [0.1, 0.9]])
    >>> Q = np.array([[[0.0]], [[1.0]]])
    >>> post, res = imm_step(s, np.eye(1), Q, T, np.full((3, 1), 2.0), np.eye(1), np.eye(1))
    >>> bool(np.all(post.mu[:, 1] > 0.5)), res.d2.shape
    (True, (3, 2))
    """
    N, M, n = state.N, state.M, state.n
    T = _transition(transition, N, M)
    hooks = {"h": h, "residual_z": residual_z}
    if resolve(backend) == "numpy" or T.ndim == 3 or callable(H) or h is not None or residual_z is not None:
        prior = imm_predict(state, F, Q, T, B, u, backend=backend)
        return imm_update(prior, z, H, R, mask=mask, backend=backend, **hooks)
    from probdet.filters import _compiled

    F = _model_matrix(F, "F", N, M, n, n, "model")
    Q = _model_matrix(Q, "Q", N, M, n, n, "model")
    Bu = _control(B, u, N, M, n)
    z, H, R, meas = _measurement_inputs(z, H, R, mask, N, M, n)
    out = _compiled.imm_cycle(state.x, state.P, state.mu, T, F, Q, Bu, z, H, R, meas)
    if out is None:  # some S is not positive definite: the reference names the filter and raises
        return imm_update(imm_predict(state, F, Q, T, B, u, backend="numpy"), z, H, R, mask=mask, backend="numpy")
    result = IMMUpdateResult(
        out["y"], out["S"], out["K"], out["d2"], out["log_likelihood"], out["log_likelihood_mixture"], meas
    )
    return IMMState(out["x"], out["P"], out["mu"]), result


def combine(state: IMMState) -> GaussianState:
    """One Gaussian per track: the ``mu``-weighted mixture of the model-conditioned estimates.

    ``x = sum_j mu_j x_j`` and ``P = sum_j mu_j (P_j + (x_j - x)(x_j - x)^T)``, shapes (N, n),
    (N, n, n). After :func:`imm_predict` this weights by the predicted ``cbar`` (filterpy's
    ``IMMEstimator.predict`` combines with the previous posterior ``mu`` instead).

    Examples
    --------
    >>> s = IMMState(np.array([[[0.0], [2.0]]]), np.ones((1, 2, 1, 1)), np.array([[0.5, 0.5]]))
    >>> c = combine(s)
    >>> c.x, c.P
    (array([[1.]]), array([[[2.]]]))
    """
    N, M, n = state.N, state.M, state.n
    mu = state.mu[:, None, :]  # (N, 1, M)
    x = np.matmul(mu, state.x)[:, 0]  # sum_j mu_j x_j
    dx = state.x - x[:, None, :]  # (N, M, n)
    wdx = np.ascontiguousarray(np.swapaxes(state.mu[..., None] * dx, 1, 2))  # (N, n, M)
    P = np.matmul(mu, state.P.reshape(N, M, n * n)).reshape(N, n, n) + np.matmul(wdx, dx)
    return GaussianState(x, symmetrise(P))
