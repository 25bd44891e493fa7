"""The point tracks of the probabilistic detector: a :class:`probdet.filters.TrackBank` of IMM rows.

Every ray holds at most one track, seeded at the ray's floor boundary point and followed frame to
frame by pyramidal Lucas-Kanade. A track dies when Lucas-Kanade loses it, when it is no longer at
the boundary of its direction, when another track follows the same boundary point, or when it is
older than ``max_age_s``; every ray whose boundary point no track follows gets a new one. A new
track inherits the evidence of the nearest old track that is statistically the same point.

A frame changes the bank three times: the filter updates the live rows, the re-detection restarts
some tracks in free slots, and :func:`renew` kills and gives birth. The changes are collected in a
:class:`FrameUpdate` (the bank it started from, untouched, and the rows to write) and written by
:func:`renew` into a new bank with one copy of the arrays. No function writes into a bank's arrays.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from probdet._jit import twin
from probdet.camera import HyperbolicMirror
from probdet.detectors.probabilistic import _tracks_compiled
from probdet.detectors.probabilistic.junction import depth_jump
from probdet.detectors.probabilistic.noise import mean_position, measurement_covariance
from probdet.detectors.probabilistic.params import ProbParams
from probdet.filters import IMMState, TrackBank, assign, take
from probdet.filters.bank import assign_many
from probdet.mat2 import mahalanobis2
from probdet.tracking import LKParams, Track, track_points, window_tensor

__all__ = [
    "PointTracks",
    "FrameUpdate",
    "Trackers",
    "empty_bank",
    "begin_update",
    "current",
    "seed",
    "restart",
    "renew",
    "ray_of",
    "at_rim",
    "rim_tracker",
    "trackers",
    "track",
    "window_tensors",
    "nearest_donor",
]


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


@dataclass(frozen=True, slots=True)
class FrameUpdate:
    """A bank and one frame's changes to it, not yet written.

    ``bank`` is the bank at the start of the frame (its arrays are never written). The rows of its
    live slots ``live`` (L,) are ``rows`` (L rows, their filtered values, restarted tracks already
    replaced), then each ``(slots, rows)`` of ``born`` is written in turn (restarted tracks in
    free slots). ``alive``, ``ids`` and ``next_id`` are the bank's after those changes.
    """

    bank: Bank
    live: np.ndarray  # (L,) slots alive at the start of the frame, ascending
    rows: PointTracks  # (L rows) their rows now
    alive: np.ndarray  # (C,) bool
    ids: np.ndarray  # (C,) int64, -1 in free slots
    next_id: int
    born: tuple[tuple[np.ndarray, PointTracks], ...] = ()


@dataclass(frozen=True, slots=True)
class Trackers:
    """The Lucas-Kanade settings of a detector, built once from its parameters."""

    main: LKParams  # frame to frame
    rim: LKParams | None  # frame to frame, points near the rim (:func:`rim_tracker`); None: no rim window
    back: LKParams  # re-detected points back into the previous frame: no forward-backward check, <= 1 level
    back_rim: LKParams | None  # the same near the rim


def empty_bank(params: ProbParams) -> Bank:
    """A bank of two free slots per ray (at most one track per ray survives :func:`renew`)."""
    prior = params.evidence.prior_moving
    filler = PointTracks(
        np.zeros((1, 2, 4)),
        np.tile(np.eye(4), (1, 2, 1, 1)),
        np.array([[1.0 - prior, prior]]),
        np.full((1, 2), np.nan),
        np.zeros(1),
    )
    return TrackBank.empty(filler, capacity=2 * params.floor.n_rays)


def begin_update(bank: Bank, live: np.ndarray, rows: PointTracks) -> FrameUpdate:
    """The frame's first change to ``bank``: its live slots ``live`` (L,) (ascending) get ``rows`` (L rows)."""
    return FrameUpdate(bank, live, rows, bank.alive, bank.ids, bank.next_id)


def current(update: FrameUpdate, name: str) -> np.ndarray:
    """A new array of field ``name`` of :class:`PointTracks` over all C slots, as the bank stands after ``update``."""
    a = getattr(update.bank.state, name).copy()
    a[update.live] = getattr(update.rows, name)
    for slots, rows in update.born:
        a[slots] = getattr(rows, name)
    return a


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


