"""The paper's friendliness space map (Section 2.2, eqs. 1-5).

When function ``k`` reports at time ``t_k0`` it renews ``t_k0`` of the cells it marks; the
human existence degree (HED) of a cell is ``L_k = exp(-d_k (t - t_k0))`` (eq. 1), summed over
the functions (eq. 2). A touch is credited to the intimate cell of highest HED (eq. 3) whose
comfortable degree becomes ``C = nu exp(-d_C (t - t_C0))`` (eq. 4), and the friendliness is
``I = W_L E + W_C C`` (eq. 5). The partner is the cell of highest friendliness, or nobody when
that is below a threshold.

Which cells each report marks (the paper shows three examples in Fig. 2 but gives no rule)
is our reading, documented in docs/partner.md:

- face: the one cell holding the located face;
- sound (bearing only): the cells of its sector in every band of its effective area;
- speech (no direction): every cell of its effective area (intimate and personal);
- tactile: the intimate cells whose sector centre lies within ``tactile_half_width`` of the
  touched sensor (the touched side, Fig. 2 case 1); eq. 3 then searches those cells.

A function's effective area is the bands it covers for at least ``band_cover_fraction`` of
their radial extent, which gives Table 1 exactly for the default cells.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np

from probdet.geometry import wrap_angle_rad
from probdet.partner.map_cells import Cells
from probdet.partner.model import (
    FACE,
    FUNCTIONS,
    SOUND,
    SPEECH,
    TACTILE,
    Events,
    Functions,
    PaperMapParams,
    PartnerTrack,
    SensorModel,
    frames,
)

__all__ = [
    "PaperState",
    "function_bands",
    "hed",
    "existence",
    "touched_sector",
    "comfort_degree",
    "friendliness",
    "initial_state",
    "mark_frame",
    "mark",
    "select",
    "run_paper",
]


@dataclass(frozen=True, slots=True)
class PaperState:
    """The map's memory: when each function last marked each cell, and the last stimuli.

    Attributes
    ----------
    last_mark_s : ndarray, shape (4, B, S) [s]
        ``t_k0`` of eq. 1 per function and cell; ``-inf`` where never marked.
    stimulus_t_s : ndarray, shape (B, S) [s]
        ``t_C0`` of eq. 4 per cell; ``-inf`` where never stimulated.
    stimulus_nu : ndarray, shape (B, S)
        ``nu`` of the last stimulus (+1, -1; 0 where none).
    face_bearing_rad, face_range_m : ndarray, shape (B, S)
        The last face located in each cell (NaN where none), to report the partner's position.
    """

    last_mark_s: np.ndarray
    stimulus_t_s: np.ndarray
    stimulus_nu: np.ndarray
    face_bearing_rad: np.ndarray
    face_range_m: np.ndarray


def initial_state(cells: Cells) -> PaperState:
    """The empty map: nothing marked, no stimulus."""
    B, S = cells.shape
    return PaperState(
        last_mark_s=np.full((len(FUNCTIONS), B, S), -np.inf),
        stimulus_t_s=np.full((B, S), -np.inf),
        stimulus_nu=np.zeros((B, S)),
        face_bearing_rad=np.full((B, S), np.nan),
        face_range_m=np.full((B, S), np.nan),
    )


def function_bands(cells: Cells, functions: Functions, cover_fraction: float = 0.5) -> np.ndarray:
    """(4, B) bool: the bands in each function's effective area (paper Table 1).

    Examples
    --------
    >>> function_bands(Cells.default(), Functions()).astype(int).tolist()
    [[1, 0, 0, 0], [1, 1, 0, 0], [1, 1, 1, 0], [1, 1, 1, 1]]
    """
    return np.stack([cells.band_radial_coverage(f.range_m) >= cover_fraction - 1e-12 for f in functions])


def hed(last_mark_s: np.ndarray, t_s: float, damping_per_s: np.ndarray) -> np.ndarray:
    """(4, B, S) human existence degree per function, eq. 1: ``exp(-d_k (t - t_k0))``.

    Parameters
    ----------
    last_mark_s : ndarray, shape (4, B, S) [s]
        ``t_k0``; ``-inf`` (never marked) gives 0.
    t_s : float
        Time [s], not before any ``t_k0``.
    damping_per_s : ndarray, shape (4,) [1/s]
        ``d_k``.

    Examples
    --------
    >>> float(hed(np.full((4, 1, 1), 2.0), 4.0, np.full(4, 0.5))[0, 0, 0])   # exp(-0.5 * 2)
    0.36787944117144233
    """
    with np.errstate(invalid="ignore"):
        age = t_s - last_mark_s
    return np.where(np.isfinite(last_mark_s), np.exp(-damping_per_s[:, None, None] * age), 0.0)


def existence(L: np.ndarray) -> np.ndarray:
    """(B, S) eq. 2: the sum over functions of the (4, B, S) HED ``L``."""
    return L.sum(axis=0)


def touched_sector(E_intimate: np.ndarray, sensor_bearing_rad: float, cells: Cells, half_width_rad: float) -> int:
    """Eq. 3: the sector of the intimate cell with the highest HED on the touched side.

    Parameters
    ----------
    E_intimate : ndarray, shape (S,)
        HED (eq. 2) of the intimate band.
    sensor_bearing_rad : float
        Direction of the touched sensor [rad].
    half_width_rad : float
        Only sectors whose centre lies within this of the sensor are searched (ties go to the
        sector nearest the sensor).

    Examples
    --------
    >>> E = np.zeros(24); E[12 + 5] = 0.7; E[12 + 2] = 0.9; E[12 - 6] = 2.0   # 75, 30 and -90 deg
    >>> touched_sector(E, np.deg2rad(45.0), Cells.default(), np.deg2rad(45.0)) - 12   # k = 2: 30 deg
    2
    """
    return int(_touched_sectors(E_intimate, np.array([sensor_bearing_rad]), cells, half_width_rad)[0])


def comfort_degree(stimulus_t_s: np.ndarray, stimulus_nu: np.ndarray, t_s: float, damping_per_s: float) -> np.ndarray:
    """(B, S) comfortable degree, eq. 4: ``nu exp(-d_C (t - t_C0))`` (0 where never stimulated).

    Examples
    --------
    >>> float(comfort_degree(np.array([[1.0]]), np.array([[-1.0]]), 3.0, 0.1)[0, 0])  # -exp(-0.2)
    -0.8187307530779818
    """
    with np.errstate(invalid="ignore"):
        age = t_s - stimulus_t_s
    return np.where(np.isfinite(stimulus_t_s), stimulus_nu * np.exp(-damping_per_s * age), 0.0)


def friendliness(E: np.ndarray, C: np.ndarray, W_L: float, W_C: float) -> np.ndarray:
    """Eq. 5: ``I = W_L E + W_C C`` (any matching shapes)."""
    return W_L * E + W_C * C


def _touched_sectors(
    E_intimate: np.ndarray, sensor_bearing_rad: np.ndarray, cells: Cells, half_width_rad: float
) -> np.ndarray:
    """(T,) :func:`touched_sector` of each of T touched sensors' directions [rad]."""
    off = np.abs(wrap_angle_rad(cells.sector_centres_rad[None, :] - np.asarray(sensor_bearing_rad)[:, None]))
    inside = off <= half_width_rad + 1e-9
    inside |= ~inside.any(axis=1, keepdims=True) & (off == off.min(axis=1, keepdims=True))
    key = np.where(inside, E_intimate[None, :], -np.inf)
    best = key == key.max(axis=1, keepdims=True)  # highest E first, then nearest to the sensor
    return np.argmin(np.where(best, off, np.inf), axis=1)


