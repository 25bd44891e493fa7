"""The decaying evidence grid on the friendliness-map cells (DESIGN.md; docs/partner.md).

Each cell holds the log-odds that a person is there, one contribution per function, each
with its own time constant (this replaces eq. 1's damping):

- a report raises the cells its localisation error covers: a cell holding probability mass
  ``w`` of the report's position gains ``log(1 + (exp(hit) - 1) w)`` (face: bearing and range
  Gaussians; sound: a bearing Gaussian spread over the bands it hears; touch: the touched
  sensor's direction in the intimate band; speech: its whole area);
- a face report also lowers the cells in front of it on its line of sight (free space, as a
  range sensor's inverse model does), so a person who steps back leaves the nearer cell; a
  report holding mass ``w`` in a cell first scales the cell's negative evidence by ``1 - w``
  (free space is about the past: a person who steps into a cell seen free is not held back);
- these contributions relax toward the prior, ``L <- L exp(-dt / tau)``;
- silence lowers each cell a function covers, by a closed form of the time since the last
  report there (:meth:`~probdet.partner.evidence_params.EvidenceFunction.silence`): fast at first (a
  visible person would have been reported), slowly later (the person may have turned away);
- each function's total and the cell's total (prior plus the four) are clamped.

Attitudes are separate signed evidences: a touch adds ``+-comfort_gain`` and recognised
speech ``engagement_gain``, shared among the sectors by the posterior responsibility of each
cell for the stimulus (occupancy odds times the stimulus's own likelihood: the touched side,
or the bearings sound localisation heard during the last seconds, against an unlocated
source at the prior odds). That is a soft eq. 3. Attitudes belong to a person, who may step
back after a pat: they are credited to every band within ``comfort_reach_m`` of the sector,
and smoothed over neighbouring sectors when read. Friendliness is
``F = p (W_L (proximity + attention + engagement) + W_C comfort)``; no band is preferred (proximity 0 by
default): attention is the share of the expected face reports received around a cell, engagement grows with
recognised speech and localised voice, comfort with touches, wherever the person stands in the sensors' range.
The face and sound report rates are estimated from the log (:mod:`probdet.partner.rates`).

The grid is a value: :func:`advance` and :func:`update` return new states.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.special import ndtr

from probdet.partner.map_cells import Cells
from probdet.partner.model import FACE, FUNCTIONS, SOUND, SPEECH, TACTILE, Events, EvidenceParams, SensorModel
from probdet.partner.rates import attention_window_s, roll_sectors

__all__ = [
    "GridContext",
    "GridState",
    "make_context",
    "initial_state",
    "advance",
    "components",
    "report_mass",
    "report_masses",
    "face_free_space",
    "face_free_spaces",
    "update",
    "update_frame",
    "occupancy",
    "window_s",
    "smooth_sectors",
]


@dataclass(frozen=True, slots=True)
class GridContext:
    """Everything fixed during a run, precomputed per cell.

    Attributes
    ----------
    coverage : ndarray, shape (4, B, S)
        Fraction of each cell's floor area inside each function's effective area.
    hit, free, tau_s, clamp_min, clamp_max, reset_mass : ndarray, shape (4,)
        The per-function inverse sensor model (:class:`~probdet.partner.model.EvidenceFunction`).
    prior_log_odds : float
    proximity : ndarray, shape (B,)
        ``proximity_gain * exp(-band middle / proximity_scale_m)``.
    comfort_bands : ndarray of bool, shape (B,)
        Bands starting within ``comfort_reach_m``: where a toucher or speaker may stand.
    speech_bands, sound_bands : ndarray of bool, shape (B,)
        Bands the speech and sound functions cover: where engagement from them is credited.
    nominal_rate : ndarray, shape (4,)
        Each function's ``report_rate_hz`` (the starting estimate of its report rate).
    sound_band_weight : ndarray, shape (B,)
        How a bearing-only sound report spreads over the bands (radial length heard; sums to 1).
    """

    cells: Cells
    model: SensorModel
    coverage: np.ndarray
    hit: np.ndarray
    free: np.ndarray
    tau_s: np.ndarray
    clamp_min: np.ndarray
    clamp_max: np.ndarray
    reset_mass: np.ndarray
    prior_log_odds: float
    proximity: np.ndarray
    comfort_bands: np.ndarray
    speech_bands: np.ndarray
    sound_bands: np.ndarray
    nominal_rate: np.ndarray
    sound_band_weight: np.ndarray


@dataclass(frozen=True, slots=True)
class GridState:
    """The grid at time ``t_s``; every per-cell array has shape (B, S) unless stated.

    Attributes
    ----------
    t_s : float
    L : ndarray, shape (4, B, S)
        Per-function log-odds gathered from reports (0 = the prior), before silence.
    last_report_s : ndarray, shape (4, B, S) [s]
        When each function last reported each cell (the start of the log if never).
    engagement, comfort : ndarray
        Signed attitude evidences, in [0, 1] and [-1, 1].
    sound_memory : ndarray, shape (S,)
        Recent sound-localisation bearings (sector mass, decaying with ``speech_sound_window_s``).
    face_sums : ndarray, shape (2, 4, B, S)
        Decaying sums of the face reports' mass, mass x cos(bearing), mass x sin(bearing) and
        mass x range per cell, over ``position_tau_s`` ([0], fast) and ``settle_tau_s`` ([1],
        slow): the partner's position estimate, and the attention.
    gaze : ndarray, shape (B, S)
        Decaying sum of the face reports' mass per cell over the attention window (``attention_reports``
        expected faces of a person facing the robot at the estimated rate): the attention.
    rate_hz : ndarray, shape (4,)
        The running estimate of each function's report rate for a present person [Hz] (face, sound).
    """

    t_s: float
    L: np.ndarray
    last_report_s: np.ndarray
    engagement: np.ndarray
    comfort: np.ndarray
    sound_memory: np.ndarray
    face_sums: np.ndarray
    gaze: np.ndarray
    rate_hz: np.ndarray


def make_context(cells: Cells, model: SensorModel) -> GridContext:
    """Precompute the per-cell constants of a run."""
    ev: EvidenceParams = model.evidence
    B, S = cells.shape
    cov = np.stack([np.broadcast_to(cells.band_coverage(f.range_m)[:, None], (B, S)) for f in model.functions])
    per = [ev.functions.by_index(k) for k in range(len(FUNCTIONS))]
    e = np.asarray(cells.band_edges_m)
    radial = np.clip(np.minimum(e[1:], model.functions.sound.range_m) - e[:-1], 0.0, None)
    return GridContext(
        cells=cells,
        model=model,
        coverage=np.ascontiguousarray(cov),
        hit=np.array([f.hit_log_odds for f in per]),
        free=np.array([f.free_log_odds for f in per]),
        reset_mass=np.array([f.reset_mass for f in per]),
        tau_s=np.array([f.tau_s for f in per]),
        clamp_min=np.array([f.clamp_min for f in per]),
        clamp_max=np.array([f.clamp_max for f in per]),
        prior_log_odds=math.log(ev.prior_prob / (1.0 - ev.prior_prob)),
        proximity=ev.proximity_gain * np.exp(-cells.band_mid_m / ev.proximity_scale_m),
        comfort_bands=e[:-1] < ev.comfort_reach_m,
        speech_bands=cov[SPEECH, :, 0] > 0,
        sound_bands=cov[SOUND, :, 0] > 0,
        nominal_rate=np.array([f.report_rate_hz for f in per]),
        sound_band_weight=radial / radial.sum(),
    )


def initial_state(ctx: GridContext) -> GridState:
    """The grid at t = 0: every cell at the prior, no attitudes."""
    B, S = ctx.cells.shape
    z = np.zeros((B, S))
    return GridState(
        t_s=0.0,
        L=np.zeros((len(FUNCTIONS), B, S)),
        last_report_s=np.zeros((len(FUNCTIONS), B, S)),
        engagement=z,
        comfort=z,
        sound_memory=np.zeros(S),
        face_sums=np.zeros((2, 4, B, S)),
        gaze=z,
        rate_hz=ctx.nominal_rate.copy(),
    )


def advance(state: GridState, t_s: float, ctx: GridContext) -> GridState:
    """The grid at ``t_s >= state.t_s``: report evidence and attitudes relax toward the prior.

    ``L <- L exp(-dt / tau)`` per function (exact for any cutting of the interval); silence is
    not stored but computed from ``last_report_s`` when the grid is read (:func:`components`).

    Examples
    --------
    >>> ctx = make_context(Cells.default(), SensorModel())
    >>> s = initial_state(ctx)
    >>> s = replace(s, L=s.L + 2.0)
    >>> s2 = advance(s, 4.0, ctx)   # tactile: tau 6 s -> 2 exp(-4 / 6)
    >>> round(float(s2.L[0, 0, 0]), 9) == round(2.0 * math.exp(-4.0 / 6.0), 9)
    True
    """
    dt = float(t_s) - state.t_s
    if dt <= 0:
        return state
    ev = ctx.model.evidence
    L = state.L * np.exp(-dt / ctx.tau_s)[:, None, None]
    de = math.exp(-dt / ev.engagement_tau_s)
    dc = math.exp(-dt / ev.comfort_tau_s)
    ds = math.exp(-dt / ev.speech_sound_window_s)
    dp = np.exp(-dt / np.array([ev.position_tau_s, ev.settle_tau_s]))[:, None, None, None]
    return GridState(
        t_s=float(t_s),
        L=L,
        last_report_s=state.last_report_s,
        engagement=state.engagement * de,
        comfort=state.comfort * dc,
        sound_memory=state.sound_memory * ds,
        face_sums=state.face_sums * dp,
        gaze=state.gaze * math.exp(-dt / window_s(state, ctx)),
        rate_hz=state.rate_hz,
    )


def components(state: GridState, ctx: GridContext) -> np.ndarray:
    """(4, B, S) each function's log-odds contribution now: reports minus silence, clamped."""
    fs = ctx.model.evidence.functions
    dt = state.t_s - state.last_report_s
    sil = np.stack([fs.by_index(k).silence(dt[k], state.rate_hz[k]) for k in range(len(FUNCTIONS))])
    return np.clip(state.L - ctx.coverage * sil, ctx.clamp_min[:, None, None], ctx.clamp_max[:, None, None])


