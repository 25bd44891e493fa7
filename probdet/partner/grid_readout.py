"""The evidence grid read out: attention, with its exposure, and friendliness (docs/partner.md).

The attention of a cell (:func:`attention`) is the share of the expected face reports
received around it over the attention window W. A person who arrived a moment ago cannot have sent a window's
worth of faces, however steadily it faces the robot, so the share is taken over the part of the window since
the person's faces began: the *spell* of faces around the cell (3 x 3), which begins with the first face there
after ``attention_window_max_s`` without any and lasts while faces keep coming within that gap (a person who
looks away and back is the same person). The gaze sum decays over W, so the faces expected since the onset at
the face rate sum to ``rate W (1 - exp(-(t - onset) / W))``; that weight is the exposure.
"""

from __future__ import annotations

import numpy as np

from probdet.partner.grid import GridContext, GridState, occupancy, smooth_sectors, window_s
from probdet.partner.model import FACE
from probdet.partner.rates import near_sum, roll_sectors

__all__ = ["near_max", "near_max_at", "face_onset", "exposure", "attention", "friendliness_map"]


def near_max(x: np.ndarray) -> np.ndarray:
    """(B, S) maximum over each cell and its 8 neighbours (sectors wrap, bands do not).

    Examples
    --------
    >>> x = np.zeros((4, 24)); x[1, 0] = 1.0
    >>> float(near_max(x)[0, 23]), float(near_max(x)[2, 1]), float(near_max(x)[3, 0])
    (1.0, 1.0, 0.0)
    """
    m = np.maximum(x, np.maximum(roll_sectors(x, 1), roll_sectors(x, -1)))
    out = m.copy()
    out[1:] = np.maximum(out[1:], m[:-1])
    out[:-1] = np.maximum(out[:-1], m[1:])
    return out


def near_max_at(x: np.ndarray, cell: tuple[int, int]) -> float:
    """``near_max(x)[cell]``: the maximum over ``cell`` (band, sector) of ``x`` (B, S) and its 8 neighbours, read
    without the whole map.

    Examples
    --------
    >>> x = np.zeros((4, 24)); x[1, 0] = 1.0
    >>> near_max_at(x, (0, 23)), near_max_at(x, (2, 1)), near_max_at(x, (3, 0))
    (1.0, 1.0, 0.0)
    """
    b, s = cell
    S = x.shape[1]
    return float(x[max(b - 1, 0) : b + 2][:, [(s - 1) % S, s, (s + 1) % S]].max())


def face_onset(state: GridState, ctx: GridContext, onset_s: np.ndarray, t_prev_s: float) -> np.ndarray:
    """(B, S) [s] when the current spell of faces around each cell began; inf where there is none.

    Read at the steps: a spell begins at the previous step ``t_prev_s`` [s] when a face has arrived around a
    cell since then and the cell had no spell, and ends once its neighbourhood has had no face for
    ``attention_window_max_s``.

    Parameters
    ----------
    onset_s : ndarray, shape (B, S) [s]
        The previous step's answer (all inf at the start of the log).
    t_prev_s : float [s]
        The previous step's time (0 at the first step).
    """
    last = near_max(state.last_report_s[FACE])
    out = np.where(np.isinf(onset_s) & (last > t_prev_s), t_prev_s, onset_s)
    return np.where(state.t_s - last > ctx.model.evidence.attention_window_max_s, np.inf, out)


def exposure(state: GridState, ctx: GridContext, onset_s: np.ndarray) -> np.ndarray:
    """(B, S) [s] the weight of the attention window since ``onset_s`` (B, S): ``W (1 - exp(-(t - onset) / W))``.

    At least ``attention_min_exposure_s`` (a face or two is no share), at most the window W; W where no spell.

    Examples
    --------
    >>> from probdet.partner.grid import initial_state, make_context
    >>> from probdet.partner.map_cells import Cells
    >>> from probdet.partner.model import SensorModel
    >>> ctx = make_context(Cells.default(), SensorModel())
    >>> from dataclasses import replace
    >>> s = replace(initial_state(ctx), t_s=30.0)
    >>> W = window_s(s, ctx)                         # 16 expected faces at the prior's face rate
    >>> e = exposure(s, ctx, np.full((4, 24), 22.0))  # a spell of faces began 8 s ago
    >>> bool(np.isclose(e[0, 0], W * (1 - np.exp(-8.0 / W))))
    True
    >>> bool(np.isclose(exposure(s, ctx, np.full((4, 24), 29.9))[0, 0], ctx.model.evidence.attention_min_exposure_s))
    True
    """
    W = window_s(state, ctx)
    age = np.where(np.isfinite(onset_s), state.t_s - onset_s, np.inf)
    lo = min(ctx.model.evidence.attention_min_exposure_s, W)
    return np.clip(W * -np.expm1(-np.maximum(age, 0.0) / W), lo, W)


def attention(state: GridState, ctx: GridContext, exposure_s: np.ndarray | None = None) -> np.ndarray:
    """(B, S) share of the expected face reports received around each cell over the attention window: about 1
    for a person who faces the robot all the time, the estimated face rate setting what "expected" is.

    ``exposure_s`` (B, S) [s], when given, is how much of the window (weighted as the gaze sum weighs it) the
    cell's neighbourhood has been watched for a person (:func:`exposure`): a person who arrived a moment ago
    is judged on the faces expected since, not over a whole window. None: the whole window.
    """
    w = window_s(state, ctx) if exposure_s is None else exposure_s
    return near_sum(state.gaze) / (max(float(state.rate_hz[FACE]), 1e-6) * w)


def friendliness_map(
    state: GridState, ctx: GridContext, exposure_s: np.ndarray | None = None
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """(B, S) expected friendliness ``p (W_L (proximity + attention + engagement) + W_C comfort)`` and its terms.

    ``exposure_s`` is passed to :func:`attention`."""
    ev = ctx.model.evidence
    p = occupancy(state, ctx)
    eng = np.clip(smooth_sectors(state.engagement), 0.0, 1.0)
    com = np.clip(smooth_sectors(state.comfort), -1.0, 1.0)
    a = attention(state, ctx, exposure_s)
    att = ev.gaze_gain * np.clip((a - ev.gaze_threshold) / (1.0 - ev.gaze_threshold), 0.0, 1.0)
    F = p * (ev.W_L * (ctx.proximity[:, None] + att + eng) + ev.W_C * com)
    return F, {"p": p, "engagement": eng, "comfort": com, "attention": att}
