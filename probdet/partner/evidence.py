"""Our decaying evidence grid on the friendliness-map cells (DESIGN.md; docs/partner.md).

Each cell holds the log-odds that a person is there, one contribution per function, each
with its own time constant (this replaces eq. 1's damping):

- a report raises the cells its localisation error covers: a cell holding probability mass
  ``w`` of the report's position gains ``log(1 + (exp(hit) - 1) w)`` (face: bearing and range
  Gaussians; sound: a bearing Gaussian spread over the bands it hears; touch: the touched
  sensor's direction in the intimate band; speech: its whole area);
- a face report also lowers the cells in front of it on its line of sight (free space, as a
  range sensor's inverse model does), so a person who steps back leaves the nearer cell;
- these contributions relax toward the prior, ``L <- L exp(-dt / tau)``;
- silence lowers each cell a function covers, by a closed form of the time since the last
  report there (:meth:`~probdet.partner.model.EvidenceFunction.silence`): fast at first (a
  visible person would have been reported), slowly later (the person may have turned away);
- each function's total and the cell's total (prior plus the four) are clamped.

Attitudes are separate signed evidences: a touch adds ``+-comfort_gain`` and recognised
speech ``engagement_gain``, shared among the sectors by the posterior responsibility of each
cell for the stimulus (occupancy odds times the stimulus's own likelihood: the touched side,
or the bearings sound localisation heard during the last seconds, against an unlocated
source at the prior odds). That is a soft eq. 3. Attitudes belong to a person, who may step
back after a pat: they are credited to every band within ``comfort_reach_m`` of the sector,
and smoothed over neighbouring sectors when read.

Friendliness ``F = p (W_L (proximity + engagement) + W_C comfort)``; the partner is the cell
of highest ``F`` with hysteresis (keep the current cell while it stays above
``release_threshold`` and no cell beats it by ``switch_margin``) and nobody below
``nobody_threshold``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
from scipy.special import ndtr

from probdet.partner.cells import Cells
from probdet.partner.model import (
    FACE,
    FUNCTIONS,
    SOUND,
    SPEECH,
    TACTILE,
    Events,
    EvidenceParams,
    PartnerTrack,
    SensorModel,
)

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
    "choose",
    "run_evidence",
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
    face_w, face_cos, face_sin, face_r : ndarray
        Sums of face reports' mass, bearing and range per cell (the partner's position
        estimate); mass and range decay with ``position_tau_s``, bearing with ``bearing_tau_s``.
    """

    t_s: float
    L: np.ndarray
    last_report_s: np.ndarray
    engagement: np.ndarray
    comfort: np.ndarray
    sound_memory: np.ndarray
    face_w: np.ndarray
    face_cos: np.ndarray
    face_sin: np.ndarray
    face_r: np.ndarray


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
        face_w=z,
        face_cos=z,
        face_sin=z,
        face_r=z,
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
    df = math.exp(-dt / ev.position_tau_s)
    db = math.exp(-dt / ev.bearing_tau_s)
    return replace(
        state,
        t_s=float(t_s),
        L=L,
        engagement=state.engagement * de,
        comfort=state.comfort * dc,
        sound_memory=state.sound_memory * ds,
        face_w=state.face_w * df,
        face_cos=state.face_cos * db,
        face_sin=state.face_sin * db,
        face_r=state.face_r * df,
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
    L[k] = np.clip(L[k] + dL, ctx.clamp_min[k], ctx.clamp_max[k])
    last = state.last_report_s.copy()
    last[k] = np.where(w >= ctx.reset_mass[k], state.t_s, last[k])
    new = replace(state, L=L, last_report_s=last)
    zero = np.zeros_like(w)
    dep = {"L": dL, "comfort": zero, "engagement": zero}
    if k == FACE:
        new = replace(
            new,
            face_w=state.face_w + w,
            face_cos=state.face_cos + w * math.cos(b),
            face_sin=state.face_sin + w * math.sin(b),
            face_r=state.face_r + w * r,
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


def _smooth_sectors(x: np.ndarray) -> np.ndarray:
    return x + 0.5 * (np.roll(x, 1, axis=-1) + np.roll(x, -1, axis=-1))


def friendliness_map(state: GridState, ctx: GridContext) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """(B, S) expected friendliness ``p (W_L (proximity + engagement) + W_C comfort)`` and its terms."""
    ev = ctx.model.evidence
    p = occupancy(state, ctx)
    eng = np.clip(_smooth_sectors(state.engagement), 0.0, 1.0)
    com = np.clip(_smooth_sectors(state.comfort), -1.0, 1.0)
    F = p * (ev.W_L * (ctx.proximity[:, None] + eng) + ev.W_C * com)
    return F, {"p": p, "engagement": eng, "comfort": com}


def _near_max(x: np.ndarray) -> np.ndarray:
    """(B, S) maximum over each cell and its 8 neighbours (sectors wrap, bands do not)."""
    m = np.maximum(x, np.maximum(np.roll(x, 1, axis=1), np.roll(x, -1, axis=1)))
    out = m.copy()
    out[1:] = np.maximum(out[1:], m[:-1])
    out[:-1] = np.maximum(out[:-1], m[1:])
    return out


def choose(F: np.ndarray, p: np.ndarray, current: tuple[int, int], params: EvidenceParams) -> tuple[int, int]:
    """The partner cell with hysteresis; ``(-1, -1)`` for nobody.

    A cell qualifies when its occupancy ``p`` reaches ``min_occupancy``; the current partner
    keeps qualifying while some cell around it does (the person moved within the map's
    resolution) and its friendliness stays above ``release_threshold``, unless another cell
    beats it by ``switch_margin``; a new partner needs ``nobody_threshold``.

    Examples
    --------
    >>> F = np.zeros((4, 24)); F[1, 5] = 0.6; F[1, 6] = 0.7
    >>> p = np.ones((4, 24))
    >>> choose(F, p, (1, 5), EvidenceParams())      # 0.7 does not beat 0.6 by the 0.15 margin
    (1, 5)
    >>> choose(F, p, (-1, -1), EvidenceParams())
    (1, 6)
    >>> choose(F, 0.1 * p, (-1, -1), EvidenceParams())   # nobody is likely there
    (-1, -1)
    """
    Fq = np.where(p >= params.min_occupancy, F, -np.inf)
    flat = int(np.argmax(Fq))
    best = divmod(flat, F.shape[1])
    fb = float(Fq[best])
    if current[0] >= 0:
        fc = float(F[current])
        here = _near_max(p)[current] >= params.min_occupancy
        if here and fc >= params.release_threshold and fb < fc + params.switch_margin:
            return current
    if fb >= params.nobody_threshold:
        return int(best[0]), int(best[1])
    return -1, -1


def _explain(
    state: GridState,
    ctx: GridContext,
    t: float,
    cell: tuple[int, int],
    F: np.ndarray,
    terms: dict[str, np.ndarray],
    log: list[tuple[float, int, dict[str, np.ndarray]]],
    events: Events,
) -> str:
    ev = ctx.model.evidence
    if cell[0] < 0:
        return f"t={t:g}: nobody (highest friendliness {float(F.max()):.3f} < {ev.nobody_threshold:g})"
    b, s = cell
    C = components(state, ctx)
    comps = ", ".join(f"{FUNCTIONS[k]} {C[k, b, s]:+.2f}" for k in range(len(FUNCTIONS)))
    head = (
        f"t={t:g}: {ctx.cells.label(b, s)} F={F[b, s]:.3f} p={terms['p'][b, s]:.2f} "
        f"(log-odds {comps}) proximity {ctx.proximity[b]:.2f} engagement {terms['engagement'][b, s]:.2f} "
        f"comfort {terms['comfort'][b, s]:+.2f}"
    )
    contrib = []
    for t_e, i, dep in log:
        k = int(events.function[i])
        age = t - t_e
        if age > 3.0 * max(float(ctx.tau_s.max()), ev.comfort_tau_s, ev.engagement_tau_s):
            continue
        occ = float(dep["L"][b, s]) * math.exp(-age / ctx.tau_s[k])
        com = float(_smooth_sectors(dep["comfort"])[b, s]) * math.exp(-age / ev.comfort_tau_s)
        eng = float(_smooth_sectors(dep["engagement"])[b, s]) * math.exp(-age / ev.engagement_tau_s)
        score = abs(occ) * terms["p"][b, s] * (1 - terms["p"][b, s]) + abs(com) * ev.W_C + abs(eng) * ev.W_L
        if score > 0.01:
            what = FUNCTIONS[k]
            if k == TACTILE and events.stimulus[i]:
                what += " comfortable" if events.stimulus[i] > 0 else " uncomfortable"
            bits = (
                [f"log-odds {occ:+.2f}"]
                + ([f"comfort {com:+.2f}"] if com else [])
                + ([f"engagement {eng:+.2f}"] if eng else [])
            )
            contrib.append((score, f"{what}@{t_e:g} ({', '.join(bits)})"))
    contrib.sort(key=lambda c: -c[0])
    return head + "; events: " + ("; ".join(c[1] for c in contrib[:6]) or "none")


def _locate(
    state: GridState, cell: tuple[int, int], ctx: GridContext
) -> tuple[tuple[int, int], float, float]:
    """The partner's position from the recent face reports around ``cell``, and the cell holding it.

    The reports of the 3 x 3 cells around the chosen one are averaged with weights decaying
    with ``position_tau_s`` for the range and the longer ``bearing_tau_s`` for the bearing (a
    head sways around the feet; people mostly step toward and away from the robot); after a
    silence the last reports still count. The grid resolves which person, the reports where.
    The band weighs the averaged range (its random error shrinks with averaging, a person's
    face-size bias does not) against the touch evidence of the sector, since touch is always
    intimate. Without any face report there the chosen cell and its centre are returned.
    """
    cells = ctx.cells
    f = ctx.model.functions.face
    b, s = cell
    bands = slice(max(b - 1, 0), b + 2)
    secs = np.arange(s - 1, s + 2) % cells.n_sectors
    w = state.face_w[bands][:, secs].sum()
    if w < 1e-6:
        return cell, float(cells.sector_centres_rad[s]), float(cells.band_mid_m[b])
    bearing = math.atan2(state.face_sin[bands][:, secs].sum(), state.face_cos[bands][:, secs].sum())
    rng_m = float(state.face_r[bands][:, secs].sum() / w)
    ns = int(cells.sector_of(np.array([bearing]))[0])
    sigma = math.hypot(float(f.range_sigma(rng_m)) / math.sqrt(max(w, 1.0)), f.range_rel_sigma * rng_m)
    mass = cells.band_mass(np.array([rng_m]), sigma)[0]
    if mass.sum() < 1e-6:  # beyond the map
        return cell, bearing, rng_m
    touch = components(state, ctx)[TACTILE][:, ns]
    nb = int(np.argmax(np.log(mass + 1e-12) + touch))
    return (nb, ns), bearing, rng_m


def run_evidence(
    events: Events,
    cells: Cells,
    model: SensorModel,
    steps_t: np.ndarray,
    *,
    explain: bool = False,
    maps: bool = False,
) -> PartnerTrack:
    """Run the evidence grid over an event log and choose a partner at each step.

    Parameters
    ----------
    events : Events
        In time order; each step sees the events with ``t <= step``.
    steps_t : ndarray, shape (K,) [s]
        Increasing step times (``k * step_s``), all ``>= 0``.
    explain : bool
        Also return, per step, the chosen cell's evidence and the events that built it.
    maps : bool
        Also return the friendliness map of every step.

    Returns
    -------
    PartnerTrack
        The partner's bearing and range are the recent mean of the faces located around the
        chosen cell (see :func:`_locate`), and the reported cell the one holding that position;
        the cell's centre when no face was located there.
    """
    ctx = make_context(cells, model)
    state = initial_state(ctx)
    K = len(steps_t)
    out_band, out_sector = np.full(K, -1), np.full(K, -1)
    out_b, out_r, out_f = np.full(K, np.nan), np.full(K, np.nan), np.full(K, np.nan)
    notes: list[str] = []
    all_maps = np.zeros((K, *cells.shape)) if maps else None
    log: list[tuple[float, int, dict[str, np.ndarray]]] = []
    current = (-1, -1)
    i, n = 0, len(events)
    for s_i, t in enumerate(np.asarray(steps_t, dtype=float)):
        while i < n and events.t[i] <= t + 1e-9:
            state = advance(state, max(float(events.t[i]), state.t_s), ctx)
            state, dep = update(state, events, i, ctx)
            if explain:
                log.append((float(events.t[i]), i, {k: v.astype(np.float32) for k, v in dep.items()}))
            i += 1
        state = advance(state, float(t), ctx)
        F, terms = friendliness_map(state, ctx)
        if all_maps is not None:
            all_maps[s_i] = F
        current = choose(F, terms["p"], current, model.evidence)
        if current[0] >= 0:
            current, bearing, rng_m = _locate(state, current, ctx)
            b, s = current
            out_band[s_i], out_sector[s_i], out_f[s_i] = b, s, F[b, s]
            out_b[s_i], out_r[s_i] = bearing, rng_m
        if explain:
            notes.append(_explain(state, ctx, float(t), current, F, terms, log, events))
    return PartnerTrack(
        t=np.asarray(steps_t, dtype=float),
        band=out_band,
        sector=out_sector,
        bearing_rad=out_b,
        range_m=out_r,
        friendliness=out_f,
        explanations=tuple(notes) if explain else None,
        maps=all_maps,
    )
