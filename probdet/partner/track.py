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
probabilities) is :mod:`probdet.filters`'s; this module supplies the face model and the association
of reports to tracks (:mod:`probdet.partner.association`), the motion is in :mod:`probdet.partner.track_motion`.
A log of an hour has some 15,000 frames of one or two faces, so each frame's prediction and face update has a
compiled twin (:mod:`probdet.partner._track_compiled`, one call per frame instead of a few dozen numpy calls),
taken when Numba is installed (:mod:`probdet._jit`); the numpy forms (:func:`_predict_numpy`,
:func:`_faces_numpy`) are the reference and give the same results to rounding.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.special import ndtr

from probdet._jit import twin
from probdet.filters import IMMState, imm_predict, imm_update
from probdet.partner import _track_compiled
from probdet.partner.association import associate
from probdet.partner.model import SensorModel
from probdet.partner.track_motion import N_MODES, N_STATE, mode_transition, motion_model, prediction
from probdet.partner.track_motion import transition_of as mode_transition_of
from probdet.partner.track_params import TrackingParams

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


def predict(tracks: Tracks, t_s: float, model: SensorModel) -> Tracks:
    """Every track moved to ``t_s`` [s] (no change when ``t_s <= tracks.t_s``): IMM mixing, then
    each mode's motion."""
    dt = float(t_s) - tracks.t_s
    if dt <= 0:
        return tracks
    if len(tracks) == 0:
        return tracks._with(t_s=float(t_s))
    x, P, mu = _predict(tracks.x, tracks.P, tracks.mu, *prediction(dt, model.evidence.tracking))
    return tracks._with(t_s=float(t_s), x=x, P=P, mu=mu)


def _predict_numpy(
    x: np.ndarray, P: np.ndarray, mu: np.ndarray, F: np.ndarray, Q: np.ndarray, T: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(N, M, 7) states, (N, M, 7, 7) covariances and (N, M) mode probabilities after
    :func:`probdet.filters.imm_predict` with the modes' motion ``F``, ``Q`` (M, 7, 7) and chain ``T`` (M, M)
    (the numpy form of :func:`probdet.partner._track_compiled.predict_loop`)."""
    s = imm_predict(IMMState(x, P, mu), F, Q, T)
    return s.x, s.P, s.mu


_predict = twin(_track_compiled.predict_loop, _predict_numpy)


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


class _FaceHooks:
    """The Jacobian ``dh/dx`` and :func:`_face_h` of one update, the face model evaluated once: the update asks
    for the Jacobian and then for ``h`` at the same states."""

    __slots__ = ("_x", "_z")

    def __init__(self) -> None:
        self._x: np.ndarray | None = None
        self._z = np.zeros((0, 2))

    def jacobian(self, x: np.ndarray) -> np.ndarray:
        self._z, H = _face_model(x)
        self._x = x
        return H

    def h(self, x: np.ndarray) -> np.ndarray:
        return self._z if x is self._x else _face_h(x)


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
    N = len(tracks)
    if zb.size == 0:
        return tracks, np.full(0, -1)
    args = (
        tracks.x,
        tracks.P,
        tracks.mu,
        zb,
        zr,
        f.bearing_sigma_rad**2,
        f.range_sigma_m,
        f.range_sigma_per_m2,
        tp.gate_chi2,
        *_new_track(f.range_rel_sigma, tp),
    )
    take, x, P, mu, ok = _faces(*args)
    if not ok:  # some innovation covariance is not positive definite: the numpy form names the filter
        take, x, P, mu, ok = _faces_numpy(*args)
    last, n = np.empty(len(x)), np.zeros(len(x), dtype=int)
    last[:N], n[:N] = tracks.last_s, tracks.n
    last[take], n[take] = tracks.t_s, n[take] + 1
    return Tracks(t_s=tracks.t_s, x=x, P=P, mu=mu, last_s=last, n=n), take


@lru_cache(maxsize=16)
def _new_track(range_rel_sigma: float, tp: TrackingParams) -> tuple[np.ndarray, np.ndarray]:
    """(7, 7) covariance and (M,) mode probabilities of a new person: feet within ``new_sigma_m``, the modes in their
    long-run proportions."""
    P0 = np.diag(
        [tp.new_sigma_m**2] * 2
        + [tp.walk_speed_sigma_m_s**2] * 2
        + [tp.sway_sigma_m**2] * 2
        + [math.log1p(range_rel_sigma) ** 2]
    )
    mu0 = np.array(mode_transition_of(math.inf, tp)[0])
    for v in (P0, mu0):
        v.setflags(write=False)
    return P0, mu0


def _faces_numpy(
    x: np.ndarray,
    P: np.ndarray,
    mu: np.ndarray,
    zb: np.ndarray,
    zr: np.ndarray,
    bearing_var: float,
    range_sigma_m: float,
    range_sigma_per_m2: float,
    gate_chi2: float,
    P0: np.ndarray,
    mu0: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, bool]:
    """The tracks ``x`` (N, M, 7), ``P`` (N, M, 7, 7), ``mu`` (N, M) after one frame's face reports ``zb``, ``zr``
    (R,) [rad, m] (the numpy form of :func:`probdet.partner._track_compiled.faces_loop`; see :func:`update_faces`).

    Returns ``take`` (R,), each report's track (new ones appended in report order, at the report's position with
    covariance ``P0`` and mode probabilities ``mu0``), the new arrays, and True.
    """
    R_, N = zb.size, x.shape[0]
    zm = np.stack([zb, zr], axis=1)
    R = np.zeros((R_, 2, 2))
    R[:, 0, 0] = bearing_var
    R[:, 1, 1] = (range_sigma_m + range_sigma_per_m2 * zr * zr) ** 2
    take = np.full(R_, -1)
    if N:
        z, H = _face_model(x.reshape(N * N_MODES, N_STATE))
        HPH = H @ P.reshape(N * N_MODES, N_STATE, N_STATE) @ np.swapaxes(H, 1, 2)
        take = associate(zm, R, z, HPH, mu, gate_chi2, bearing_var, _face_residual)
    new = np.flatnonzero(take < 0)
    if new.size:  # new people
        x0 = np.zeros((new.size, N_MODES, N_STATE))
        x0[:, :, _PX], x0[:, :, _PY] = (zr[new] * np.cos(zb[new]))[:, None], (zr[new] * np.sin(zb[new]))[:, None]
        x = np.concatenate([x, x0])
        P = np.concatenate([P, np.broadcast_to(P0, (new.size, N_MODES, N_STATE, N_STATE))])
        mu = np.vstack([mu, np.broadcast_to(mu0, (new.size, N_MODES))])
        take[new] = N + np.arange(new.size)
    hooks = _FaceHooks()
    post, _ = imm_update(  # every report with its track (each track takes at most one): an extended IMM update
        IMMState(x[take], P[take], mu[take]), zm, hooks.jacobian, R, h=hooks.h, residual_z=_face_residual
    )
    x, P, mu = x.copy(), P.copy(), mu.copy()
    x[take], P[take], mu[take] = post.x, post.P, post.mu
    return take, x, P, mu, True


_faces = twin(_track_compiled.faces_loop, _faces_numpy)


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
