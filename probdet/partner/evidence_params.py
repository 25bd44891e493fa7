"""Parameters of our evidence grid (:mod:`probdet.partner.evidence`, :mod:`probdet.partner.grid`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from probdet.partner.sensor_functions import FUNCTIONS, check_field, is_finite_number
from probdet.partner.track_params import TrackingParams

__all__ = ["EvidenceFunction", "EvidenceFunctions", "EvidenceParams"]


@dataclass(frozen=True, slots=True)
class EvidenceFunction:
    """Inverse sensor model of one function on the evidence grid (log-odds units).

    A report adds up to ``hit_log_odds`` to the cells its localisation error covers (in
    proportion to the probability mass each cell holds); a report with a range also removes up
    to ``free_log_odds`` from the cells in front of it on its line of sight (a range sensor's
    free space), that is nearer than the reported range less ``free_margin_m`` (the part of
    the person's own body in front of the face). These contributions relax toward 0 (the
    prior) with time constant ``tau_s``.

    Silence is evidence too. A person in a covered cell is reported at ``report_rate_hz`` while
    visible, but is unseen (turned away, silent) a fraction ``unseen_prob`` of the time, in
    spells of mean ``unseen_mean_s``; after ``dt`` seconds without a report holding at least
    ``reset_mass`` of its mass in a cell, the cell loses (times the covered area fraction)
    ``-log(q exp(-d / T) + (1 - q) exp(-lambda d))`` with ``d = max(0, dt - silence_grace_s)``
    (no report is due before the next frame): about ``lambda`` per second at first, ``1 / T``
    per second later. ``report_rate_hz = 0`` turns silence off (touch, speech).
    The function's total stays in ``[clamp_min, clamp_max]``.
    """

    hit_log_odds: float
    tau_s: float
    clamp_min: float
    clamp_max: float
    free_log_odds: float = 0.0
    free_margin_m: float = 0.0
    report_rate_hz: float = 0.0
    unseen_prob: float = 0.0
    unseen_mean_s: float = 1.0
    silence_grace_s: float = 0.0
    reset_mass: float = 0.2

    def __post_init__(self) -> None:
        for f in fields(self):
            check_field(
                is_finite_number(getattr(self, f.name)),
                f.name,
                f"must be a finite number, got {getattr(self, f.name)!r}",
            )
        for n in ("hit_log_odds", "free_log_odds", "free_margin_m", "report_rate_hz", "silence_grace_s"):
            check_field(getattr(self, n) >= 0, n, "must be >= 0")
        check_field(self.tau_s > 0, "tau_s", "must be > 0")
        check_field(self.unseen_mean_s > 0, "unseen_mean_s", "must be > 0")
        check_field(0 <= self.unseen_prob <= 1, "unseen_prob", "must be a probability in [0, 1]")
        check_field(0 < self.reset_mass <= 1, "reset_mass", "must be in (0, 1]")
        check_field(self.clamp_min <= 0 <= self.clamp_max, "clamp_min", "need clamp_min <= 0 <= clamp_max")

    def silence(self, dt_s: np.ndarray, rate_hz: float | None = None) -> np.ndarray:
        """Log-odds lost after ``dt_s`` [s] (>= 0, any shape) without a report; 0 when off.

        ``rate_hz`` replaces ``report_rate_hz`` (the grid's running estimate of the report rate) unless None.

        Examples
        --------
        >>> f = EvidenceFunction(1.0, 8.0, -2.0, 6.0, report_rate_hz=4.0, unseen_prob=0.25, unseen_mean_s=1.5)
        >>> expected = -math.log(0.25 * math.exp(-2 / 1.5) + 0.75 * math.exp(-4.0 * 2))
        >>> round(float(f.silence(2.0)), 9) == round(expected, 9)
        True
        """
        dt = np.maximum(np.asarray(dt_s, dtype=float) - self.silence_grace_s, 0.0)
        if self.report_rate_hz == 0:
            return np.zeros_like(dt)
        lam = self.report_rate_hz if rate_hz is None else float(rate_hz)
        q = self.unseen_prob
        a = -dt / self.unseen_mean_s + math.log(q) if q > 0 else np.full_like(dt, -np.inf)
        b = -lam * dt + math.log1p(-q) if q < 1 else np.full_like(dt, -np.inf)
        return np.maximum(-np.logaddexp(a, b), 0.0)


@dataclass(frozen=True, slots=True)
class EvidenceFunctions:
    """The four functions' :class:`EvidenceFunction`, in :data:`FUNCTIONS` order."""

    tactile: EvidenceFunction = field(default_factory=lambda: EvidenceFunction(2.0, 6.0, 0.0, 3.0))
    speech: EvidenceFunction = field(default_factory=lambda: EvidenceFunction(1.0, 4.0, 0.0, 1.0))
    sound: EvidenceFunction = field(
        default_factory=lambda: EvidenceFunction(
            0.8, 4.0, -0.5, 2.5, report_rate_hz=4.0, unseen_prob=0.8, unseen_mean_s=6.0, silence_grace_s=0.2
        )
    )
    face: EvidenceFunction = field(
        default_factory=lambda: EvidenceFunction(
            1.0,
            8.0,
            -2.0,
            6.0,
            free_log_odds=1.0,
            free_margin_m=0.1,
            report_rate_hz=4.25,
            unseen_prob=0.25,
            unseen_mean_s=1.5,
            silence_grace_s=0.2,
        )
    )

    def by_index(self, k: int) -> EvidenceFunction:
        return getattr(self, FUNCTIONS[k])


@dataclass(frozen=True, slots=True)
class EvidenceParams:
    """Our decaying evidence grid (DESIGN.md "The evidence grid"; docs/partner.md).

    Friendliness of a cell is ``p * (W_L * (proximity + attention + engagement) + W_C * comfort)`` with
    ``p`` the occupancy probability, ``proximity = proximity_gain * exp(-band middle / proximity_scale_m)``
    (0 by default: no band is preferred), ``attention = gaze_gain * clip((a - gaze_threshold) / (1 -
    gaze_threshold), 0, 1)`` where ``a`` is the share of the expected face reports received around the cell over
    the attention window (``attention_reports`` faces at the estimated face rate, kept within
    ``attention_window_min_s`` and ``attention_window_max_s``): the face turned to the robot; ``engagement`` in
    [0, 1] raised by recognised speech and by localised sound (``sound_engagement_gain`` per second of voice);
    ``comfort`` in [-1, 1] raised or lowered by touch stimuli. The face report rate is estimated from the log
    (:class:`~probdet.partner.rates.FaceRate`), the sound one from the densest voice of the last seconds
    (relaxing over ``rate_tau_s``, at least ``min_rate_hz``); they replace the nominal ``report_rate_hz`` in
    silence, attention and the face's hit.
    A current partner who has called within ``call_hold_s`` (its engagement or comfort rising by ``call_rise``, or
    a face seen at attention ``call_attention``) keeps qualifying down to occupancy ``call_occupancy``.
    The reported cell is the one holding the
    partner's position estimate: the mean of the face reports around the chosen cell over the
    last ``settle_tau_s``, or over the last ``position_tau_s`` once that has moved by more than
    ``move_gate_m``.
    """

    functions: EvidenceFunctions = field(default_factory=EvidenceFunctions)
    tracking: TrackingParams = field(default_factory=TrackingParams)
    prior_prob: float = 0.05
    log_odds_min: float = -6.0
    log_odds_max: float = 6.0
    W_L: float = 1.0
    W_C: float = 2.0
    proximity_gain: float = 0.0
    proximity_scale_m: float = 1.5
    gaze_gain: float = 1.0
    gaze_threshold: float = 0.35
    sound_engagement_gain: float = 0.25
    attention_reports: float = 16.0
    attention_window_min_s: float = 2.0
    attention_window_max_s: float = 10.0
    attention_min_exposure_s: float = 3.0
    rate_tau_s: float = 10.0
    face_found_prior: float = 0.6
    min_rate_hz: float = 0.3
    engagement_gain: float = 0.5
    engagement_tau_s: float = 10.0
    speech_sound_window_s: float = 2.0
    comfort_gain: float = 0.6
    comfort_tau_s: float = 20.0
    comfort_reach_m: float = 1.2
    nobody_threshold: float = 0.25
    release_threshold: float = 0.2
    switch_margin: float = 0.4
    switch_dwell_s: float = 2.0
    call_attention: float = 0.9
    call_occupancy: float = 0.2
    call_hold_s: float = 3.0
    call_rise: float = 0.02
    min_occupancy: float = 0.5
    position_tau_s: float = 0.5
    settle_tau_s: float = 4.0
    move_gate_m: float = 0.1

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name not in ("functions", "tracking"):
                check_field(
                    is_finite_number(getattr(self, f.name)),
                    f.name,
                    f"must be a finite number, got {getattr(self, f.name)!r}",
                )
        check_field(0 < self.prior_prob < 1, "prior_prob", f"must be in (0, 1), got {self.prior_prob}")
        lp = math.log(self.prior_prob / (1 - self.prior_prob))
        check_field(
            self.log_odds_min < lp < self.log_odds_max,
            "log_odds_min",
            f"need log_odds_min < logit(prior_prob) = {lp:.3f} < log_odds_max",
        )
        check_field(self.W_L > 0, "W_L", "must be > 0")
        check_field(self.W_C > self.W_L, "W_C", f"must be > W_L = {self.W_L}, got {self.W_C}")
        for n in (
            "proximity_scale_m",
            "engagement_tau_s",
            "comfort_tau_s",
            "speech_sound_window_s",
            "rate_tau_s",
            "min_rate_hz",
            "attention_reports",
            "attention_window_min_s",
            "attention_window_max_s",
            "attention_min_exposure_s",
            "position_tau_s",
            "settle_tau_s",
        ):
            check_field(getattr(self, n) > 0, n, "must be > 0")
        for n in (
            "proximity_gain",
            "engagement_gain",
            "comfort_gain",
            "comfort_reach_m",
            "gaze_gain",
            "sound_engagement_gain",
            "switch_margin",
            "switch_dwell_s",
            "move_gate_m",
        ):
            check_field(getattr(self, n) >= 0, n, "must be >= 0")
        check_field(0 <= self.min_occupancy < 1, "min_occupancy", "must be in [0, 1)")
        check_field(0 <= self.call_occupancy <= self.min_occupancy, "call_occupancy", "must be in [0, min_occupancy]")
        check_field(self.call_hold_s >= 0, "call_hold_s", "must be >= 0")
        check_field(self.call_rise >= 0, "call_rise", "must be >= 0")
        check_field(0 <= self.call_attention <= 1, "call_attention", "must be in [0, 1]")
        check_field(0 <= self.gaze_threshold < 1, "gaze_threshold", "must be in [0, 1)")
        check_field(0 < self.face_found_prior <= 1, "face_found_prior", "must be a probability in (0, 1]")
        check_field(
            self.release_threshold <= self.nobody_threshold,
            "release_threshold",
            "must be <= nobody_threshold (hysteresis)",
        )
