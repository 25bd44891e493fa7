"""The evidence grid's choice of partner: hysteresis, the switch dwell and the call hold (docs/partner.md).

:func:`choose` picks the partner cell from the friendliness map and the occupancy; :func:`beaten` says whether
another cell leads the current partner by the switch margin (the caller counts for how long); :func:`calls`
records, per cell, when somebody there last made a call act as far as the sensors show one.
"""

from __future__ import annotations

import math

import numpy as np

from probdet.partner.evidence_params import EvidenceParams
from probdet.partner.grid_readout import near_max_at

__all__ = ["beaten", "choose", "choose_step", "calls", "pats"]


def beaten(
    F: np.ndarray, p: np.ndarray, current: tuple[int, int], params: EvidenceParams, calling: np.ndarray | None = None
) -> bool:
    """Whether the current partner is still there and above ``release_threshold``, but another qualifying cell beats
    its friendliness by ``switch_margin`` (see :func:`choose`); False without a current partner.

    ``F`` (B, S) is the friendliness map, ``p`` (B, S) the occupancy, ``calling`` (B, S) bool the cells with a call
    act within ``call_hold_s`` (or None).
    """
    if current[0] < 0:
        return False
    fb = float(np.max(np.where(p >= params.min_occupancy, F, -np.inf)))
    fc = float(F[current])
    return _here(p, current, params, calling) and fc >= params.release_threshold and fb >= fc + params.switch_margin


def _here(p: np.ndarray, current: tuple[int, int], params: EvidenceParams, calling: np.ndarray | None) -> bool:
    still = calling is not None and near_max_at(calling.astype(float), current) > 0
    return near_max_at(p, current) >= (params.call_occupancy if still else params.min_occupancy)


def choose(
    F: np.ndarray,
    p: np.ndarray,
    current: tuple[int, int],
    params: EvidenceParams,
    calling: np.ndarray | None = None,
    beaten_s: float = math.inf,
    patted: np.ndarray | None = None,
) -> tuple[int, int]:
    """The partner cell with hysteresis; ``(-1, -1)`` for nobody.

    A cell qualifies when its occupancy ``p`` reaches ``min_occupancy``; the current partner
    keeps qualifying while some cell around it does (the person moved within the map's
    resolution) and its friendliness stays above ``release_threshold``, unless another cell
    has been beaten by ``switch_margin`` (by some other cell) at every step for ``switch_dwell_s``; a new partner
    needs ``nobody_threshold``.

    ``calling`` (B, S) bool, when given, marks the cells where somebody has called within ``call_hold_s``
    (:func:`calls`). A partner who has just called is there: its silence since (turned away after a pat, between
    two faces of a camera that finds it half the time) is what a partner's silence looks like, not evidence that it
    left, so around such a cell the partner keeps qualifying down to ``call_occupancy``.

    ``beaten_s`` [s] is for how long the current partner has been :func:`beaten` without a break, this step
    included (the caller keeps the count; inf, the default, switches at once). A partner's friendliness is an
    estimate from sparse reports: a caller whose camera finds half its faces dips for a second now and then,
    while one who hands the call to another falls behind and stays there. A pat needs no such wait: it is a
    deliberate act the touch sensors report at once and almost never falsely, so a leading cell patted this
    step (``patted`` (B, S) bool, :func:`pats`, around it) takes over without the dwell.

    Examples
    --------
    >>> F = np.zeros((4, 24)); F[1, 5] = 0.6; F[1, 6] = 0.7
    >>> p = np.ones((4, 24))
    >>> choose(F, p, (1, 5), EvidenceParams())      # 0.7 does not beat 0.6 by the 0.4 margin
    (1, 5)
    >>> choose(F, p, (-1, -1), EvidenceParams())
    (1, 6)
    >>> choose(F, 0.1 * p, (-1, -1), EvidenceParams())   # nobody is likely there
    (-1, -1)
    >>> called = np.zeros((4, 24), dtype=bool); called[1, 5] = True
    >>> choose(F, 0.3 * p, (1, 5), EvidenceParams(), called)   # unseen for a moment after calling: kept
    (1, 5)
    >>> F[1, 6] = 1.2                                # beaten, but only just now
    >>> choose(F, p, (1, 5), EvidenceParams(switch_dwell_s=2.0), beaten_s=1.0)
    (1, 5)
    >>> choose(F, p, (1, 5), EvidenceParams(switch_dwell_s=2.0), beaten_s=2.0)
    (1, 6)
    """
    Fq = np.where(p >= params.min_occupancy, F, -np.inf)
    flat = int(np.argmax(Fq))
    best = divmod(flat, F.shape[1])
    fb = float(Fq[best])
    if current[0] >= 0:
        fc = float(F[current])
        if _here(p, current, params, calling) and fc >= params.release_threshold:
            pat = patted is not None and near_max_at(patted.astype(float), best) > 0
            if fb < fc + params.switch_margin or (beaten_s < params.switch_dwell_s and not pat):
                return current
    if fb >= params.nobody_threshold:
        return int(best[0]), int(best[1])
    return -1, -1


