"""Our evidence-grid partner method: choose, locate and explain on the grid of :mod:`probdet.partner.grid`.

The partner is the cell of highest expected friendliness ``F`` (see :mod:`~probdet.partner.grid`)
among the cells that probably hold somebody, with hysteresis (keep the current partner while
it stays above ``release_threshold`` and no cell beats it by ``switch_margin``) and nobody
below ``nobody_threshold``; the rules are :mod:`probdet.partner.choice`'s. The reported position,
and the cell holding it, come from the per-person position filter around the chosen cell
(:mod:`probdet.partner.track`, :func:`_locate_track`), or, without one, from the recent face
reports there (:func:`_locate`).
"""

from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, replace

import numpy as np

from probdet.partner.choice import beaten, calls, choose, choose_step, pats
from probdet.partner.grid import (
    GridContext,
    GridState,
    advance,
    components,
    initial_state,
    make_context,
    occupancy,
    report_mass,
    smooth_sectors,
    update,
    update_frame,
)
from probdet.partner.grid_readout import exposure, face_onset, friendliness_map, near_max
from probdet.partner.map_cells import Cells
from probdet.partner.model import FACE, FUNCTIONS, SOUND, TACTILE, Events, PartnerTrack, SensorModel, frames
from probdet.partner.rates import FaceRate, observed_rate, relax_rate
from probdet.partner.report_geometry import ReportGeometry
from probdet.partner.track import Tracks, constrain_reaches, empty_tracks, predict, prune, update_faces

__all__ = [
    "GridContext",
    "GridState",
    "make_context",
    "initial_state",
    "advance",
    "components",
    "report_mass",
    "update",
    "update_frame",
    "occupancy",
    "friendliness_map",
    "choose",
    "beaten",
    "choose_step",
    "pats",
    "calls",
    "update_rates",
    "run_evidence",
    "FRAME_S",
]

#: width of the grid's frames [s]: well under the period of any interaction sensor (faces at up to
#: 30 frames/s, sound scans at about 10/s), so a frame never holds two of one sensor's reports,
#: and wide enough that a log of 3,000 reports a second costs 50 frames a second
FRAME_S = 0.02


@dataclass(frozen=True, slots=True)
class _Frame:
    """What one frame deposited (``explain``): events ``start:stop`` at ``t_s``, (M, B, S) deposits."""

    t_s: float
    start: int
    stop: int
    dep: dict[str, np.ndarray]


def _explain_nobody(ctx: GridContext, t: float, F: np.ndarray, p: np.ndarray) -> str:
    """Why nobody was chosen at ``t`` [s]: the friendliest cell that qualifies (occupancy ``p`` (B, S) at least
    ``min_occupancy``) is below ``nobody_threshold``, and where the friendliest cell of all does not qualify, its
    occupancy."""
    ev = ctx.model.evidence
    ok = p >= ev.min_occupancy
    best = float(F[ok].max()) if ok.any() else -math.inf
    line = (
        f"t={t:g}: nobody (highest friendliness {best:.3f} < {ev.nobody_threshold:g})"
        if ok.any()
        else f"t={t:g}: nobody (no cell has occupancy p >= {ev.min_occupancy:g})"
    )
    top = divmod(int(np.argmax(F)), F.shape[1])
    if not ok[top] and float(F[top]) > best:
        line = line[:-1] + f"; the friendliest cell, {ctx.cells.label(*top)} F={F[top]:.3f}, has p={p[top]:.2f})"
    return line


