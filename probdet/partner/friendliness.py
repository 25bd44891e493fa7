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
from probdet.partner.cells import Cells
from probdet.partner.model import (
    FACE,
    FUNCTIONS,
    SOUND,
    SPEECH,
    TACTILE,
    Events,
    Functions,
    PaperParams,
    PartnerTrack,
    SensorModel,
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


def touched_sector(
    E_intimate: np.ndarray, sensor_bearing_rad: float, cells: Cells, half_width_rad: float
) -> int:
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
    off = np.abs(wrap_angle_rad(cells.sector_centres_rad - sensor_bearing_rad))
    inside = off <= half_width_rad + 1e-9
    if not np.any(inside):
        inside = off == off.min()
    # highest E first, then nearest to the sensor
    order = np.lexsort((off, -np.where(inside, E_intimate, -np.inf)))
    return int(order[0])


def comfort_degree(
    stimulus_t_s: np.ndarray, stimulus_nu: np.ndarray, t_s: float, damping_per_s: float
) -> np.ndarray:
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


def mark(
    state: PaperState, events: Events, i: int, cells: Cells, model: SensorModel, bands: np.ndarray
) -> PaperState:
    """The map after event ``i`` of ``events`` (renews ``t_k0``; a touch also ``t_C0`` via eq. 3).

    ``bands`` is :func:`function_bands` (4, B). Reports outside the map are ignored.
    """
    p = model.paper
    k = int(events.function[i])
    t = float(events.t[i])
    b_rad, r_m = float(events.bearing_rad[i]), float(events.range_m[i])
    B, S = cells.shape
    sel = np.zeros((B, S), dtype=bool)
    face_b, face_r = state.face_bearing_rad, state.face_range_m
    if k == FACE:
        band, sector = cells.cell_of(np.array([b_rad]), np.array([r_m]))
        if band[0] >= 0 and bands[FACE, band[0]]:
            sel[band[0], sector[0]] = True
            face_b, face_r = face_b.copy(), face_r.copy()
            face_b[band[0], sector[0]], face_r[band[0], sector[0]] = b_rad, r_m
    elif k == SOUND:
        sel[bands[SOUND], int(cells.sector_of(np.array([b_rad]))[0])] = True
    elif k == SPEECH:
        sel[bands[SPEECH], :] = True
    elif k == TACTILE:
        off = np.abs(wrap_angle_rad(cells.sector_centres_rad - b_rad))
        side = off <= p.tactile_half_width_rad + 1e-9
        if not np.any(side):
            side = off == off.min()
        sel[0, side] = True
    last = state.last_mark_s.copy()
    last[k][sel] = t
    new = replace(state, last_mark_s=last, face_bearing_rad=face_b, face_range_m=face_r)
    if k == TACTILE and events.stimulus[i] != 0:
        E1 = existence(hed(last, t, p.damping_per_s.array()))[0]
        j = touched_sector(E1, b_rad, cells, p.tactile_half_width_rad)
        st, nu = state.stimulus_t_s.copy(), state.stimulus_nu.copy()
        st[0, j], nu[0, j] = t, float(events.stimulus[i])
        new = replace(new, stimulus_t_s=st, stimulus_nu=nu)
    return new


def select(state: PaperState, t_s: float, params: PaperParams) -> tuple[int, int, float, np.ndarray]:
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
    state: PaperState, t_s: float, band: int, sector: int, value: float, cells: Cells, params: PaperParams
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
    events: Events,
    cells: Cells,
    model: SensorModel,
    steps_t: np.ndarray,
    *,
    explain: bool = False,
    maps: bool = False,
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
    i, n = 0, len(events)
    for s, t in enumerate(np.asarray(steps_t, dtype=float)):
        while i < n and events.t[i] <= t + 1e-9:
            state = mark(state, events, i, cells, model, bands)
            i += 1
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
