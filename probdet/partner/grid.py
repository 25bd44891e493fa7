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
  report there (:meth:`~probdet.partner.params.EvidenceFunction.silence`): fast at first (a
  visible person would have been reported), slowly later (the person may have turned away);
- each function's total and the cell's total (prior plus the four) are clamped.

Attitudes are separate signed evidences: a touch adds ``+-comfort_gain`` and recognised
speech ``engagement_gain``, shared among the sectors by the posterior responsibility of each
cell for the stimulus (occupancy odds times the stimulus's own likelihood: the touched side,
or the bearings sound localisation heard during the last seconds, against an unlocated
source at the prior odds). That is a soft eq. 3. Attitudes belong to a person, who may step
back after a pat: they are credited to every band within ``comfort_reach_m`` of the sector,
and smoothed over neighbouring sectors when read. Friendliness is
``F = p (W_L (proximity + engagement) + W_C comfort)``.

The grid is a value: :func:`advance` and :func:`update` return new states.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.special import ndtr

from probdet.partner.cells import Cells
from probdet.partner.model import FACE, FUNCTIONS, SOUND, SPEECH, TACTILE, Events, EvidenceParams, SensorModel

__all__ = [
    "GridContext",
    "GridState",
    "make_context",
    "initial_state",
    "advance",
    "components",
    "report_mass",
    "update",
    "occupancy",
    "friendliness_map",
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
        Bands starting within ``comfort_reach_m``.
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
        slow): the partner's position estimate.
    """

    t_s: float
    L: np.ndarray
    last_report_s: np.ndarray
    engagement: np.ndarray
    comfort: np.ndarray
    sound_memory: np.ndarray
    face_sums: np.ndarray


def make_context(cells: Cells, model: SensorModel) -> GridContext:
    """Precompute the per-cell constants of a run."""
    ev: EvidenceParams = model.evidence
    B, S = cells.shape
    cov = np.stack(
        [np.broadcast_to(cells.band_coverage(f.range_m)[:, None], (B, S)) for f in model.functions]
    )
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
    return replace(
        state,
        t_s=float(t_s),
        L=L,
        engagement=state.engagement * de,
        comfort=state.comfort * dc,
        sound_memory=state.sound_memory * ds,
        face_sums=state.face_sums * dp,
    )


def components(state: GridState, ctx: GridContext) -> np.ndarray:
    """(4, B, S) each function's log-odds contribution now: reports minus silence, clamped."""
    fs = ctx.model.evidence.functions
    dt = state.t_s - state.last_report_s
    sil = np.stack([fs.by_index(k).silence(dt[k]) for k in range(len(FUNCTIONS))])
    return np.clip(state.L - ctx.coverage * sil, ctx.clamp_min[:, None, None], ctx.clamp_max[:, None, None])


def report_mass(k: int, bearing_rad: float, range_m: float, ctx: GridContext) -> np.ndarray:
    """(B, S) probability mass of one report's position in each cell (the localisation error).

    face: bearing and range Gaussians (sigma_r grows with range); sound: the bearing Gaussian
    spread over the bands by the radial length heard; tactile: the touched direction (the
    sensor model's bearing sigma) in the intimate band; speech: uniform over its area.
    """
    cells, f = ctx.cells, ctx.model.functions.by_index(k)
    B, S = cells.shape
    if k == SPEECH:
        c = ctx.coverage[SPEECH]
        return c / c.sum()
    sec = cells.sector_mass(np.array([bearing_rad]), f.bearing_sigma_rad)[0]
    if k == FACE:
        band = cells.band_mass(np.array([range_m]), f.range_sigma_total(range_m))[0]
    elif k == SOUND:
        band = ctx.sound_band_weight
    else:  # TACTILE
        band = np.zeros(B)
        band[0] = 1.0
    return band[:, None] * sec[None, :]


def _responsibility(state: GridState, likelihood_s: np.ndarray, ctx: GridContext) -> np.ndarray:
    """(S,) posterior share of a stimulus per sector: who, in reach, touched or spoke.

    Each sector's odds are those of its most likely occupied cell within ``comfort_reach_m``
    (the person may stand at a band edge); times the stimulus's likelihood ``likelihood_s``
    (S,), summing to 1; a "somebody else" hypothesis (a false alarm, a person we have not
    located) at the prior odds takes the rest, so a stimulus near nobody we know credits
    nobody in particular.
    """
    odds = np.exp(_total_log_odds(state, ctx))[ctx.comfort_bands].max(axis=0)
    w = odds * likelihood_s
    return w / (w.sum() + math.exp(ctx.prior_log_odds))