def report_masses(function: np.ndarray, bearing_rad: np.ndarray, range_m: np.ndarray, ctx: GridContext) -> np.ndarray:
    """(M, B, S) probability mass of each report's position in each cell (the localisation error).

    face: bearing and range Gaussians (sigma_r grows with range); sound: the bearing Gaussian
    spread over the bands by the radial length heard; tactile: the touched direction (the
    sensor model's bearing sigma) in the intimate band; speech: uniform over its area.

    Parameters
    ----------
    function : ndarray of int, shape (M,)
        Index into :data:`FUNCTIONS` of each report.
    bearing_rad, range_m : ndarray, shape (M,)
        The reports' bearings [rad] and ranges [m]; NaN where the function does not measure them.
    """
    cells, fs = ctx.cells, ctx.model.functions
    k = np.asarray(function, dtype=int)
    b = np.asarray(bearing_rad, dtype=float)
    r = np.asarray(range_m, dtype=float)
    out = np.empty((k.size, *cells.shape))
    speech = k == SPEECH
    if speech.any():
        c = ctx.coverage[SPEECH]
        out[speech] = c / c.sum()
    located = ~speech
    if located.any():
        kl = k[located]
        sigma = np.array([fs.by_index(j).bearing_sigma_rad for j in range(len(FUNCTIONS))])[kl]
        sec = cells.sector_mass(b[located], sigma)
        band = np.zeros((kl.size, cells.n_bands))
        face = kl == FACE
        if face.any():
            rf = r[located][face]
            band[face] = cells.band_mass(rf, fs.face.range_sigma_total(rf))
        band[kl == SOUND] = ctx.sound_band_weight
        band[kl == TACTILE, 0] = 1.0
        out[located] = band[:, :, None] * sec[:, None, :]
    return out