def trackers(params: ProbParams) -> Trackers:
    """The detector's Lucas-Kanade settings (:class:`Trackers`), each rim tracker with its main
    tracker's forward-backward threshold."""
    lk, rim = params.lk, rim_tracker(params)
    back = replace(lk, fb_max_px=0.0, levels=min(1, lk.levels))
    return Trackers(
        lk,
        None if rim is None else replace(rim, fb_max_px=lk.fb_max_px),
        back,
        None if rim is None else replace(rim, fb_max_px=back.fb_max_px),
    )


def at_rim(camera: HyperbolicMirror, pixels_uv: np.ndarray, params: ProbParams) -> np.ndarray:
    """(K,) bool: pixels (K, 2) tracked with the rim window, those whose main window would reach past
    the mirror rim (False everywhere when there is no rim window)."""
    if not params.tracks.rim_window_px:
        return np.zeros(pixels_uv.shape[0], dtype=bool)
    rim_radius_px = camera.r_max_px - (params.lk.window_px + 1) / 2
    with np.errstate(invalid="ignore"):
        return np.hypot(pixels_uv[:, 0] - camera.cx, pixels_uv[:, 1] - camera.cy) > rim_radius_px


def track(
    gray0: np.ndarray,
    gray1: np.ndarray,
    pixels_uv: np.ndarray,
    lk: LKParams,
    rim: np.ndarray,
    rim_lk: LKParams | None,
    guess: np.ndarray | None = None,
) -> Track:
    """Lucas-Kanade of pixels (K, 2) from ``gray0`` to ``gray1`` with ``lk``, the ``rim`` (K,) ones with
    ``rim_lk`` (a :class:`Trackers` pair; None only when no pixel is at the rim); the search starts at
    ``guess`` (K, 2) when given."""
    if not rim.any():
        return track_points(gray0, gray1, pixels_uv, lk, guess)
    main = track_points(gray0, gray1, np.where(rim[:, None], np.nan, pixels_uv), lk, guess)
    edge = track_points(gray0, gray1, pixels_uv[rim], rim_lk, None if guess is None else guess[rim])
    uv, valid, fb = main.pixels_uv.copy(), main.valid.copy(), main.fb_error_px.copy()
    uv[rim], valid[rim], fb[rim] = edge.pixels_uv, edge.valid, edge.fb_error_px
    return Track(uv, valid, fb)


def window_tensors(gray: np.ndarray, pixels_uv: np.ndarray, rim: np.ndarray, params: ProbParams) -> np.ndarray:
    """Window gradient matrices (K, 3) of pixels (K, 2), each over the window that tracks it."""
    if not rim.any():
        return window_tensor(gray, pixels_uv, params.lk.window_px)
    return window_tensor(gray, pixels_uv, np.where(rim, params.tracks.rim_window_px, params.lk.window_px))


def _on_floor(uv: np.ndarray, points_m: np.ndarray, free: int) -> tuple[np.ndarray, np.ndarray]:
    """The first ``free`` of pixels ``uv`` (K, 2) whose floor points ``points_m`` (K, 2) are not NaN, and those."""
    on_floor = ~np.isnan(points_m[:, 0])
    return uv[on_floor][:free], points_m[on_floor][:free]


def _new_rows(
    camera: HyperbolicMirror,
    params: ProbParams,
    uv: np.ndarray,
    z: np.ndarray,
    *,
    pixel_sigma: float,
    gate: float,
    donors: PointTracks | None = None,
    donor_index: np.ndarray | None = None,
) -> PointTracks:
    """Rows of new tracks at boundary pixels ``uv`` (n, 2) [px] with floor points ``z`` (n, 2) [m].

    The initial covariance carries the radial term (where along its ray the boundary was found).
    With ``donors`` (rows) and ``donor_index`` (D,) of those that may donate, a new point inherits the
    model probabilities and the moving model's velocity from the nearest donor inside the
    chi-square ``gate``: the evidence stays with the object when its boundary passes from one track
    to the next.
    """
    p = params
    n = uv.shape[0]
    Rz = measurement_covariance(
        camera, z, uv, noise=p.measurement, pixel_sigma=pixel_sigma, radial_sigma_px=p.measurement.radial_sigma_px
    )
    x = np.zeros((n, 2, 4))
    x[:, :, :2] = z[:, None, :]
    P = np.zeros((n, 2, 4, 4))
    P[:, :, :2, :2] = Rz[:, None]
    P[:, 0, 2:, 2:] = 1e-6 * np.eye(2)
    P[:, 1, 2:, 2:] = p.evidence.birth_speed_sigma**2 * np.eye(2)
    mu = np.tile([1.0 - p.evidence.prior_moving, p.evidence.prior_moving], (n, 1))
    if donors is not None and donor_index.size:
        # the nearest donor, in the Mahalanobis sense of the donor's and the new point's
        # covariances, passes its evidence on when it is statistically the same point
        j, d2_min = _nearest_donor(z, Rz, donors.x, donors.P, donors.mu, donor_index)
        near = d2_min <= gate
        donor = donor_index[j[near]]
        mu[near] = donors.mu[donor]
        x[near, 1, 2:] = donors.x[donor, 1, 2:]
        P[near, 1, 2:, 2:] = donors.P[donor, 1, 2:, 2:]
    return PointTracks(x, P, mu, uv, np.zeros(n))


