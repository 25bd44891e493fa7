"""The third per-point hypothesis: a static edge above the floor, beside the floor IMM (static, moving).

The detector reads every boundary point as a floor contact. An edge at height ``h`` (a table top, a
chair seat, the top of an object, a wall seen past a floor-coloured base) is seen along a ray that
meets the floor at ``k = H / (H - h)`` times its true horizontal distance, ``H`` the mirror focus'
height over the floor. Its true point ``q`` moves as a static one, ``q' = R q + d`` (eq. 12), so its
apparent floor point ``p = k q`` moves as ``p' = R p + k d = R p + d + m d``, ``m = k - 1 = h / (H - h)``:
linear in the state ``(X, Y, m)`` given the odometry step ``(R, d)``,

    F = [[R, d], [0, 1]],  B u = (d, 0),  H = [I 0],

a Kalman filter with the floor tracks' measurement noise. Its odometry noise is eq. 12's with the
translation columns of the Jacobian scaled by ``k`` (``[k I | R' p]``). The edge's ``m`` is constant;
an estimate below 0 (a point below the floor) is projected back onto ``m = 0`` with the covariance's
gain (estimate projection), so the hypothesis never explains a point that recedes more slowly than
the floor as a point below it.

The prior on ``m``: the edge's height is uniform on ``[0, a H)`` (``a`` = ``edge_max_height``, a
fraction of ``H``; higher edges put their floor points beyond the annulus), so ``u = h / H`` is uniform
on ``[0, a)`` and ``m = u / (1 - u)``; the filter starts from the Gaussian of the same mean and variance.

The hypotheses do not switch: an edge does not turn into a floor point on the same track (a contact
that jumps to another depth starts a new track). So the evidence is the exact ratio of the two
marginal likelihoods, floor (the IMM's, ``log sum_j cbar_j L_j``) against edge (this filter's), from a
prior ``edge_prior``; no state mixing between them is needed. The moving probability is the floor
hypothesis' probability times the IMM's moving probability: where the edge and the moving model
explain a point equally well (a person walking against the heading of a robot driving straight), it
is set by the priors, ``prior_moving (1 - edge_prior) / (prior_moving (1 - edge_prior) + edge_prior)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from probdet.filters import GaussianState, predict, update
from probdet.odometry import eq12_jacobians

__all__ = ["EdgeTracks", "empty_edges", "m_prior", "edge_transition", "edge_process_noise", "edge_step"]

M_WALK_VAR = 1e-6  # the edge's m is constant: a numerical floor on its process noise [1 per step]
_H = np.eye(2, 3)  # the tracker measures the apparent floor position of (X, Y, m)
_B = np.eye(3, 2)  # the odometry translation enters the position


@dataclass(frozen=True, slots=True)
class EdgeTracks:
    """The edge hypothesis of every slot of the track bank, C of them."""

    x: np.ndarray  # (C, 3) apparent floor position and m = h / (H - h) [m, m, 1]
    P: np.ndarray  # (C, 3, 3) its covariance
    log_odds: np.ndarray  # (C,) log of the odds that the slot's point is a static edge above the floor [1]
    ids: np.ndarray  # (C,) int64: the track id the row belongs to (-1: none); another id restarts it


def empty_edges(capacity: int) -> EdgeTracks:
    """Rows for ``capacity`` slots, none belonging to a track."""
    return EdgeTracks(
        np.zeros((capacity, 3)), np.tile(np.eye(3), (capacity, 1, 1)), np.zeros(capacity), np.full(capacity, -1)
    )


def m_prior(max_height: float) -> tuple[float, float]:
    """Mean and variance [1, 1] of ``m = u / (1 - u)`` for ``u = h / H`` uniform on ``[0, max_height)``.

    ``E[m] = (-ln(1 - a) - a) / a`` and ``E[m^2] = (a / (1 - a) + 2 ln(1 - a) + a) / a``.

    Examples
    --------
    >>> [round(v, 3) for v in m_prior(0.8)]
    [1.012, 0.953]
    """
    a = float(max_height)
    if not 0.0 < a < 1.0:
        raise ValueError(f"max_height={a} must be in (0, 1)")
    log1 = np.log1p(-a)
    mean = (-log1 - a) / a
    second = (a / (1.0 - a) + 2.0 * log1 + a) / a
    return float(mean), float(second - mean * mean)


def edge_transition(motion: np.ndarray, mount: np.ndarray) -> np.ndarray:
    """F (3, 3) of the edge model for the odometry step ``motion`` (3,) (dX, dY, dTheta), the mirror axis at
    ``mount`` (2,) [m] in the robot frame: ``p' = R p + d + m a``, ``m' = m``, with the control input
    (dX, dY) through ``B = [I; 0]`` and ``a = d + (R - I) mount`` the mirror axis' own displacement
    (``p - mount`` is ``k`` times the true point's offset from the axis)."""
    Fp, _ = eq12_jacobians(np.zeros((0, 2)), motion)
    F = np.eye(3)
    F[:2, :2] = Fp
    F[:2, 2] = np.asarray(motion[:2], dtype=float) + (Fp - np.eye(2)) @ np.asarray(mount, dtype=float)
    return F


def edge_process_noise(
    points: np.ndarray, m: np.ndarray, Q_static: np.ndarray, motion: np.ndarray, S_odo: np.ndarray, mount: np.ndarray
) -> np.ndarray:
    """Process noise (N, 3, 3) of the edge model at apparent points ``points`` (N, 2) [m] with ``m`` (N,).

    ``Q_static`` (N, 2, 2) [m^2] is the floor static model's position noise at those points (its
    odometry part ``G S G^T`` with eq. 12's Jacobian ``G = [I | R' p]``); the edge's Jacobian scales the
    translation columns by ``k = 1 + m`` and adds ``m R' mount`` to the rotation column, so
    ``G_e S G_e^T - G S G^T`` is added (the sum is the static noise's tracker part plus ``G_e S G_e^T``,
    positive semi-definite). ``S_odo`` (3, 3) is the odometry step's covariance, ``mount`` (2,) [m] the
    mirror axis in the robot frame.
    """
    _, G = eq12_jacobians(np.vstack([points, np.reshape(mount, (1, 2))]), motion)
    gx, gy = G[:-1, 0, 2], G[:-1, 1, 2]  # eq. 12's rotation column R' p
    ax, ay = G[-1, 0, 2], G[-1, 1, 2]  # R' mount: G_e's rotation column is g + m a
    m = np.maximum(m, 0.0)
    k = 1.0 + m
    wx, wy = gx + k * ax, gy + k * ay
    sx, sy, s_th = S_odo[0, 2], S_odo[1, 2], S_odo[2, 2]
    # G_e S G_e^T - G S G^T, G = [I | g], G_e = [k I | g + m a], S = [[St, s], [s^T, s_th]]:
    # m (m + 2) St + m (s w^T + w s^T) + s_th m (a g^T + g a^T + m a a^T), w = g + k a
    mm = m * (m + 2.0)
    Q = np.zeros((points.shape[0], 3, 3))
    Q[:, :2, :2] = Q_static
    Q[:, 0, 0] += mm * S_odo[0, 0] + m * (2.0 * sx * wx + s_th * (2.0 * ax * gx + m * ax * ax))
    Q[:, 1, 1] += mm * S_odo[1, 1] + m * (2.0 * sy * wy + s_th * (2.0 * ay * gy + m * ay * ay))
    xy = mm * S_odo[0, 1] + m * (sx * wy + wx * sy + s_th * (ax * gy + gx * ay + m * ax * ay))
    Q[:, 0, 1] += xy
    Q[:, 1, 0] += xy
    Q[:, 2, 2] = M_WALK_VAR
    return Q


def _project_nonnegative(x: np.ndarray, P: np.ndarray) -> np.ndarray:
    """The means ``x`` (N, 3) with ``m < 0`` moved onto ``m = 0`` along ``P e / (e^T P e)`` (estimate projection)."""
    neg = x[:, 2] < 0.0
    if not neg.any():
        return x
    out = x.copy()
    gain = P[neg, :, 2] / P[neg, 2, 2][:, None]
    out[neg] -= gain * x[neg, 2][:, None]
    out[neg, 2] = 0.0
    return out


def edge_step(
    edges: EdgeTracks,
    live: np.ndarray,
    ids: np.ndarray,
    start_x: np.ndarray,
    start_P: np.ndarray,
    log_floor: np.ndarray,
    *,
    motion: np.ndarray,
    mount: np.ndarray,
    Q_static: np.ndarray,
    S_odo: np.ndarray,
    z: np.ndarray,
    R: np.ndarray,
    ok: np.ndarray,
    prior: tuple[float, float],
    edge_prior: float,
    min_probability: float,
) -> tuple[EdgeTracks, np.ndarray]:
    """One frame of the edge hypothesis of the live slots; the new rows and their edge probabilities.

    Parameters
    ----------
    edges : EdgeTracks
        All C slots' edge rows at the start of the frame.
    live : ndarray, shape (L,)
        The slots alive at the start of the frame; ``ids`` (L,) their track ids. A slot whose row
        belongs to another id (a track born since) starts from ``start_x`` (L, 2) [m] and
        ``start_P`` (L, 2, 2) [m^2] (the floor static model's estimate it was born with), ``m`` at its
        ``prior`` (mean, variance) and the probability ``edge_prior``.
    log_floor : ndarray, shape (L,)
        The measurement's log-likelihood under the floor IMM [nats] (NaN where not measured).
    motion, S_odo : ndarray, shapes (3,), (3, 3)
        The odometry step and its covariance.
    mount : ndarray, shape (2,)
        The mirror axis in the robot frame [m].
    Q_static : ndarray, shape (L, 2, 2)
        The floor static model's position process noise [m^2].
    z, R, ok : ndarray, shapes (L, 2), (L, 2, 2), (L,)
        The floor measurements [m], their covariances [m^2], where measured.
    min_probability : float
        Floor on either hypothesis' probability, so that evidence can always turn.

    Returns
    -------
    edges : EdgeTracks
        The C rows after the frame (rows of other slots unchanged).
    p_edge : ndarray, shape (L,)
        The live slots' posterior edge probabilities [1].
    """
    x0 = edges.x[live]
    P0 = edges.P[live]
    odds = edges.log_odds[live]
    fresh = edges.ids[live] != ids
    if fresh.any():
        x0[fresh, :2] = start_x[fresh]
        x0[fresh, 2] = prior[0]
        P0[fresh] = 0.0
        P0[fresh, :2, :2] = start_P[fresh]
        P0[fresh, 2, 2] = prior[1]
        odds[fresh] = np.log(edge_prior) - np.log1p(-edge_prior)
    F = edge_transition(motion, mount)
    Q = edge_process_noise(x0[:, :2], x0[:, 2], Q_static, motion, S_odo, mount)
    prior_state = predict(GaussianState(x0, P0), F, Q, _B, np.asarray(motion[:2], dtype=float))
    post, res = update(prior_state, np.where(ok[:, None], z, 0.0), _H, R, mask=ok)
    x1 = _project_nonnegative(post.x, post.P)
    # the two hypotheses' posterior odds: the prior odds times the likelihood ratio of each frame
    bound = np.log(1.0 - min_probability) - np.log(min_probability) if min_probability > 0 else 700.0
    odds = np.clip(odds + np.where(ok, res.log_likelihood - log_floor, 0.0), -bound, bound)
    p1 = 1.0 / (1.0 + np.exp(-odds))
    x = edges.x.copy()
    P = edges.P.copy()
    log_odds = edges.log_odds.copy()
    own = edges.ids.copy()
    x[live], P[live], log_odds[live], own[live] = x1, post.P, odds, ids
    return EdgeTracks(x, P, log_odds, own), p1
