"""The point tracks of the probabilistic detector: a :class:`probdet.filters.TrackBank` of IMM rows.

Every ray holds at most one track, seeded at the ray's floor boundary point and followed frame to
frame by pyramidal Lucas-Kanade. A track dies when Lucas-Kanade loses it, when it is no longer at
the boundary of its direction, when another track follows the same boundary point, or when it is
older than ``max_age_s``; every ray whose boundary point no track follows gets a new one. A new
track inherits the evidence of the nearest old track that is statistically the same point.

Every function returns a new bank; none writes into a bank's arrays.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from probdet._jit import twin
from probdet.camera import HyperbolicMirror
from probdet.detectors.probabilistic import _tracks_compiled
from probdet.detectors.probabilistic.noise import mean_position, measurement_covariance
from probdet.detectors.probabilistic.params import ProbParams
from probdet.filters import IMMState, TrackBank, assign
from probdet.mat2 import mahalanobis2
from probdet.tracking import LKParams, Track, track_points, window_tensor

__all__ = ["PointTracks", "empty_bank", "with_rows", "seed", "renew", "ray_of", "at_rim", "rim_tracker", "track",
           "window_tensors"]


@dataclass(frozen=True, slots=True)
class PointTracks:
    """Rows of the track bank, C of them: each track's two-model IMM state and its image point."""

    x: np.ndarray  # (C, 2, 4) state (X, Y, vX, vY) under the static and the moving model [m, m/s]
    P: np.ndarray  # (C, 2, 4, 4) their covariances [m^2, m^2/s, m^2/s^2]
    mu: np.ndarray  # (C, 2) model probabilities (static, moving) [1]
    pixels_uv: np.ndarray  # (C, 2) where the next tracking window is centred [px]; NaN: lost
    age_s: np.ndarray  # (C,) time since the track was seeded [s]

    @property
    def imm(self) -> IMMState:
        """The IMM state of these rows (the same arrays)."""
        return IMMState(self.x, self.P, self.mu)


Bank = TrackBank[PointTracks]


def empty_bank(params: ProbParams) -> Bank:
    """A bank of two free slots per ray (at most one track per ray survives :func:`renew`)."""
    prior = params.evidence.prior_moving
    filler = PointTracks(np.zeros((1, 2, 4)), np.tile(np.eye(4), (1, 2, 1, 1)), np.array([[1.0 - prior, prior]]),
                         np.full((1, 2), np.nan), np.zeros(1))
    return TrackBank.empty(filler, capacity=2 * params.floor.n_rays)


def with_rows(bank: Bank, slots: np.ndarray, rows: PointTracks) -> Bank:
    """``bank`` with the rows of ``slots`` (K,) replaced by ``rows`` (K rows); alive and ids kept."""
    return bank.with_state(assign(bank.state, slots, rows))


def _with_alive(bank: Bank, alive: np.ndarray) -> Bank:
    """``bank`` with the live slots ``alive`` (C,): slots that die free their id, slots that come
    back to life (a rescued track's old slot) get a new one."""
    revived = alive & (bank.ids < 0)
    ids = np.where(alive, bank.ids, -1)
    ids[revived] = np.arange(bank.next_id, bank.next_id + int(revived.sum()))
    return TrackBank(bank.state, alive.copy(), ids, bank.next_id + int(revived.sum()))


def ray_of(camera: HyperbolicMirror, pixels_uv: np.ndarray, n_rays: int) -> np.ndarray:
    """Nearest ray index (K,) of pixels (K, 2) [px]; -1 where not finite."""
    a = np.arctan2(pixels_uv[:, 1] - camera.cy, pixels_uv[:, 0] - camera.cx)
    with np.errstate(invalid="ignore"):
        k = np.round(a / (2.0 * np.pi / n_rays)) % n_rays
    return np.where(np.isfinite(k), k, -1).astype(int)


def rim_tracker(params: ProbParams) -> LKParams | None:
    """Lucas-Kanade of the points near the rim (None without a rim window).

    No pyramid: each rim point's search starts at its static prediction, and a point there is 3 m
    or more away, where a mover's own motion is about a pixel a frame.
    """
    rim = params.tracks.rim_window_px
    return replace(params.lk, window_px=rim, levels=0) if rim else None