def choose_step(
    F: np.ndarray,
    p: np.ndarray,
    current: tuple[int, int],
    params: EvidenceParams,
    calling: np.ndarray | None,
    t_s: float,
    step_s: float,
    beaten_since_s: float,
    patted: np.ndarray | None = None,
) -> tuple[tuple[int, int], float]:
    """One step of the choice with the switch dwell: the partner cell, and since when [s] the partner has been
    :func:`beaten` without a break (inf: it is not), to hand to the next step.

    ``F``, ``p``, ``calling`` and ``patted`` are (B, S) as for :func:`choose`; ``t_s`` [s] is the step's time,
    ``step_s`` [s] the time since the previous step. A new partner starts its own count: the lead that took the
    old one's place says nothing about the new one, which is held through its own dips as any partner is.

    Examples
    --------
    >>> params = EvidenceParams(switch_dwell_s=2.0)
    >>> F = np.zeros((4, 24)); F[1, 5], F[1, 9] = 0.5, 1.2    # (1, 9) leads the partner (1, 5) by 0.7
    >>> p = np.ones((4, 24)); since = math.inf
    >>> cell, since = choose_step(F, p, (1, 5), params, None, 1.0, 1.0, since); cell
    (1, 5)
    >>> cell, since = choose_step(F, p, cell, params, None, 2.0, 1.0, since); cell, since
    ((1, 9), inf)
    >>> F[1, 5], F[1, 9] = 1.2, 0.5                          # the new partner dips for a step
    >>> choose_step(F, p, cell, params, None, 3.0, 1.0, since)[0]
    (1, 9)
    """
    since = min(beaten_since_s, t_s) if beaten(F, p, current, params, calling) else math.inf
    cell = choose(F, p, current, params, calling, t_s - since + step_s, patted)
    return cell, (since if cell == current else math.inf)


def pats(
    terms: dict[str, np.ndarray], prev: dict[str, np.ndarray] | None, dt_s: float, params: EvidenceParams
) -> np.ndarray:
    """(B, S) bool: the cells patted since the previous step, their comfort risen by ``call_rise`` above its value
    then relaxed over ``dt_s`` [s] (``terms`` and ``prev`` as for :func:`calls`; none at the first step)."""
    if prev is None:
        return np.zeros(terms["comfort"].shape, dtype=bool)
    return terms["comfort"] > prev["comfort"] * math.exp(-dt_s / params.comfort_tau_s) + params.call_rise


def calls(
    terms: dict[str, np.ndarray],
    prev: dict[str, np.ndarray] | None,
    face_seen: np.ndarray,
    last_call_s: np.ndarray,
    t_s: float,
    dt_s: float,
    params: EvidenceParams,
) -> np.ndarray:
    """(B, S) [s] when somebody in each cell last made a call act, after the step at ``t_s`` [s].

    A call act is what the labelers of any interaction would count as calling the robot, as far as the sensors show
    it: words or a voice (the cell's engagement rising), a pat (its comfort rising), or a face turned steadily to
    the robot (attention of at least ``call_attention``) seen since the previous step (a wave is seen now).

    Parameters
    ----------
    terms, prev : dict of ndarray, shape (B, S)
        :func:`friendliness_map`'s terms at this step and at the previous one (None at the first step).
    face_seen : ndarray of bool, shape (B, S)
        A face was reported around the cell since the previous step.
    last_call_s : ndarray, shape (B, S) [s]
        The previous answer (-inf: never).
    t_s : float [s]
        The step's time, written into the cells with a call act.
    dt_s : float [s]
        Time since the previous step: a term is rising when it exceeds its previous value, relaxed over ``dt_s``,
        by ``call_rise``.
    params : EvidenceParams
        ``call_attention``, ``call_rise`` and the terms' relaxation times ``engagement_tau_s``, ``comfort_tau_s``.

    Examples
    --------
    >>> z = np.zeros((4, 24)); prev = {"attention": z, "engagement": z, "comfort": z}
    >>> e = np.zeros((4, 24)); e[1, 5] = 0.3          # words credited to cell (1, 5)
    >>> last = calls(dict(prev, engagement=e), prev, z > 0, np.full((4, 24), -np.inf), 10.0, 1.0, EvidenceParams())
    >>> float(last[1, 5]), float(last[1, 6])
    (10.0, -inf)
    """
    act = ((terms["attention"] >= params.call_attention) & face_seen) | pats(terms, prev, dt_s, params)
    if prev is not None:
        de = math.exp(-dt_s / params.engagement_tau_s)
        act = act | (terms["engagement"] > prev["engagement"] * de + params.call_rise)
    return np.where(act, t_s, last_call_s)