def report_mass(k: int, bearing_rad: float, range_m: float, ctx: GridContext) -> np.ndarray:
    """(B, S) :func:`report_masses` of one report of function ``k``."""
    return report_masses(np.array([k]), np.array([bearing_rad]), np.array([range_m]), ctx)[0]


def _responsibility(
    state: GridState, likelihood_s: np.ndarray, ctx: GridContext, bands: np.ndarray | None = None
) -> np.ndarray:
    """(..., S) posterior share of a stimulus per sector: who, in reach, touched or spoke.

    Each sector's odds are those of its most likely occupied cell within ``comfort_reach_m``
    (the person may stand at a band edge); times the stimulus's likelihood ``likelihood_s``
    (..., S), summing to 1 over the sectors; a "somebody else" hypothesis (a false alarm, a
    person we have not located) at the prior odds takes the rest, so a stimulus near nobody we
    know credits nobody in particular.
    """
    odds = np.exp(_total_log_odds(state, ctx))[ctx.comfort_bands if bands is None else bands].max(axis=0)
    w = odds * likelihood_s
    return w / (w.sum(axis=-1, keepdims=True) + math.exp(ctx.prior_log_odds))


def face_free_spaces(bearing_rad: np.ndarray, range_m: np.ndarray, ctx: GridContext) -> np.ndarray:
    """(M, B, S) probability that each cell lies on the line of sight in front of each face report.

    Parameters
    ----------
    bearing_rad, range_m : ndarray, shape (M,)
        The face reports' bearings [rad] (robot frame) and ranges [m].
    ctx : GridContext

    Returns
    -------
    ndarray, shape (M, B, S)
        The sector mass of the face's bearing times the probability that the band lies before the
        body (its far edge nearer than the range less ``free_margin_m``) [1].
    """
    cells, f = ctx.cells, ctx.model.functions.face
    b = np.asarray(bearing_rad, dtype=float)
    r = np.asarray(range_m, dtype=float)[:, None]
    sec = cells.sector_mass(b, f.bearing_sigma_rad)
    far_edge = np.asarray(cells.band_edges_m[1:], dtype=float)[None, :]
    margin = ctx.model.evidence.functions.face.free_margin_m
    front = ndtr((r - margin - far_edge) / f.range_sigma_total(r))  # P(band before the body)
    return front[:, :, None] * sec[:, None, :]