def _free_space(bearing_rad: float, range_m: float, ctx: GridContext) -> np.ndarray:
    """(B, S) probability that each cell lies on the line of sight in front of a face report."""
    cells, f = ctx.cells, ctx.model.functions.face
    sec = cells.sector_mass(np.array([bearing_rad]), f.bearing_sigma_rad)[0]
    far_edge = np.asarray(cells.band_edges_m[1:], dtype=float)
    margin = ctx.model.evidence.functions.face.free_margin_m
    front = ndtr((range_m - margin - far_edge) / f.range_sigma_total(range_m))  # P(band before the body)
    return front[:, None] * sec[None, :]


def update(
    state: GridState, events: Events, i: int, ctx: GridContext
) -> tuple[GridState, dict[str, np.ndarray]]:
    """The grid after event ``i`` (call :func:`advance` to its time first).

    Returns the new state and the deposits of the event, for ``explain``: ``"L"`` (B, S) the
    log-odds added to its function, ``"comfort"`` and ``"engagement"`` (B, S).
    """
    k = int(events.function[i])
    ev = ctx.model.evidence
    b, r = float(events.bearing_rad[i]), float(events.range_m[i])
    w = report_mass(k, b, r, ctx)
    dL = np.log1p(math.expm1(ctx.hit[k]) * w)
    if k == FACE and ctx.free[FACE] > 0:
        dL = dL - ctx.free[FACE] * _free_space(b, r, ctx)
    L = state.L.copy()
    # negative evidence (free space) says a cell was empty; a report there says somebody has
    # stepped in since: the report's share of the cell's past emptiness is forgotten first
    L[k] = np.clip(np.where(L[k] < 0, L[k] * (1.0 - w), L[k]) + dL, ctx.clamp_min[k], ctx.clamp_max[k])
    last = state.last_report_s.copy()
    last[k] = np.where(w >= ctx.reset_mass[k], state.t_s, last[k])
    new = replace(state, L=L, last_report_s=last)
    zero = np.zeros_like(w)
    dep = {"L": dL, "comfort": zero, "engagement": zero}
    if k == FACE:
        new = replace(
            new,
            face_sums=state.face_sums + np.stack([w, w * math.cos(b), w * math.sin(b), w * r])[None],
        )
    elif k == SOUND:
        new = replace(new, sound_memory=state.sound_memory + w.sum(axis=0))
    elif k == SPEECH:
        lik = 0.05 + state.sound_memory  # the voice's direction, from sound localisation
        share = _responsibility(new, lik / lik.sum(), ctx)
        d = ev.engagement_gain * (ctx.comfort_bands[:, None] * share[None, :])
        new = replace(new, engagement=np.clip(state.engagement + d, 0.0, 1.0))
        dep["engagement"] = d
    elif k == TACTILE and events.stimulus[i] != 0:
        share = _responsibility(new, w.sum(axis=0), ctx)  # the touched side
        d = float(events.stimulus[i]) * ev.comfort_gain * (ctx.comfort_bands[:, None] * share[None, :])
        new = replace(new, comfort=np.clip(state.comfort + d, -1.0, 1.0))
        dep["comfort"] = d
    return new, dep


def _total_log_odds(state: GridState, ctx: GridContext) -> np.ndarray:
    ev = ctx.model.evidence
    return np.clip(ctx.prior_log_odds + components(state, ctx).sum(axis=0), ev.log_odds_min, ev.log_odds_max)


def occupancy(state: GridState, ctx: GridContext) -> np.ndarray:
    """(B, S) probability that a person is in each cell."""
    return 1.0 / (1.0 + np.exp(-_total_log_odds(state, ctx)))


def smooth_sectors(x: np.ndarray) -> np.ndarray:
    """(..., S) ``x`` plus half of each sector's two neighbours (sectors wrap)."""
    return x + 0.5 * (np.roll(x, 1, axis=-1) + np.roll(x, -1, axis=-1))


def friendliness_map(state: GridState, ctx: GridContext) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """(B, S) expected friendliness ``p (W_L (proximity + engagement) + W_C comfort)`` and its terms."""
    ev = ctx.model.evidence
    p = occupancy(state, ctx)
    eng = np.clip(smooth_sectors(state.engagement), 0.0, 1.0)
    com = np.clip(smooth_sectors(state.comfort), -1.0, 1.0)
    F = p * (ev.W_L * (ctx.proximity[:, None] + eng) + ev.W_C * com)
    return F, {"p": p, "engagement": eng, "comfort": com}