def _explain(
    state: GridState,
    ctx: GridContext,
    t: float,
    cell: tuple[int, int],
    F: np.ndarray,
    terms: dict[str, np.ndarray],
    log: deque[_Frame],
    events: Events,
) -> str:
    ev = ctx.model.evidence
    if cell[0] < 0:
        return _explain_nobody(ctx, t, F, terms["p"])
    b, s = cell
    C = components(state, ctx)
    comps = ", ".join(f"{FUNCTIONS[k]} {C[k, b, s]:+.2f}" for k in range(len(FUNCTIONS)))
    head = (
        f"t={t:g}: {ctx.cells.label(b, s)} F={F[b, s]:.3f} p={terms['p'][b, s]:.2f} "
        f"(log-odds {comps}) proximity {ctx.proximity[b]:.2f} attention {terms['attention'][b, s]:.2f} "
        f"engagement {terms['engagement'][b, s]:.2f} "
        f"comfort {terms['comfort'][b, s]:+.2f}"
    )
    horizon_s = 3.0 * max(float(ctx.tau_s.max()), ev.comfort_tau_s, ev.engagement_tau_s)
    p = terms["p"][b, s]
    contrib = []
    for fr in log:
        age = t - fr.t_s
        if age > horizon_s:
            continue
        k = np.asarray(events.function[fr.start : fr.stop], dtype=int)
        occ = fr.dep["L"][:, b, s] * np.exp(-age / ctx.tau_s[k])
        com = smooth_sectors(fr.dep["comfort"][:, b, :])[:, s] * math.exp(-age / ev.comfort_tau_s)
        eng = smooth_sectors(fr.dep["engagement"][:, b, :])[:, s] * math.exp(-age / ev.engagement_tau_s)
        score = np.abs(occ) * p * (1 - p) + np.abs(com) * ev.W_C + np.abs(eng) * ev.W_L
        for j in np.flatnonzero(score > 0.01):
            i = fr.start + int(j)
            what = FUNCTIONS[k[j]]
            if k[j] == TACTILE and events.stimulus[i]:
                what += " comfortable" if events.stimulus[i] > 0 else " uncomfortable"
            bits = (
                [f"log-odds {occ[j]:+.2f}"]
                + ([f"comfort {com[j]:+.2f}"] if com[j] else [])
                + ([f"engagement {eng[j]:+.2f}"] if eng[j] else [])
            )
            contrib.append((float(score[j]), f"{what}@{fr.t_s:g} ({', '.join(bits)})"))
    contrib.sort(key=lambda c: -c[0])
    return head + "; events: " + ("; ".join(c[1] for c in contrib[:6]) or "none")


def _locate(
    state: GridState, cell: tuple[int, int], ctx: GridContext
) -> tuple[tuple[int, int], float, float, GridState]:
    """The partner's position from the recent face reports around ``cell``, and the cell holding it.

    The reports of the 3 x 3 cells around the chosen one are averaged twice, with weights
    decaying over ``position_tau_s`` (fast) and ``settle_tau_s`` (slow). A located head sways
    around the feet that stand in the cell: the bearing is the slow mean unless the fast one
    has moved across the ray by more than ``move_gate_m`` (a step aside: the slow sums then
    restart from the fast ones); the range is the fast mean, since people step toward and back
    from the robot. After a silence the last reports still count. The grid resolves which
    person, the reports where. The band weighs the range (its random error shrinks with
    averaging, a person's face-size bias does not) against the touch evidence of the sector,
    since touch is always intimate. Without any face report there the chosen cell and its
    centre are returned. Returns the cell, bearing [rad], range [m] and the state (with the
    slow sums restarted after a step aside).
    """
    cells = ctx.cells
    ev = ctx.model.evidence
    f = ctx.model.functions.face
    b, s = cell
    bands = slice(max(b - 1, 0), b + 2)
    secs = np.arange(s - 1, s + 2) % cells.n_sectors
    sums = state.face_sums[:, :, bands][:, :, :, secs].sum(axis=(2, 3))  # (2, 4): fast, slow
    w = sums[:, 0]
    if w[0] < 1e-9 or w[1] < 1e-9:
        return cell, float(cells.sector_centres_rad[s]), float(cells.band_mid_m[b]), state
    bearing_fs = np.arctan2(sums[:, 2], sums[:, 1])
    rng_m = float(sums[0, 3] / w[0])
    across = abs(math.remainder(bearing_fs[0] - bearing_fs[1], 2 * math.pi)) * rng_m
    bearing = float(bearing_fs[1])
    if across > ev.move_gate_m:  # a step aside: restart the slow mean around the cell
        bearing = float(bearing_fs[0])
        fs = state.face_sums.copy()
        idx = np.ix_(range(4), range(bands.start, min(bands.stop, cells.n_bands)), secs)
        fs[1][idx] = fs[0][idx]
        state = replace(state, face_sums=fs)
    n = float(w[0])
    ns = int(cells.sector_of(np.array([bearing]))[0])
    sigma = math.hypot(float(f.range_sigma(rng_m)) / math.sqrt(max(n, 1.0)), f.range_rel_sigma * rng_m)
    mass = cells.band_mass(np.array([rng_m]), sigma)[0]
    if mass.sum() < 1e-6:  # beyond the map
        return cell, bearing, rng_m, state
    touch = components(state, ctx)[TACTILE][:, ns]
    nb = int(np.argmax(np.log(mass + 1e-12) + touch))
    return (nb, ns), bearing, rng_m, state