def at_rim(camera: HyperbolicMirror, pixels_uv: np.ndarray, params: ProbParams) -> np.ndarray:
    """(K,) bool: pixels (K, 2) tracked with the rim window, those whose main window would reach past
    the mirror rim (False everywhere when there is no rim window)."""
    if not params.tracks.rim_window_px:
        return np.zeros(pixels_uv.shape[0], dtype=bool)
    rim_radius_px = camera.r_max_px - (params.lk.window_px + 1) / 2
    with np.errstate(invalid="ignore"):
        return np.hypot(pixels_uv[:, 0] - camera.cx, pixels_uv[:, 1] - camera.cy) > rim_radius_px


def track(gray0: np.ndarray, gray1: np.ndarray, pixels_uv: np.ndarray, lk: LKParams, rim: np.ndarray,
          params: ProbParams, guess: np.ndarray | None = None) -> Track:
    """Lucas-Kanade of pixels (K, 2) from ``gray0`` to ``gray1`` with ``lk``; the ``rim`` (K,) ones with
    :func:`rim_tracker` (and ``lk``'s forward-backward threshold); the search starts at ``guess`` (K, 2)
    when given."""
    if not rim.any():
        return track_points(gray0, gray1, pixels_uv, lk, guess)
    main = track_points(gray0, gray1, np.where(rim[:, None], np.nan, pixels_uv), lk, guess)
    edge_lk = replace(rim_tracker(params), fb_max_px=lk.fb_max_px)
    edge = track_points(gray0, gray1, pixels_uv[rim], edge_lk, None if guess is None else guess[rim])
    uv, valid, fb = main.pixels_uv.copy(), main.valid.copy(), main.fb_error_px.copy()
    uv[rim], valid[rim], fb[rim] = edge.pixels_uv, edge.valid, edge.fb_error_px
    return replace(main, pixels_uv=uv, valid=valid, fb_error_px=fb)


def window_tensors(gray: np.ndarray, pixels_uv: np.ndarray, rim: np.ndarray, params: ProbParams) -> np.ndarray:
    """Window gradient matrices (K, 3) of pixels (K, 2), each over the window that tracks it."""
    if not rim.any():
        return window_tensor(gray, pixels_uv, params.lk.window_px)
    return window_tensor(gray, pixels_uv, np.where(rim, params.tracks.rim_window_px, params.lk.window_px))


def seed(bank: Bank, camera: HyperbolicMirror, params: ProbParams, uv: np.ndarray, points_m: np.ndarray, *,
         pixel_sigma: float, gate: float, donors: np.ndarray | None = None) -> Bank:
    """Start tracks at boundary pixels ``uv`` (K, 2) [px] with floor points ``points_m`` (K, 2) [m]
    (NaN: off the floor, not seeded) in the lowest free slots, as many as there are free.

    The initial covariance carries the radial term (where along its ray the boundary was found).
    With a ``donors`` mask (C,) over the slots, a new point inherits the model probabilities and the
    moving model's velocity from the nearest donor track inside the chi-square ``gate``: the evidence
    stays with the object when its boundary passes from one track to the next.
    """
    p = params
    on_floor = ~np.isnan(points_m[:, 0])
    uv, z = uv[on_floor], points_m[on_floor]
    n = min(bank.capacity - bank.n_alive, len(uv))
    uv, z = uv[:n], z[:n]
    if n == 0:
        return bank
    Rz = measurement_covariance(camera, z, uv, noise=p.measurement, pixel_sigma=pixel_sigma,
                                radial_sigma_px=p.measurement.radial_sigma_px)
    x = np.zeros((n, 2, 4))
    x[:, :, :2] = z[:, None, :]
    P = np.zeros((n, 2, 4, 4))
    P[:, :, :2, :2] = Rz[:, None]
    P[:, 0, 2:, 2:] = 1e-6 * np.eye(2)
    P[:, 1, 2:, 2:] = p.evidence.birth_speed_sigma ** 2 * np.eye(2)
    mu = np.tile([1.0 - p.evidence.prior_moving, p.evidence.prior_moving], (n, 1))
    if donors is not None and donors.any():
        # the nearest donor, in the Mahalanobis sense of the donor's and the new point's
        # covariances, passes its evidence on when it is statistically the same point
        s = bank.state
        donor_slots = np.flatnonzero(donors)
        j, d2_min = _nearest_donor(z, Rz, s.x, s.P, s.mu, donor_slots)
        near = d2_min <= gate
        donor = donor_slots[j[near]]
        mu[near] = s.mu[donor]
        x[near, 1, 2:] = s.x[donor, 1, 2:]
        P[near, 1, 2:, 2:] = s.P[donor, 1, 2:, 2:]
    bank, _ = bank.spawn(PointTracks(x, P, mu, uv, np.zeros(n)))
    return bank


