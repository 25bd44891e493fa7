"""Report rates estimated from the log itself, for the evidence grid (docs/partner.md, issue 21).

The grid's silence, attention and face hit depend on how often a present person is reported: the face
function's frames per second times the share of faces it finds, the sound function's scans per second times
the share of voices it localises. Neither is known for a new robot, so both are estimated while the log runs:
the densest person's reports over the last seconds (the decaying sums the grid keeps for the partner's
position and for who spoke) give a rate the sensors reach at least; the estimate follows it up at once and
relaxes down toward it over ``rate_tau_s`` while somebody is reported, and holds when nobody is (sound).
The face function's rate is estimated as its frame period times its detection probability (:class:`FaceRate`),
from the gaps between the frames that hold faces and between the faces of each tracked person.
"""

from __future__ import annotations

import math
from collections import deque

import numpy as np

__all__ = ["roll_sectors", "near_sum", "observed_rate", "relax_rate", "attention_window_s", "FaceRate"]


def roll_sectors(x: np.ndarray, shift: int) -> np.ndarray:
    """``np.roll(x, shift, axis=-1)`` for ``shift`` = 1 or -1 (sectors wrap), without its general machinery.

    Examples
    --------
    >>> roll_sectors(np.arange(4.0), 1).tolist(), roll_sectors(np.arange(4.0), -1).tolist()
    ([3.0, 0.0, 1.0, 2.0], [1.0, 2.0, 3.0, 0.0])
    """
    if shift == 1:
        return np.concatenate([x[..., -1:], x[..., :-1]], axis=-1)
    if shift == -1:
        return np.concatenate([x[..., 1:], x[..., :1]], axis=-1)
    return np.roll(x, shift, axis=-1)


def near_sum(x: np.ndarray) -> np.ndarray:
    """(..., B, S) sum over each cell and its 8 neighbours (sectors wrap, bands do not).

    Examples
    --------
    >>> x = np.zeros((4, 24)); x[1, 0] = 1.0
    >>> float(near_sum(x)[0, 23]), float(near_sum(x)[2, 1]), float(near_sum(x)[3, 0])
    (1.0, 1.0, 0.0)
    """
    m = x + roll_sectors(x, 1) + roll_sectors(x, -1)
    out = m.copy()
    out[..., 1:, :] += m[..., :-1, :]
    out[..., :-1, :] += m[..., 1:, :]
    return out


def observed_rate(mass_sum: np.ndarray, tau_s: float, sectors_only: bool = False) -> float:
    """Reports per second of the densest person: the largest neighbourhood sum of ``mass_sum`` over ``tau_s``.

    ``mass_sum`` (B, S) (or (S,) with ``sectors_only``) is a sum of report masses decaying with ``tau_s`` [s]:
    for a person reported at rate lambda it tends to lambda tau_s.
    """
    if sectors_only:
        m = mass_sum + roll_sectors(mass_sum, 1) + roll_sectors(mass_sum, -1)
        return float(m.max()) / tau_s
    return float(near_sum(mass_sum).max()) / tau_s


def attention_window_s(rate_hz: float, reports: float, lo_s: float, hi_s: float) -> float:
    """The attention window [s]: ``reports`` faces at ``rate_hz`` [Hz], kept within ``[lo_s, hi_s]``."""
    return min(max(reports / max(rate_hz, 1e-6), lo_s), hi_s)


def relax_rate(old_hz: float, seen_hz: float, dt_s: float, tau_s: float, min_hz: float) -> float:
    """The new estimate: ``seen_hz`` when higher, else ``old_hz`` relaxed toward it over ``tau_s`` while
    anybody is reported (``seen_hz`` > ``min_hz``); at least ``min_hz``.

    Examples
    --------
    >>> relax_rate(4.0, 6.0, 1.0, 10.0, 0.3)
    6.0
    >>> round(relax_rate(4.0, 1.0, 10.0, 10.0, 0.3), 6) == round(1.0 + 3.0 * math.exp(-1.0), 6)
    True
    >>> relax_rate(4.0, 0.0, 10.0, 10.0, 0.3)    # nobody reported: hold
    4.0
    """
    if seen_hz >= old_hz:
        return max(seen_hz, min_hz)
    if seen_hz <= min_hz:
        return max(old_hz, min_hz)
    return max(seen_hz + (old_hz - seen_hz) * math.exp(-dt_s / tau_s), min_hz)