def face_free_space(bearing_rad: float, range_m: float, ctx: GridContext) -> np.ndarray:
    """(B, S) :func:`face_free_spaces` of one face report."""
    return face_free_spaces(np.array([bearing_rad]), np.array([range_m]), ctx)[0]


def update_frame(
    state: GridState,
    events: Events,
    start: int,
    stop: int,
    ctx: GridContext,
    masses: tuple[np.ndarray, np.ndarray] | None = None,
) -> tuple[GridState, dict[str, np.ndarray]]:
    """The grid after the events ``start:stop``, one frame: reports of one time, ``state.t_s``.

    Call :func:`advance` to the frame's time first. The frame's reports are simultaneous and
    are taken together, function by function in :data:`FUNCTIONS` order (so that whom a touch
    or a word is credited to sees the frame's reports before it, whatever the order of the
    log): per function, each cell first forgets the share ``prod(1 - w)`` of its negative
    evidence that the reports hold, then gains the sum of their log-odds, then is clamped
    once; attitudes add the sum of the reports' deposits and are clamped once. A frame of one
    report is the report-by-report update; several reports of one function in one cell give
    the same result as one after the other unless the clamp binds in between. The work is
    vectorised over the frame's reports and the cells and does not depend on the history.

    ``masses``, when given, holds the frame's :func:`report_masses` and face :func:`face_free_spaces` (M, B, S) each
    (zero rows for other functions), computed beforehand for many frames at once
    (:class:`~probdet.partner.report_geometry.ReportGeometry`); they depend on the reports alone.

    Returns the new state and the deposits of each report, for ``explain``: ``"L"`` (M, B, S)
    the log-odds added to its function, ``"comfort"`` and ``"engagement"`` (M, B, S).
    """
    ev = ctx.model.evidence
    k = np.asarray(events.function[start:stop], dtype=int)
    b = np.asarray(events.bearing_rad[start:stop], dtype=float)
    r = np.asarray(events.range_m[start:stop], dtype=float)
    stim = np.asarray(events.stimulus[start:stop])
    w = report_masses(k, b, r, ctx) if masses is None else masses[0]
    hit = ctx.hit.copy()  # a face's weight: one nominal second of faces, whatever the estimated rate
    if ctx.nominal_rate[FACE] > 0:
        hit[FACE] *= float(np.clip(ctx.nominal_rate[FACE] / state.rate_hz[FACE], 0.5, 3.0))
    dL = np.log1p(np.expm1(hit[k])[:, None, None] * w)
    present = k if k.size == 1 else np.unique(k)  # the frame's functions, in FUNCTIONS order
    face = k == FACE
    if ctx.free[FACE] > 0 and face.any():
        free = face_free_spaces(b[face], r[face], ctx) if masses is None else masses[1][face]
        dL[face] = dL[face] - ctx.free[FACE] * free
    dep_comfort, dep_engagement = np.zeros_like(w), np.zeros_like(w)
    # L and last are this frame's own copies, filled function by function; the state that credits an
    # attitude sees the functions before it (and its own), as taking the functions one after another does
    L, last = state.L.copy(), state.last_report_s.copy()
    seen = replace(state, L=L, last_report_s=last)
    face_sums, gaze, sound_memory = state.face_sums, state.gaze, state.sound_memory
    engagement, comfort = state.engagement, state.comfort
    for f in present.tolist():
        sel = face if f == FACE else k == f
        one = sel.size == 1
        wf = w if one else w[sel]
        # negative evidence (free space) says a cell was empty; a report there says somebody has
        # stepped in since: the reports' share of the cell's past emptiness is forgotten first
        keep = np.prod(1.0 - wf, axis=0)
        L[f] = np.clip(np.where(L[f] < 0, L[f] * keep, L[f]) + dL[sel].sum(axis=0), ctx.clamp_min[f], ctx.clamp_max[f])
        last[f] = np.where((wf >= ctx.reset_mass[f]).any(axis=0), state.t_s, last[f])
        if f == FACE:
            c, s = np.cos(b[sel])[:, None, None], np.sin(b[sel])[:, None, None]
            sums = np.stack([wf, wf * c, wf * s, wf * r[sel][:, None, None]], axis=1).sum(axis=0)
            face_sums, gaze = state.face_sums + sums[None], state.gaze + wf.sum(axis=0)
        elif f == SOUND:
            heard = wf.sum(axis=1)  # (M, S) the reports' sector masses
            sound_memory = state.sound_memory + heard.sum(axis=0)
            if ev.sound_engagement_gain > 0:  # a voice: engagement of whoever stands in its sector
                share = _responsibility(seen, heard.sum(axis=0) / max(heard.sum(), 1e-12), ctx, ctx.sound_bands)
                g = ev.sound_engagement_gain * sel.sum() / max(float(state.rate_hz[SOUND]), 1e-6)
                d = g * (ctx.sound_bands[:, None] * share[None, :])
                idx = np.flatnonzero(sel)
                dep_engagement[idx] = d / idx.size
                engagement = np.clip(engagement + d, 0.0, 1.0)
        elif f == SPEECH:
            lik = 0.05 + state.sound_memory  # the voice's direction, from sound localisation
            share = _responsibility(seen, lik / lik.sum(), ctx, ctx.speech_bands)
            d = ev.engagement_gain * (ctx.speech_bands[:, None] * share[None, :])
            idx = np.flatnonzero(sel)
            dep_engagement[idx] = d
            engagement = np.clip(engagement + dep_engagement[idx].sum(axis=0), 0.0, 1.0)
        elif f == TACTILE:
            idx = np.flatnonzero(sel & (stim != 0))
            if idx.size:
                share = _responsibility(seen, w[idx].sum(axis=1), ctx)  # the touched side
                gain = (stim[idx] * ev.comfort_gain)[:, None, None]
                d = np.broadcast_to(gain * share[:, None, :], (idx.size, *ctx.cells.shape))  # every band
                dep_comfort[idx] = d
                comfort = np.clip(comfort + d.sum(axis=0), -1.0, 1.0)
    kw = {"engagement": engagement, "comfort": comfort, "sound_memory": sound_memory, "gaze": gaze}
    new = replace(seen, face_sums=face_sums, **kw)
    return new, {"L": dL, "comfort": dep_comfort, "engagement": dep_engagement}