def renew(bank: Bank, camera: HyperbolicMirror, params: ProbParams, *, measured: np.ndarray, rescued: np.ndarray,
          boundary_uv: np.ndarray, usable: np.ndarray, points_m: np.ndarray, pixel_sigma: float,
          gate: float) -> Bank:
    """Deaths (lost, off the boundary, duplicate, too old) and births on the uncovered rays.

    ``measured`` (C,) marks the slots measured this frame, ``rescued`` (K,) the slots whose point the
    re-detection relocated; ``boundary_uv`` (R, 2) [px] and ``points_m`` (R, 2) [m] are each ray's
    boundary point, ``usable`` (R,) where a track may follow it.
    """
    p = params
    donors = measured.copy() if p.evidence.temporal else None
    alive = measured.copy()
    alive[rescued] = True
    alive &= bank.state.age_s <= p.tracks.max_age_s
    if not p.evidence.temporal:
        alive[:] = False
    idx = np.flatnonzero(alive)
    pixels = bank.state.pixels_uv[idx]
    ray = ray_of(camera, pixels, p.floor.n_rays)
    r_track = np.hypot(pixels[:, 0] - camera.cx, pixels[:, 1] - camera.cy)
    r_bound = np.hypot(boundary_uv[ray, 0] - camera.cx, boundary_uv[ray, 1] - camera.cy)
    with np.errstate(invalid="ignore"):
        at_boundary = usable[ray] & (np.abs(r_track - r_bound) <= p.tracks.match_px)
    # one track per ray: the oldest at the boundary stays
    order = np.lexsort((-bank.state.age_s[idx], ray))
    first = np.ones(idx.size, dtype=bool)
    first[1:] = ray[order][1:] != ray[order][:-1]
    keep = np.zeros(idx.size, dtype=bool)
    keep[order] = first
    keep &= at_boundary
    alive[idx[~keep]] = False
    bank = _with_alive(bank, alive)
    covered = np.zeros(p.floor.n_rays, dtype=bool)
    covered[ray[keep]] = True
    new_rays = np.flatnonzero(usable & ~covered)
    return seed(bank, camera, p, boundary_uv[new_rays], points_m[new_rays], pixel_sigma=pixel_sigma, gate=gate,
                donors=donors)


def _nearest_donor_numpy(z: np.ndarray, Rz: np.ndarray, x: np.ndarray, P: np.ndarray, mu: np.ndarray,
                         donors: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """For each point ``z`` (n, 2) [m] with covariance ``Rz`` (n, 2, 2), the donor of least
    ``(z - d)^T (Rz + C_d)^-1 (z - d)``, ``d`` and ``C_d`` the mixture position and position covariance
    of the tracks in slots ``donors`` (D,) of ``x`` (C, 2, 4), ``P`` (C, 2, 4, 4), ``mu`` (C, 2): its
    index into ``donors`` (n,) and that squared distance (n,)."""
    dmu = mu[donors]
    dpos = mean_position(dmu, x[donors])
    dP = P[donors, :, :2, :2]
    dcov = dmu[:, 0, None, None] * dP[:, 0] + dmu[:, 1, None, None] * dP[:, 1]
    diff = z[:, None, :] - dpos[None, :, :]  # (n, D, 2)
    d2 = mahalanobis2(Rz[:, None] + dcov[None], diff)
    j = np.argmin(d2, axis=1)
    return j, d2[np.arange(z.shape[0]), j]


# the kernel's one dispatch point (probdet._jit): the compiled twin with Numba, else the numpy form
_nearest_donor = twin(_tracks_compiled.nearest_donor, _nearest_donor_numpy)