#: the detection probabilities :meth:`FaceRate.detection_prob` chooses from, with log(p) and log(1 - p)
_PD_GRID = (lambda p: (p, np.log(p), np.log1p(-p)))(np.linspace(0.02, 0.999, 400))


class FaceRate:
    """Running estimate of the face function's frame period and detection probability from the log's faces.

    The face function reports at frame times: the gaps between consecutive frames that hold a face cluster at
    the frame period (and its multiples, where nobody was found); the period is the most frequent gap (5 ms
    bins), refined by the median of the gaps within 10 % of it. A tracked person who faces the robot is found in
    each frame with probability ``pd``: the gaps, in frames, between a track's consecutive faces are geometric;
    gaps longer than ``max_gap_s`` (look-aways) are left out and the truncated geometric's maximum-likelihood
    ``pd`` is taken. The report rate of a person facing the robot is ``pd / period``; until ``pd`` is known,
    ``nominal_pd / period``, and the nominal rate ``nominal_hz`` until the period is known too.
    """

    def __init__(
        self, nominal_hz: float, nominal_pd: float, max_gap_s: float = 1.0, min_gaps: int = 10, keep: int = 600
    ):
        self.nominal_hz = float(nominal_hz)
        self.nominal_pd = float(nominal_pd)
        self.max_gap_s = float(max_gap_s)
        self.min_gaps = int(min_gaps)
        self._frames: deque[float] = deque(maxlen=keep)
        self._tracks: deque[float] = deque(maxlen=keep)
        self._last_frame = math.nan
        self._cached: float | None = None

    def add_frame(self, t_s: float, track_gaps_s: np.ndarray) -> None:
        """One frame of faces at ``t_s`` [s]; ``track_gaps_s`` (n,) the time since each reported track's last face."""
        if math.isfinite(self._last_frame) and t_s > self._last_frame:
            self._frames.append(t_s - self._last_frame)
        self._last_frame = t_s
        self._cached = None
        self._tracks.extend(float(g) for g in track_gaps_s if g > 0)

    def period_s(self) -> float | None:
        """The frame period [s], or None before ``min_gaps`` frame gaps."""
        if len(self._frames) < self.min_gaps:
            return None
        g = np.asarray(self._frames)
        bins = np.round(g / 0.005).astype(int)
        low = int(bins.min())
        if int(bins.max()) - low <= 8192:  # the most frequent bin, the lowest of ties
            mode = (low + int(np.argmax(np.bincount(bins - low)))) * 0.005
        else:  # gaps of minutes: not a table of every bin in between
            values, counts = np.unique(bins, return_counts=True)
            mode = values[int(np.argmax(counts))] * 0.005
        near = g[np.abs(g - mode) <= 0.1 * mode + 0.0025]
        return float(np.median(near)) if near.size else float(mode)

    def detection_prob(self, period_s: float) -> float | None:
        """Maximum-likelihood per-frame detection probability of a facing person, or None before ``min_gaps``."""
        G = max(2, int(round(self.max_gap_s / period_s)))
        k = np.round(np.asarray(self._tracks) / period_s)
        k = k[(k >= 1) & (k <= G)]
        if k.size < self.min_gaps:
            return None
        n, extra = float(k.size), float((k - 1).sum())
        p, log_p, log_q = _PD_GRID
        ll = n * log_p + extra * log_q - n * np.log1p(-((1 - p) ** G))
        return float(p[int(np.argmax(ll))])

    def rate_hz(self) -> float:
        """Faces per second of a person facing the robot: ``pd / period`` (see the class)."""
        if self._cached is None:
            self._cached = self._rate_hz()
        return self._cached

    def _rate_hz(self) -> float:
        period = self.period_s()
        if period is None:
            return self.nominal_hz
        pd = self.detection_prob(period)
        return (self.nominal_pd if pd is None else pd) / period
