"""Per-person position filters for the evidence grid's partner location (docs/partner.md).

The grid says *which* person is the partner; these filters say *where* that person stands.
Every located face starts or feeds one track: an interacting-multiple-model (IMM) extended
Kalman filter with two modes, the person standing or walking, on the state

``x = [px, py, vx, vy, hx, hy, u]`` (shape (7,), robot frame, metres, seconds):

- ``(px, py)`` the person's feet on the floor [m] and ``(vx, vy)`` their velocity [m/s], an
  integrated Ornstein-Uhlenbeck motion whose spread depends on the mode (a standing person
  shifts weight, a walking one walks);
- ``(hx, hy)`` the head's sway around the feet [m], an Ornstein-Uhlenbeck process: faces are
  located at the head, cells and people at the feet;
- ``u`` the log of the person's face-size factor (faces differ in size, so a face's range is
  biased by a factor of the person's own, ``range_rel_sigma``), constant for a person.

A face report measures the head's bearing (``bearing_sigma``) and its range times ``exp(u)``
(the random range error ``range_sigma(r)``). Reports are assigned to the most likely track
inside a chi-square gate, or start a new track. A touch says the toucher's feet are within
the touch sensors' reach (``range_m`` of the tactile function): the most likely toucher's
track is conditioned on that inequality (a moment-matched truncated-Gaussian update of its
feet range), which also tells the filter about the person's face size. Tracks whose position
becomes too uncertain are dropped.

All tracks share one time; arrays run over tracks and modes at once. The IMM itself (mixing,
prediction, the extended Kalman update with the face model as measurement hook, the mode
probabilities) is :mod:`probdet.filters`'s; this module supplies the motion and face models and
the association of reports to tracks.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.special import ndtr

from probdet.filters import IMMState, imm_predict, imm_update
from probdet.partner.association import bearing_pairs, match
from probdet.partner.model import SensorModel

__all__ = [
    "Tracks",
    "empty_tracks",
    "motion_model",
    "mode_transition",
    "predict",
    "update_faces",
    "update_face",
    "toucher_weights",
    "constrain_reaches",
    "constrain_reach",
    "prune",
]

N_STATE = 7
N_MODES = 2  # standing, walking
_PX, _PY, _VX, _VY, _HX, _HY, _U = range(N_STATE)


@dataclass(frozen=True, slots=True)
class Tracks:
    """The people's position filters at time ``t_s`` (N tracks, M = 2 modes: standing, walking).

    Attributes
    ----------
    t_s : float
    x : ndarray, shape (N, M, 7)
        Mode-conditioned states ``[px, py, vx, vy, hx, hy, u]`` (m, m/s, m, 1).
    P : ndarray, shape (N, M, 7, 7)
        Mode-conditioned covariances.
    mu : ndarray, shape (N, M)
        Mode probabilities (rows sum to 1).
    last_s : ndarray, shape (N,) [s]
        When each track last took a face report.
    n : ndarray, shape (N,)
        Face reports each track has taken.
    """

    t_s: float
    x: np.ndarray
    P: np.ndarray
    mu: np.ndarray
    last_s: np.ndarray
    n: np.ndarray

    def __len__(self) -> int:
        return int(self.x.shape[0])

    def mean(self) -> tuple[np.ndarray, np.ndarray]:
        """(N, 7) combined state means and (N, 7, 7) covariances (the mode mixture's moments)."""
        xm = np.einsum("nm,nmi->ni", self.mu, self.x)
        d = self.x - xm[:, None, :]
        Pm = np.einsum("nm,nmij->nij", self.mu, self.P + d[..., :, None] * d[..., None, :])
        return xm, Pm

    def feet(self) -> tuple[np.ndarray, np.ndarray]:
        """(N,) bearing [rad] and range [m] of each track's feet, in its more probable mode."""
        xm = self.x[np.arange(len(self)), np.argmax(self.mu, axis=1)] if len(self) else np.zeros((0, N_STATE))
        return np.arctan2(xm[:, _PY], xm[:, _PX]), np.hypot(xm[:, _PX], xm[:, _PY])

    def position_sigma_m(self) -> np.ndarray:
        """(N,) square root of the larger eigenvalue of each track's feet-position covariance [m]."""
        if len(self) == 0:
            return np.zeros(0)
        _, Pm = self.mean()
        return np.sqrt(np.maximum(np.linalg.eigvalsh(Pm[:, :2, :2])[:, -1], 0.0))

    def _with(self, **kw: object) -> Tracks:
        d = {k: getattr(self, k) for k in ("t_s", "x", "P", "mu", "last_s", "n")}
        d.update(kw)
        return Tracks(**d)


def empty_tracks(t_s: float = 0.0) -> Tracks:
    """No tracks at ``t_s`` [s]."""
    return Tracks(
        t_s=float(t_s),
        x=np.zeros((0, N_MODES, N_STATE)),
        P=np.zeros((0, N_MODES, N_STATE, N_STATE)),
        mu=np.zeros((0, N_MODES)),
        last_s=np.zeros(0),
        n=np.zeros(0, dtype=int),
    )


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
    tp = model.evidence.tracking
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
    tp = model.evidence.tracking
    a, b = tp.start_walk_hz, tp.stop_walk_hz
    e = math.exp(-(a + b) * max(float(dt_s), 0.0))
    p_sw = a / (a + b) * (1.0 - e)
    p_ws = b / (a + b) * (1.0 - e)
    return np.array([[1.0 - p_sw, p_sw], [p_ws, 1.0 - p_ws]])


def predict(tracks: Tracks, t_s: float, model: SensorModel) -> Tracks:
    """Every track moved to ``t_s`` [s] (no change when ``t_s <= tracks.t_s``): IMM mixing, then
    each mode's motion."""
    dt = float(t_s) - tracks.t_s
    if dt <= 0:
        return tracks
    if len(tracks) == 0:
        return tracks._with(t_s=float(t_s))
    F, Q = _mode_motion(dt, model)
    s = imm_predict(IMMState(tracks.x, tracks.P, tracks.mu), F, Q, mode_transition(dt, model))
    return tracks._with(t_s=float(t_s), x=s.x, P=s.P, mu=s.mu)


def _mode_motion(dt_s: float, model: SensorModel) -> tuple[np.ndarray, np.ndarray]:
    """(M, 7, 7) ``F`` and ``Q`` of the IMM prediction: :func:`motion_model`, with the standing mode
    not inheriting a walking velocity from the mixing.

    The standing mode's mixed estimate has its velocity replaced by a fresh ``N(0,
    stand_speed_sigma^2)``: with ``Z`` the identity without the velocity entries and ``D`` their
    variance, that is ``x0 <- Z x0``, ``P0 <- Z P0 Z + D``, so its motion becomes ``F Z`` with process
    noise ``Q + F D F^T``.
    """
    F, Q = motion_model(dt_s, model)
    v = [_VX, _VY]
    Z = np.eye(N_STATE)
    Z[v, v] = 0.0
    D = np.zeros((N_STATE, N_STATE))
    D[v, v] = model.evidence.tracking.stand_speed_sigma_m_s**2
    Q[0] = Q[0] + F[0] @ D @ F[0].T
    F[0] = F[0] @ Z
    return F, Q


def _face_model(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Predicted face report ``(N, 2)`` = (bearing [rad], range [m]) and its Jacobian ``(N, 2, 7)``."""
    X, Y = x[:, _PX] + x[:, _HX], x[:, _PY] + x[:, _HY]
    r2 = np.maximum(X * X + Y * Y, 1e-6)
    r = np.sqrt(r2)
    g = np.exp(x[:, _U])
    z = np.stack([np.arctan2(Y, X), g * r], axis=1)
    H = np.zeros((x.shape[0], 2, N_STATE))
    for c in (_PX, _HX):
        H[:, 0, c] = -Y / r2
        H[:, 1, c] = g * X / r
    for c in (_PY, _HY):
        H[:, 0, c] = X / r2
        H[:, 1, c] = g * Y / r
    H[:, 1, _U] = g * r
    return z, H


def _face_h(x: np.ndarray) -> np.ndarray:
    """The face report (bearing [rad], range [m]) predicted from states ``x`` (K, 7): ``h(x)``, (K, 2)."""
    return _face_model(x)[0]


def _face_jacobian(x: np.ndarray) -> np.ndarray:
    """``dh/dx`` of :func:`_face_h` at ``x`` (K, 7): (K, 2, 7)."""
    return _face_model(x)[1]


def _face_residual(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``a - b`` of face reports (K, 2), the bearing wrapped into [-pi, pi)."""
    d = a - b
    d[:, 0] = np.remainder(d[:, 0] + math.pi, 2 * math.pi) - math.pi
    return d


def update_faces(
    tracks: Tracks, bearing_rad: np.ndarray, range_m: np.ndarray, model: SensorModel
) -> tuple[Tracks, np.ndarray]:
    """Tracks after the face reports of one frame, at the heads' bearings [rad] and ranges [m], shape (M,)
    (call :func:`predict` to the frame's time first).

    A person shows one face per frame, so each track takes at most one of the frame's reports.
    A track is gated for a report when some mode's Mahalanobis distance is within ``gate_chi2``
    (two degrees of freedom); each report prefers its gated track of highest likelihood (the
    mode mixture's), and gated pairs are matched greedily, most likely first
    (:func:`~probdet.partner.association.match`). A report left without a track starts one, in
    report order, whose feet are at the report's position with a broad prior (``new_sigma_m``) and the modes in their
    long-run proportions. Each mode of each track is updated by its own extended Kalman
    filter and the mode probabilities by their likelihoods, all pairs at once. With one
    report, or reports whose gates hold different tracks, this is the report-by-report update.
    Returns the tracks and (M,) the index of the track that took each report.
    """
    f = model.functions.face
    tp = model.evidence.tracking
    zb = np.atleast_1d(np.asarray(bearing_rad, dtype=float))
    zr = np.atleast_1d(np.asarray(range_m, dtype=float))
    M, N = zb.size, len(tracks)
    zm = np.stack([zb, zr], axis=1)
    R = np.zeros((M, 2, 2))
    R[:, 0, 0] = f.bearing_sigma_rad**2
    R[:, 1, 1] = np.asarray(f.range_sigma(zr), dtype=float) ** 2
    take = np.full(M, -1)
    if N and M:
        T = N * N_MODES
        z, H = _face_model(tracks.x.reshape(T, N_STATE))
        HPH = H @ tracks.P.reshape(T, N_STATE, N_STATE) @ np.swapaxes(H, 1, 2)
        # d2 >= nu_b^2 / S_bb: only reports within a track-mode's bearing window can pass its gate
        half = np.sqrt(tp.gate_chi2 * (HPH[:, 0, 0] + f.bearing_sigma_rad**2)) * (1.0 + 1e-9)
        pr, pt = bearing_pairs(zb, z[:, 0], half)
        nu = _face_residual(zm[pr], z[pt])
        S = HPH[pt] + R[pr]
        det = S[:, 0, 0] * S[:, 1, 1] - S[:, 0, 1] * S[:, 1, 0]
        d2 = (
            S[:, 1, 1] * nu[:, 0] ** 2 - (S[:, 0, 1] + S[:, 1, 0]) * nu[:, 0] * nu[:, 1] + S[:, 0, 0] * nu[:, 1] ** 2
        ) / det
        D2, ll = np.full((M, T), np.inf), np.full((M, T), -np.inf)
        D2[pr, pt], ll[pr, pt] = d2, -0.5 * d2 - 0.5 * np.log(det) - math.log(2 * math.pi)
        gated = np.minimum(D2[:, 0::2], D2[:, 1::2]) <= tp.gate_chi2  # (M, N): some mode passes
        top = ll.max(axis=1, keepdims=True)
        top = np.where(np.isfinite(top), top, 0.0)
        e = np.exp(ll - top)
        score = np.log(np.maximum(e[:, 0::2] * tracks.mu[:, 0] + e[:, 1::2] * tracks.mu[:, 1], 1e-300))
        take = match(gated, score, score + top)
    new = np.flatnonzero(take < 0)
    if new.size:  # new people
        c, s = np.cos(zb[new]), np.sin(zb[new])
        x0 = np.zeros((new.size, N_MODES, N_STATE))
        x0[:, :, _PX], x0[:, :, _PY] = (zr[new] * c)[:, None], (zr[new] * s)[:, None]
        P0 = np.diag(
            [tp.new_sigma_m**2] * 2
            + [tp.walk_speed_sigma_m_s**2] * 2
            + [tp.sway_sigma_m**2] * 2
            + [math.log1p(f.range_rel_sigma) ** 2]
        )
        mu0 = mode_transition(math.inf, model)[0]
        tracks = tracks._with(
            x=np.concatenate([tracks.x, x0]),
            P=np.concatenate([tracks.P, np.broadcast_to(P0, (new.size, N_MODES, N_STATE, N_STATE))]),
            mu=np.vstack([tracks.mu, np.broadcast_to(mu0, (new.size, N_MODES))]),
            last_s=np.append(tracks.last_s, np.full(new.size, tracks.t_s)),
            n=np.append(tracks.n, np.zeros(new.size, dtype=int)),
        )
        take[new] = N + np.arange(new.size)
    if M == 0:
        return tracks, take
    post, _ = imm_update(  # every report with its track (each track takes at most one): an extended IMM update
        IMMState(tracks.x[take], tracks.P[take], tracks.mu[take]),
        zm,
        _face_jacobian,
        R,
        h=_face_h,
        residual_z=_face_residual,
    )
    x, P, mu, last, n = tracks.x.copy(), tracks.P.copy(), tracks.mu.copy(), tracks.last_s.copy(), tracks.n.copy()
    x[take], P[take], mu[take], last[take], n[take] = post.x, post.P, post.mu, tracks.t_s, n[take] + 1
    return tracks._with(x=x, P=P, mu=mu, last_s=last, n=n), take


def update_face(tracks: Tracks, bearing_rad: float, range_m: float, model: SensorModel) -> tuple[Tracks, int]:
    """Tracks after one face report at the head's bearing [rad] and range [m] (call :func:`predict` first).

    The report goes to the gated track of highest likelihood, or starts a track
    (:func:`update_faces` of a frame of one report). Returns the tracks and the index of the
    track that took the report.
    """
    tracks, take = update_faces(tracks, np.array([bearing_rad]), np.array([range_m]), model)
    return tracks, int(take[0])


def _range_moments(x: np.ndarray, P: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Feet range mean [m], its standard deviation [m] and the linearised row ``dr/dx`` (..., 7)
    of states ``x`` (..., 7) with covariances ``P`` (..., 7, 7)."""
    px, py = x[..., _PX], x[..., _PY]
    r = np.maximum(np.hypot(px, py), 1e-6)
    h = np.zeros(x.shape)
    h[..., _PX], h[..., _PY] = px / r, py / r
    var = np.einsum("...i,...ij,...j->...", h, P, h)
    return r, np.sqrt(np.maximum(var, 1e-12)), h


def toucher_weights(tracks: Tracks, sensor_bearing_rad: np.ndarray | float, model: SensorModel) -> np.ndarray:
    """(..., N) likelihood that each track touched the sensor at ``sensor_bearing_rad`` [rad] (any shape), in [0, 1].

    The probability that the person's feet are within the touch reach (``range_m`` of the
    tactile function), times the unnormalised Gaussian likelihood of the touched sensor's
    direction (its ``bearing_sigma``) given the person's bearing.
    """
    sensor = np.asarray(sensor_bearing_rad, dtype=float)[..., None]
    if len(tracks) == 0:
        return np.zeros(sensor.shape[:-1] + (0,))
    t = model.functions.tactile
    xm, Pm = tracks.mean()
    r, sd, _ = _range_moments(xm, Pm)
    inside = ndtr((t.range_m - r) / sd)
    b = np.arctan2(xm[:, _PY], xm[:, _PX])
    d = np.remainder(b - sensor + math.pi, 2 * math.pi) - math.pi
    return inside * np.exp(-0.5 * (d / t.bearing_sigma_rad) ** 2)


def constrain_reaches(tracks: Tracks, sensor_bearing_rad: np.ndarray, model: SensorModel) -> tuple[Tracks, np.ndarray]:
    """Tracks after the touches of one frame at the sensors ``sensor_bearing_rad`` (T,) [rad]: the
    touchers are within reach.

    Each touch's most likely toucher (:func:`toucher_weights`, when some track reaches
    ``min_touch_weight``) is conditioned, mode by mode, on ``feet range <= a`` (``range_m`` of
    the tactile function), once however many of the frame's touches chose it (they state the
    same fact): the feet range's Gaussian ``N(m, s^2)`` truncated above at ``a`` has mean
    ``m - s lambda`` and variance ``s^2 (1 - alpha lambda - lambda^2)``, ``alpha = (a - m) / s``,
    ``lambda = phi(alpha) / Phi(alpha)``; the state follows through its regression on the
    range (a moment-matched inequality update) and each mode's probability is weighted by
    ``Phi(alpha)``. Returns the tracks and (T,) each touch's toucher, -1 when nobody tracked
    is likely.
    """
    sensor = np.atleast_1d(np.asarray(sensor_bearing_rad, dtype=float))
    w = toucher_weights(tracks, sensor, model)  # (T, N)
    if w.size == 0:
        return tracks, np.full(sensor.size, -1)
    best = np.argmax(w, axis=1)
    toucher = np.where(w.max(axis=1) >= model.evidence.tracking.min_touch_weight, best, -1)
    j = np.unique(toucher[toucher >= 0])
    if j.size == 0:
        return tracks, toucher
    a = model.functions.tactile.range_m
    xj, Pj = tracks.x[j], tracks.P[j]  # (J, M, 7), (J, M, 7, 7)
    m, s, h = _range_moments(xj, Pj)  # (J, M)
    alpha = (a - m) / s
    cdf = np.maximum(ndtr(alpha), 1e-300)
    lam = np.exp(-0.5 * alpha * alpha) / math.sqrt(2.0 * math.pi) / cdf
    mean = m - s * lam
    var = s * s * np.maximum(1.0 - alpha * lam - lam * lam, 1e-6)
    g = np.einsum("...ij,...j->...i", Pj, h) / (s * s)[..., None]  # regression of the state on the range
    x, P, mu = tracks.x.copy(), tracks.P.copy(), tracks.mu.copy()
    x[j] = xj + g * (mean - m)[..., None]
    Pn = Pj - g[..., :, None] * g[..., None, :] * (s * s - var)[..., None, None]
    P[j] = 0.5 * (Pn + np.swapaxes(Pn, -1, -2))
    mj = tracks.mu[j] * cdf
    mu[j] = mj / mj.sum(axis=-1, keepdims=True)
    return tracks._with(x=x, P=P, mu=mu), toucher


def constrain_reach(tracks: Tracks, sensor_bearing_rad: float, model: SensorModel) -> tuple[Tracks, int]:
    """Tracks after one touch at the sensor ``sensor_bearing_rad`` [rad]: the toucher is within reach
    (:func:`constrain_reaches` of a frame of one touch). Returns the tracks and the toucher's
    index, -1 when nobody tracked is likely."""
    tracks, toucher = constrain_reaches(tracks, np.array([sensor_bearing_rad]), model)
    return tracks, int(toucher[0])


def prune(tracks: Tracks, model: SensorModel) -> Tracks:
    """Tracks without those whose feet position has become too uncertain (``drop_sigma_m``)."""
    if len(tracks) == 0:
        return tracks
    keep = tracks.position_sigma_m() <= model.evidence.tracking.drop_sigma_m
    if bool(keep.all()):
        return tracks
    return tracks._with(
        x=tracks.x[keep], P=tracks.P[keep], mu=tracks.mu[keep], last_s=tracks.last_s[keep], n=tracks.n[keep]
    )