def seed(
    bank: Bank,
    camera: HyperbolicMirror,
    params: ProbParams,
    uv: np.ndarray,
    points_m: np.ndarray,
    *,
    pixel_sigma: float,
    gate: float,
) -> Bank:
    """Start tracks at boundary pixels ``uv`` (K, 2) [px] with floor points ``points_m`` (K, 2) [m]
    (NaN: off the floor, not seeded) in the lowest free slots, as many as there are free."""
    uv, z = _on_floor(uv, points_m, bank.capacity - bank.n_alive)
    if uv.shape[0] == 0:
        return bank
    bank, _ = bank.spawn(_new_rows(camera, params, uv, z, pixel_sigma=pixel_sigma, gate=gate))
    return bank


def restart(
    update: FrameUpdate,
    slots: np.ndarray,
    uv: np.ndarray,
    points_m: np.ndarray,
    camera: HyperbolicMirror,
    params: ProbParams,
    *,
    pixel_sigma: float,
    gate: float,
) -> FrameUpdate:
    """The tracks of ``slots`` (K,) end; new ones start at pixels ``uv`` (K, 2) [px] with floor points
    ``points_m`` (K, 2) [m] (NaN: not started) in the lowest free slots, as :func:`seed` would."""
    alive = update.alive.copy()
    alive[slots] = False
    ids = np.where(alive, update.ids, -1)
    uv, z = _on_floor(uv, points_m, alive.size - int(np.count_nonzero(alive)))
    n = uv.shape[0]
    if n == 0:
        return replace(update, alive=alive, ids=ids)
    rows = _new_rows(camera, params, uv, z, pixel_sigma=pixel_sigma, gate=gate)
    new_slots = np.flatnonzero(~alive)[:n]
    alive[new_slots] = True
    ids[new_slots] = np.arange(update.next_id, update.next_id + n)
    live, live_rows = update.live, update.rows
    pos = np.minimum(np.searchsorted(live, new_slots), max(live.size - 1, 0))
    in_live = live[pos] == new_slots if live.size else np.zeros(n, dtype=bool)
    if in_live.any():  # a slot freed above: the live rows, as later reads see them
        live_rows = assign(live_rows, pos[in_live], take(rows, in_live))
    return FrameUpdate(update.bank, live, live_rows, alive, ids, update.next_id + n, update.born + ((new_slots, rows),))