def _last_of_each(flat: np.ndarray) -> np.ndarray:
    """Indices of the last occurrence of each distinct value of ``flat`` (N,)."""
    _, first_rev = np.unique(flat[::-1], return_index=True)
    return flat.size - 1 - first_rev


def mark_frame(
    state: PaperState, events: Events, start: int, stop: int, cells: Cells, model: SensorModel, bands: np.ndarray
) -> PaperState:
    """The map after the events ``start:stop`` of one frame (one time stamp): renews ``t_k0``; a touch also ``t_C0``.

    ``bands`` is :func:`function_bands` (4, B). Reports outside the map are ignored. The
    frame's reports are taken function by function in :data:`FUNCTIONS` order, so a touch's
    eq. 3 sees the frame's touches and not its later reports, whatever the order of the log;
    where two reports of one frame renew the same face position or stimulus, the later one
    in the log wins. A frame of one report is the report-by-report update.
    """
    p = model.paper
    k = np.asarray(events.function[start:stop], dtype=int)
    t = float(events.t[start])
    b_rad = np.asarray(events.bearing_rad[start:stop], dtype=float)
    r_m = np.asarray(events.range_m[start:stop], dtype=float)
    stim = np.asarray(events.stimulus[start:stop])
    B, S = cells.shape
    last = state.last_mark_s.copy()
    new = state
    touch = k == TACTILE
    if touch.any():
        off = np.abs(wrap_angle_rad(cells.sector_centres_rad[None, :] - b_rad[touch][:, None]))
        side = off <= p.tactile_half_width_rad + 1e-9
        side |= ~side.any(axis=1, keepdims=True) & (off == off.min(axis=1, keepdims=True))
        last[TACTILE, 0, side.any(axis=0)] = t
        hit = touch & (stim != 0)
        if hit.any():
            E1 = existence(hed(last, t, p.damping_per_s.array()))[0]
            j = _touched_sectors(E1, b_rad[hit], cells, p.tactile_half_width_rad)
            keep = _last_of_each(j)
            st, nu = state.stimulus_t_s.copy(), state.stimulus_nu.copy()
            st[0, j[keep]], nu[0, j[keep]] = t, stim[hit][keep].astype(float)
            new = replace(new, stimulus_t_s=st, stimulus_nu=nu)
    if (k == SPEECH).any():
        last[SPEECH][bands[SPEECH], :] = t
    sound = k == SOUND
    if sound.any():
        sectors = np.zeros(S, dtype=bool)
        sectors[cells.sector_of(b_rad[sound])] = True
        last[SOUND][bands[SOUND][:, None] & sectors[None, :]] = t
    face = k == FACE
    if face.any():
        band, sector = cells.cell_of(b_rad[face], r_m[face])
        ok = (band >= 0) & bands[FACE][np.maximum(band, 0)]
        if ok.any():
            band, sector, fb, fr = band[ok], sector[ok], b_rad[face][ok], r_m[face][ok]
            last[FACE, band, sector] = t
            keep = _last_of_each(band * S + sector)
            face_b, face_r = state.face_bearing_rad.copy(), state.face_range_m.copy()
            face_b[band[keep], sector[keep]], face_r[band[keep], sector[keep]] = fb[keep], fr[keep]
            new = replace(new, face_bearing_rad=face_b, face_range_m=face_r)
    return replace(new, last_mark_s=last)