def _locate_track(
    tracks: Tracks, cell: tuple[int, int], ctx: GridContext
) -> tuple[tuple[int, int], float, float] | None:
    """The partner's position from the best-localised person filter around ``cell``, or None.

    The candidates are the tracks whose feet lie in the 3 x 3 cells around the chosen one;
    the one of smallest position spread (fresh and well observed) is the partner. Returns the
    cell holding its feet, their bearing [rad] and range [m].
    """
    if len(tracks) == 0:
        return None
    cells = ctx.cells
    b, r = tracks.feet()
    tb, ts = cells.cell_of(b, r)
    S = cells.n_sectors
    ds = np.minimum((ts - cell[1]) % S, (cell[1] - ts) % S)
    near = (tb >= 0) & (np.abs(tb - cell[0]) <= 1) & (ds <= 1)
    if not near.any():
        return None
    sig = np.where(near, tracks.position_sigma_m(), np.inf)
    j = int(np.argmin(sig))
    return (int(tb[j]), int(ts[j])), float(b[j]), float(r[j])


def update_rates(state: GridState, dt_s: float, ctx: GridContext, face_hz: float | None = None) -> GridState:
    """The report-rate estimates after ``dt_s`` [s] more of the log (:mod:`probdet.partner.rates`): sound's from
    the grid's sound memory, the face's ``face_hz`` (from :class:`~probdet.partner.rates.FaceRate`) unless None."""
    ev = ctx.model.evidence
    r = state.rate_hz.copy()
    seen = observed_rate(state.sound_memory, ev.speech_sound_window_s, sectors_only=True)
    if ctx.nominal_rate[SOUND] > 0:
        r[SOUND] = relax_rate(float(r[SOUND]), seen, dt_s, ev.rate_tau_s, ev.min_rate_hz)
    if face_hz is not None:
        r[FACE] = max(float(face_hz), ev.min_rate_hz)
    return replace(state, rate_hz=r)