def renew(
    update: FrameUpdate,
    camera: HyperbolicMirror,
    params: ProbParams,
    *,
    measured: np.ndarray,
    rescued: np.ndarray,
    boundary_uv: np.ndarray,
    usable: np.ndarray,
    points_m: np.ndarray,
    pixel_sigma: float,
    gate: float,
    jump_gate: float | None = None,
    unscanned: np.ndarray | None = None,
) -> Bank:
    """Deaths (lost, off the boundary, duplicate, too old) and births on the uncovered rays; the new bank.

    ``measured`` (C,) marks the slots measured this frame (all of them live at its start), ``rescued``
    (K,) the slots whose point the re-detection relocated; ``boundary_uv`` (R, 2) [px] and
    ``points_m`` (R, 2) [m] are each ray's boundary point, ``usable`` (R,) where a track may follow it.
    With ``jump_gate`` (chi-square, 1 dof) a track also ends where its ray's contact jumped in depth
    (``junction.depth_jump``): a new surface, whose new track starts afresh. ``unscanned`` (C,) marks
    the slots that may stay although their ray's scan found no boundary this frame (the tracker still
    follows them; the scan's colour test missed the contact).
    The frame's changes and the births are written with one copy of the bank's arrays.
    """
    p = params
    live, rows = update.live, update.rows
    alive = measured.copy()
    alive[rescued] = True
    age_s = current(update, "age_s")
    alive &= age_s <= p.tracks.max_age_s
    if not p.evidence.temporal:
        alive[:] = False
    idx = np.flatnonzero(alive)
    pixels = current(update, "pixels_uv")[idx]
    ray = ray_of(camera, pixels, p.floor.n_rays)
    r_track = np.hypot(pixels[:, 0] - camera.cx, pixels[:, 1] - camera.cy)
    r_bound = np.hypot(boundary_uv[ray, 0] - camera.cx, boundary_uv[ray, 1] - camera.cy)
    with np.errstate(invalid="ignore"):
        at_boundary = usable[ray] & (np.abs(r_track - r_bound) <= p.tracks.match_px)
    if unscanned is not None:
        at_boundary |= unscanned[idx]
    if jump_gate is not None and idx.size:  # and the contact on its ray is still its surface
        mu, x, P = current(update, "mu")[idx], current(update, "x")[idx], current(update, "P")[idx]
        mean = mean_position(mu, x)
        spread = x[:, :, :2] - mean[:, None, :]  # each model's mean about the mixture's (the IMM spread term)
        cov = np.einsum("nm,nmij->nij", mu, P[:, :, :2, :2] + spread[..., :, None] * spread[..., None, :])
        at_boundary &= ~depth_jump(
            camera,
            mean,
            cov,
            np.where(usable[ray, None], points_m[ray], np.nan),
            pixel_sigma=pixel_sigma,
            radial_sigma_px=p.measurement.radial_sigma_px,
            gate=jump_gate,
        )
    # one track per ray: the oldest at the boundary stays
    order = np.lexsort((-age_s[idx], ray))
    first = np.ones(idx.size, dtype=bool)
    first[1:] = ray[order][1:] != ray[order][:-1]
    keep = np.zeros(idx.size, dtype=bool)
    keep[order] = first
    keep &= at_boundary
    alive[idx[~keep]] = False
    # slots that come back to life (a rescued track's old slot) get a new id
    revived = alive & (update.ids < 0)
    ids = np.where(alive, update.ids, -1)
    next_id = update.next_id + int(np.count_nonzero(revived))
    ids[revived] = np.arange(update.next_id, next_id)
    covered = np.zeros(p.floor.n_rays, dtype=bool)
    covered[ray[keep]] = True
    new_rays = np.flatnonzero(usable & ~covered)
    writes = [(live, rows), *update.born]
    uv, z = _on_floor(boundary_uv[new_rays], points_m[new_rays], alive.size - int(np.count_nonzero(alive)))
    n = uv.shape[0]
    if n:
        donors, donor_index = None, None
        if p.evidence.temporal:  # the live rows measured this frame may pass their evidence on
            donors, donor_index = rows, np.flatnonzero(measured[live])
            if donor_index.size != np.count_nonzero(measured):
                raise ValueError("renew: every measured slot must be live at the start of the frame")
        born = _new_rows(camera, p, uv, z, pixel_sigma=pixel_sigma, gate=gate, donors=donors, donor_index=donor_index)
        new_slots = np.flatnonzero(~alive)[:n]
        alive[new_slots] = True
        ids[new_slots] = np.arange(next_id, next_id + n)
        next_id += n
        writes.append((new_slots, born))
    return TrackBank(assign_many(update.bank.state, writes), alive, ids, next_id)


def _nearest_donor_numpy(
    z: np.ndarray, Rz: np.ndarray, x: np.ndarray, P: np.ndarray, mu: np.ndarray, donors: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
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


def nearest_donor(
    z: np.ndarray, Rz: np.ndarray, x: np.ndarray, P: np.ndarray, mu: np.ndarray, donors: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """For new points ``z`` (n, 2) [m] of covariance ``Rz`` (n, 2, 2), the track among rows ``donors`` (D,)
    of ``x`` (C, 2, 4), ``P`` (C, 2, 4, 4), ``mu`` (C, 2) nearest in the Mahalanobis sense of both
    covariances: its index into ``donors`` (n,) and the squared distance (n,) (what :func:`renew` passes
    evidence on by)."""
    return _nearest_donor(z, Rz, x, P, mu, donors)
