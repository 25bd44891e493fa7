"""The motion of the partner position filters (:mod:`probdet.partner.track`): each mode's transition and
process noise over a time step, and the chain between the modes (standing, walking).

The state is ``x = [px, py, vx, vy, hx, hy, u]`` (:mod:`probdet.partner.track`). The matrices of a time step
are remembered (:func:`prediction`): a log's frames come at a few periods, so most predictions reuse them.
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from probdet.partner.model import SensorModel
from probdet.partner.track_params import TrackingParams

__all__ = ["N_STATE", "N_MODES", "motion_model", "mode_transition", "transition_of", "prediction"]

N_STATE = 7
N_MODES = 2  # standing, walking
_PX, _PY, _VX, _VY, _HX, _HY, _U = range(N_STATE)


def motion_model(dt_s: float, model: SensorModel) -> tuple[np.ndarray, np.ndarray]:
    """(M, 7, 7) transitions ``F`` and process noises ``Q`` of the modes over ``dt_s`` [s] >= 0.

    Exact discretisation. Per axis the velocity is an OU process with stationary spread ``s``
    (``stand_speed_sigma_m_s`` or ``walk_speed_sigma_m_s``) and rate ``beta = 1 /
    walk_speed_tau_s``, the position its integral: with ``a = exp(-beta dt)``,
    ``F_pv = (1 - a) / beta``, ``F_vv = a``, ``Q_vv = s^2 (1 - a^2)``,
    ``Q_pv = s^2 (1 - a)^2 / beta``, ``Q_pp = 2 s^2 / beta (dt - 2 (1 - a) / beta + (1 - a^2) / (2 beta))``.
    The sway decays by ``a_h = exp(-dt / sway_tau_s)`` and gains ``sway_sigma^2 (1 - a_h^2)``;
    the face-size term is constant.

    Examples
    --------
    >>> F, Q = motion_model(0.0, SensorModel())
    >>> bool(np.allclose(F, np.eye(7)) and np.allclose(Q, 0.0))
    True
    """
    return _motion(dt_s, model.evidence.tracking)


def _motion(dt_s: float, tp: TrackingParams) -> tuple[np.ndarray, np.ndarray]:
    """:func:`motion_model` of the tracking parameters ``tp``."""
    dt = max(float(dt_s), 0.0)
    beta = 1.0 / tp.walk_speed_tau_s
    a = math.exp(-beta * dt)
    ah = math.exp(-dt / tp.sway_tau_s)
    F = np.tile(np.eye(N_STATE), (N_MODES, 1, 1))
    Q = np.zeros((N_MODES, N_STATE, N_STATE))
    for m, sv in enumerate((tp.stand_speed_sigma_m_s, tp.walk_speed_sigma_m_s)):
        s2 = sv * sv
        qpp = 2.0 * s2 / beta * (dt - 2.0 * (1.0 - a) / beta + (1.0 - a * a) / (2.0 * beta))
        qpv = s2 * (1.0 - a) ** 2 / beta
        qvv = s2 * (1.0 - a * a)
        for p, v in ((_PX, _VX), (_PY, _VY)):
            F[m, p, v] = (1.0 - a) / beta
            F[m, v, v] = a
            Q[m, p, p], Q[m, p, v], Q[m, v, p], Q[m, v, v] = max(qpp, 0.0), qpv, qpv, qvv
        for h in (_HX, _HY):
            F[m, h, h] = ah
            Q[m, h, h] = tp.sway_sigma_m**2 * (1.0 - ah * ah)
    return F, Q


def mode_transition(dt_s: float, model: SensorModel) -> np.ndarray:
    """(2, 2) probability of going from mode i (row: standing, walking) to mode j over ``dt_s`` [s].

    The continuous-time two-state chain with rates ``start_walk_hz`` and ``stop_walk_hz``.

    Examples
    --------
    >>> T = mode_transition(1e9, SensorModel())   # the stationary split: 0.1 / (0.1 + 0.3)
    >>> [round(float(v), 6) for v in T[0]]
    [0.75, 0.25]
    """
    return transition_of(dt_s, model.evidence.tracking)


def transition_of(dt_s: float, tp: TrackingParams) -> np.ndarray:
    """:func:`mode_transition` of the tracking parameters ``tp``."""
    a, b = tp.start_walk_hz, tp.stop_walk_hz
    e = math.exp(-(a + b) * max(float(dt_s), 0.0))
    p_sw = a / (a + b) * (1.0 - e)
    p_ws = b / (a + b) * (1.0 - e)
    return np.array([[1.0 - p_sw, p_sw], [p_ws, 1.0 - p_ws]])


@lru_cache(maxsize=512)
def prediction(dt_s: float, tp: TrackingParams) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """:func:`_mode_motion` and :func:`mode_transition` over ``dt_s`` [s], read-only and remembered: a log's
    frames come at a few periods, so most predictions reuse the matrices of an earlier one."""
    F, Q = _mode_motion(dt_s, tp)
    T = transition_of(dt_s, tp)
    for a in (F, Q, T):
        a.setflags(write=False)
    return F, Q, T


def _mode_motion(dt_s: float, tp: TrackingParams) -> tuple[np.ndarray, np.ndarray]:
    """(M, 7, 7) ``F`` and ``Q`` of the IMM prediction: :func:`motion_model`, with the standing mode
    not inheriting a walking velocity from the mixing.

    The standing mode's mixed estimate has its velocity replaced by a fresh ``N(0,
    stand_speed_sigma^2)``: with ``Z`` the identity without the velocity entries and ``D`` their
    variance, that is ``x0 <- Z x0``, ``P0 <- Z P0 Z + D``, so its motion becomes ``F Z`` with process
    noise ``Q + F D F^T``.
    """
    F, Q = _motion(dt_s, tp)
    v = [_VX, _VY]
    Z = np.eye(N_STATE)
    Z[v, v] = 0.0
    D = np.zeros((N_STATE, N_STATE))
    D[v, v] = tp.stand_speed_sigma_m_s**2
    Q[0] = Q[0] + F[0] @ D @ F[0].T
    F[0] = F[0] @ Z
    return F, Q