def run_evidence(
    events: Events,
    cells: Cells,
    model: SensorModel,
    steps_t: np.ndarray,
    *,
    explain: bool = False,
    maps: bool = False,
    frame_s: float = FRAME_S,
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
    frame_s : float
        Width [s] of the grid's frames: the reports of one frame (:func:`frames` slots of this
        width, never across a step) are taken together at the time of the frame's last report,
        so that the work per report stays constant however dense the log. 0 takes only reports
        of equal time stamps together.

    Returns
    -------
    PartnerTrack
        The partner's bearing and range are the feet of the best-localised person filter around
        the chosen cell (see :func:`_locate_track`), else the recent mean of the faces located
        there (see :func:`_locate`), and the reported cell the one holding that position; the
        cell's centre when no face was located there.
    """
    ctx = make_context(cells, model)
    state = initial_state(ctx)
    K = len(steps_t)
    out_band, out_sector = np.full(K, -1), np.full(K, -1)
    out_b, out_r, out_f = np.full(K, np.nan), np.full(K, np.nan), np.full(K, np.nan)
    notes: list[str] = []
    all_maps = np.zeros((K, *cells.shape)) if maps else None
    log: deque[_Frame] = deque()
    horizon_s = 3.0 * max(float(ctx.tau_s.max()), model.evidence.comfort_tau_s, model.evidence.engagement_tau_s)
    current = (-1, -1)
    tracks = empty_tracks()
    pd0 = model.evidence.face_found_prior  # until the log tells the detection probability
    face_rate = FaceRate(float(ctx.nominal_rate[FACE]) * pd0 / model.functions.face.detection_prob, pd0)
    steps = np.asarray(steps_t, dtype=float)
    starts, stops = frames(events, window_s=frame_s, steps_t=steps)
    frame_t = events.t[stops - 1] if len(stops) else np.zeros(0)  # a frame's time: its last report's
    step_frames = np.searchsorted(frame_t, steps + 1e-9, side="right")  # frames seen by each step
    geometry = ReportGeometry(events, ctx)  # report masses, a block of the log at a time
    onset = np.full(cells.shape, np.inf)  # when the current spell of faces around each cell began
    t_prev = 0.0
    f = 0
    last_call = np.full(cells.shape, -np.inf)  # when somebody in each cell last called (a call act)
    prev_terms, t_prev_call = None, 0.0
    beaten_since = math.inf  # since when the current partner has been beaten by another cell, without a break
    for s_i, t in enumerate(steps):
        while f < step_frames[s_i]:
            a, e = int(starts[f]), int(stops[f])
            f += 1
            state = advance(state, max(float(frame_t[f - 1]), state.t_s), ctx)
            state, dep = update_frame(state, events, a, e, ctx, geometry.rows(a, e))
            kf = events.function[a:e]
            touch, face = kf == TACTILE, kf == FACE
            if touch.any() or face.any():
                tracks = predict(tracks, state.t_s, model)
                if touch.any():
                    tracks, _ = constrain_reaches(tracks, events.bearing_rad[a:e][touch], model)
                if face.any():
                    before, n_old = tracks.last_s, len(tracks)
                    tracks, take = update_faces(tracks, events.bearing_rad[a:e][face], events.range_m[a:e][face], model)
                    old = take[take < n_old]
                    face_rate.add_frame(state.t_s, state.t_s - before[old])
            if explain:
                log.append(_Frame(float(frame_t[f - 1]), a, e, {k: v.astype(np.float32) for k, v in dep.items()}))
        state = advance(state, float(t), ctx)
        state = update_rates(state, float(t) - (float(steps[s_i - 1]) if s_i else 0.0), ctx, face_rate.rate_hz())
        tracks = prune(predict(tracks, float(t), model), model)
        onset = face_onset(state, ctx, onset, t_prev)
        t_prev = float(t)
        F, terms = friendliness_map(state, ctx, exposure(state, ctx, onset))
        if all_maps is not None:
            all_maps[s_i] = F
        seen = near_max(state.last_report_s[FACE]) > t_prev_call
        patted = pats(terms, prev_terms, float(t) - t_prev_call, model.evidence)
        last_call = calls(terms, prev_terms, seen, last_call, float(t), float(t) - t_prev_call, model.evidence)
        prev_terms, t_prev_call = terms, float(t)
        calling = last_call >= float(t) - model.evidence.call_hold_s
        step_s = float(t) - (float(steps[s_i - 1]) if s_i else 0.0)
        current, beaten_since = choose_step(
            F, terms["p"], current, model.evidence, calling, float(t), step_s, beaten_since, patted
        )
        if current[0] >= 0:
            found = _locate_track(tracks, current, ctx)
            if found is not None:
                current, bearing, rng_m = found
            else:
                current, bearing, rng_m, state = _locate(state, current, ctx)
            b, s = current
            out_band[s_i], out_sector[s_i], out_f[s_i] = b, s, F[b, s]
            out_b[s_i], out_r[s_i] = bearing, rng_m
        if explain:
            while log and float(t) - log[0].t_s > horizon_s:  # what can no longer explain anything
                log.popleft()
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