def mark(state: PaperState, events: Events, i: int, cells: Cells, model: SensorModel, bands: np.ndarray) -> PaperState:
    """The map after event ``i`` of ``events`` alone (:func:`mark_frame` of a frame of one report).

    ``bands`` is :func:`function_bands` (4, B). Reports outside the map are ignored.
    """
    return mark_frame(state, events, i, i + 1, cells, model, bands)


def select(state: PaperState, t_s: float, params: PaperMapParams) -> tuple[int, int, float, np.ndarray]:
    """The partner at ``t_s``: ``(band, sector, I, I_map)``; band = sector = -1 for nobody.

    The highest-friendliness cell wins (ties go to the nearest band, then the lowest sector
    index); nobody when its friendliness is below ``nobody_threshold``.
    """
    E = existence(hed(state.last_mark_s, t_s, params.damping_per_s.array()))
    C = comfort_degree(state.stimulus_t_s, state.stimulus_nu, t_s, params.comfort_damping_per_s)
    I_map = friendliness(E, C, params.W_L, params.W_C)
    flat = int(np.argmax(I_map))
    band, sector = divmod(flat, I_map.shape[1])
    best = float(I_map[band, sector])
    if best < params.nobody_threshold:
        return -1, -1, best, I_map
    return band, sector, best, I_map