def update(state: GridState, events: Events, i: int, ctx: GridContext) -> tuple[GridState, dict[str, np.ndarray]]:
    """The grid after event ``i`` alone (call :func:`advance` to its time first): a frame of one report.

    Returns the new state and the deposits of the event, for ``explain``: ``"L"`` (B, S) the
    log-odds added to its function, ``"comfort"`` and ``"engagement"`` (B, S).
    """
    new, dep = update_frame(state, events, i, i + 1, ctx)
    return new, {key: v[0] for key, v in dep.items()}


def _total_log_odds(state: GridState, ctx: GridContext) -> np.ndarray:
    ev = ctx.model.evidence
    return np.clip(ctx.prior_log_odds + components(state, ctx).sum(axis=0), ev.log_odds_min, ev.log_odds_max)


def occupancy(state: GridState, ctx: GridContext) -> np.ndarray:
    """(B, S) probability that a person is in each cell."""
    return 1.0 / (1.0 + np.exp(-_total_log_odds(state, ctx)))


def smooth_sectors(x: np.ndarray) -> np.ndarray:
    """(..., S) ``x`` plus half of each sector's two neighbours (sectors wrap)."""
    return x + 0.5 * (roll_sectors(x, 1) + roll_sectors(x, -1))


def window_s(state: GridState, ctx: GridContext) -> float:
    """The attention window [s]: ``attention_reports`` faces at the estimated face rate, within its bounds."""
    ev = ctx.model.evidence
    return attention_window_s(
        float(state.rate_hz[FACE]), ev.attention_reports, ev.attention_window_min_s, ev.attention_window_max_s
    )