def _explain(
    state: PaperState, t_s: float, band: int, sector: int, value: float, cells: Cells, params: PaperMapParams
) -> str:
    if band < 0:
        return f"t={t_s:g}: nobody (highest friendliness {value:.3f} < {params.nobody_threshold:g})"
    L = hed(state.last_mark_s, t_s, params.damping_per_s.array())[:, band, sector]
    C = comfort_degree(state.stimulus_t_s, state.stimulus_nu, t_s, params.comfort_damping_per_s)[band, sector]
    parts = [
        f"{FUNCTIONS[k]} {L[k]:.2f} (t_k0={state.last_mark_s[k, band, sector]:g})"
        for k in range(len(FUNCTIONS))
        if L[k] > 0
    ]
    stim = ""
    if C != 0:
        kind = "comfortable" if state.stimulus_nu[band, sector] > 0 else "uncomfortable"
        stim = f" + W_C*C = {params.W_C * C:+.2f} ({kind} touch at t={state.stimulus_t_s[band, sector]:g})"
    return (
        f"t={t_s:g}: {cells.label(band, sector)} I={value:.3f} = W_L*E = {params.W_L * L.sum():.2f} "
        f"[{', '.join(parts)}]{stim}"
    )


def run_paper(
    events: Events, cells: Cells, model: SensorModel, steps_t: np.ndarray, *, explain: bool = False, maps: bool = False
) -> PartnerTrack:
    """Run the friendliness space map over an event log and choose a partner at each step.

    Parameters
    ----------
    events : Events
        In time order; each step sees the events with ``t <= step``.
    steps_t : ndarray, shape (K,) [s]
        Increasing step times (``k * step_s``).
    explain : bool
        Also return, per step, the HED terms and stimulus behind the chosen cell.
    maps : bool
        Also return the friendliness map I (eq. 5) of every step.

    Returns
    -------
    PartnerTrack
        The partner's bearing and range are those of the last face located in the chosen cell,
        or the cell's centre (sector centre, band middle) when no face was located there.
    """
    bands = function_bands(cells, model.functions, model.paper.band_cover_fraction)
    state = initial_state(cells)
    K = len(steps_t)
    out_band, out_sector = np.full(K, -1), np.full(K, -1)
    out_b, out_r, out_f = np.full(K, np.nan), np.full(K, np.nan), np.full(K, np.nan)
    notes: list[str] = []
    all_maps = np.zeros((K, *cells.shape)) if maps else None
    starts, stops = frames(events)
    steps = np.asarray(steps_t, dtype=float)
    step_frames = np.searchsorted(events.t[starts], steps + 1e-9, side="right")  # frames seen by each step
    f = 0
    for s, t in enumerate(steps):
        while f < step_frames[s]:
            state = mark_frame(state, events, int(starts[f]), int(stops[f]), cells, model, bands)
            f += 1
        band, sector, value, I_map = select(state, float(t), model.paper)
        if all_maps is not None:
            all_maps[s] = I_map
        if band >= 0:
            out_band[s], out_sector[s], out_f[s] = band, sector, value
            fb = state.face_bearing_rad[band, sector]
            out_b[s] = fb if math.isfinite(fb) else cells.sector_centres_rad[sector]
            fr = state.face_range_m[band, sector]
            out_r[s] = fr if math.isfinite(fr) else cells.band_mid_m[band]
        if explain:
            notes.append(_explain(state, float(t), band, sector, value, cells, model.paper))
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
