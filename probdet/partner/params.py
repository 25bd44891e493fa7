"""Parameters: the sensor functions and both partner methods (``models/sensors/*.yaml``).

A ``probdet-sensors/1`` file loads into one :class:`SensorModel` (``probdet.io.sensor_file.
load_sensor_model``); ``SensorModel()`` is the shipped ``models/sensors/default.yaml``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from probdet.errors import InputError

__all__ = [
    "SENSORS_FORMAT",
    "FunctionSpec",
    "Functions",
    "PerFunction",
    "PaperParams",
    "EvidenceFunction",
    "EvidenceFunctions",
    "TrackingParams",
    "EvidenceParams",
    "SensorModel",
]

SENSORS_FORMAT = "probdet-sensors/1"
FUNCTIONS: tuple[str, ...] = ("tactile", "speech", "sound", "face")


def _check(cond: bool, name: str, problem: str) -> None:
    if not cond:
        raise InputError(problem, where=f"field '{name}'")


def _finite(v: object) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool) and math.isfinite(v)


@dataclass(frozen=True, slots=True)
class FunctionSpec:
    """One interaction function's effective area, errors and rates (paper Table 1, Sec. 2.1.2).

    The localisation errors and rates describe the sensor: the simulator draws events from
    them and the evidence grid's inverse sensor model uses the same nominal values.
    """

    range_m: float  # effective range: the function works for people closer than this [m]
    bearing_sigma_rad: float = 0.0  # 1-sigma bearing error [rad] (0 where not measured)
    range_sigma_m: float = 0.0  # range error at 0 m [m]: sigma_r = range_sigma_m + range_sigma_per_m2 r^2
    range_sigma_per_m2: float = 0.0  # growth of the range error with distance [1/m]
    range_rel_sigma: float = 0.0  # spread of a per-person range bias, relative (face sizes differ) [1]
    scan_hz: float = 0.0  # frames per second the function looks at (0: event driven) [Hz]
    detection_prob: float = 1.0  # probability a present, visible person is reported per frame / act
    detection_fade_from_m: float = math.inf  # detection_prob falls linearly from here ... [m]
    detection_prob_at_range: float = 1.0  # ... to this at range_m
    false_alarm_hz: float = 0.0  # reports with nobody there, per second, inside the area [Hz]
    facing_half_angle_rad: float = math.pi  # face: the face must turn within this of the robot [rad]
    sensor_bearings_rad: tuple[float, ...] = ()  # tactile: directions of the touch sensors [rad]
    adjacent_touch_prob: float = 0.0  # tactile: a touch lands on the neighbouring sensor
    stimulus_error_prob: float = 0.0  # tactile: comfortable / uncomfortable confused

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "sensor_bearings_rad":
                if not isinstance(v, tuple):
                    object.__setattr__(self, f.name, tuple(float(x) for x in v))
                _check(all(_finite(x) for x in self.sensor_bearings_rad), f.name, "must be finite angles")
                continue
            _check(
                _finite(v) or (f.name == "detection_fade_from_m" and v == math.inf),
                f.name,
                f"must be a finite number, got {v!r}",
            )
            _check(v >= 0, f.name, f"must be >= 0, got {v}")
        _check(self.range_m > 0, "range_m", f"must be > 0, got {self.range_m}")
        for name in (
            "detection_prob",
            "detection_prob_at_range",
            "adjacent_touch_prob",
            "stimulus_error_prob",
        ):
            _check(
                getattr(self, name) <= 1, name, f"must be a probability in [0, 1], got {getattr(self, name)}"
            )

    def range_sigma(self, range_m: np.ndarray | float) -> np.ndarray:
        """1-sigma random range error [m] of one report at distance ``range_m`` [m] (any shape)."""
        r = np.asarray(range_m, dtype=float)
        return self.range_sigma_m + self.range_sigma_per_m2 * r * r

    def range_sigma_total(self, range_m: np.ndarray | float) -> np.ndarray:
        """1-sigma range error [m] of a report about an unknown person: random error and bias."""
        r = np.asarray(range_m, dtype=float)
        return np.hypot(self.range_sigma(r), self.range_rel_sigma * r)

    def detection_probability(self, range_m: np.ndarray | float) -> np.ndarray:
        """Per-frame probability of reporting a visible person at distance ``range_m``; 0 beyond range."""
        r = np.asarray(range_m, dtype=float)
        a = self.detection_fade_from_m
        frac = np.clip((r - a) / max(self.range_m - a, 1e-12), 0.0, 1.0) if np.isfinite(a) else 0.0 * r
        p = self.detection_prob + frac * (self.detection_prob_at_range - self.detection_prob)
        return np.where(r <= self.range_m, p, 0.0)


@dataclass(frozen=True, slots=True)
class Functions:
    """The four functions' :class:`FunctionSpec`, in :data:`FUNCTIONS` order."""

    tactile: FunctionSpec = field(
        default_factory=lambda: FunctionSpec(
            range_m=0.5,
            bearing_sigma_rad=math.radians(20.0),
            detection_prob=0.95,
            false_alarm_hz=0.003,
            sensor_bearings_rad=tuple(math.radians(a) for a in range(-180, 180, 45)),
            adjacent_touch_prob=0.15,
            stimulus_error_prob=0.05,
        )
    )
    speech: FunctionSpec = field(
        default_factory=lambda: FunctionSpec(range_m=1.5, detection_prob=0.85, false_alarm_hz=0.01)
    )
    sound: FunctionSpec = field(
        default_factory=lambda: FunctionSpec(
            range_m=3.0,
            bearing_sigma_rad=math.radians(3.0),
            scan_hz=5.0,
            detection_prob=0.8,
            false_alarm_hz=0.2,
        )
    )
    face: FunctionSpec = field(
        default_factory=lambda: FunctionSpec(
            range_m=4.5,
            bearing_sigma_rad=math.radians(1.0),
            range_sigma_m=0.03,
            range_sigma_per_m2=0.02,
            range_rel_sigma=0.06,
            scan_hz=5.0,
            detection_prob=0.85,
            detection_fade_from_m=3.5,
            detection_prob_at_range=0.4,
            false_alarm_hz=0.1,
            facing_half_angle_rad=math.radians(60.0),
        )
    )

    def __post_init__(self) -> None:
        if self.tactile.sensor_bearings_rad == ():
            raise InputError(
                "needs the touch sensors' directions", where="field 'functions.tactile.sensor_bearings_deg'"
            )

    def by_index(self, k: int) -> FunctionSpec:
        return getattr(self, FUNCTIONS[k])

    def __iter__(self):
        return iter(getattr(self, n) for n in FUNCTIONS)


@dataclass(frozen=True, slots=True)
class PerFunction:
    """One number per function, in :data:`FUNCTIONS` order."""

    tactile: float
    speech: float
    sound: float
    face: float

    def __post_init__(self) -> None:
        for n in FUNCTIONS:
            _check(_finite(getattr(self, n)), n, f"must be a finite number, got {getattr(self, n)!r}")

    def array(self) -> np.ndarray:
        """(4,) values in :data:`FUNCTIONS` order."""
        return np.array([getattr(self, n) for n in FUNCTIONS], dtype=float)


@dataclass(frozen=True, slots=True)
class PaperParams:
    """The paper's friendliness space map (eqs. 1-5).

    ``damping_per_s`` are the d_k of eq. 1, ``comfort_damping_per_s`` d_C of eq. 4, ``W_L`` and
    ``W_C`` the weights of eq. 5 (the paper makes W_C > W_L). A band belongs to a function's
    effective area when the function covers at least ``band_cover_fraction`` of its radial
    extent, which reproduces Table 1 from the ranges of Sec. 2.1.2. A touch marks the intimate
    cells within ``tactile_half_width_rad`` of the touched sensor (Fig. 2, case 1).
    """

    damping_per_s: PerFunction = field(
        default_factory=lambda: PerFunction(tactile=0.3, speech=0.5, sound=0.5, face=0.2)
    )
    comfort_damping_per_s: float = 0.1
    W_L: float = 1.0
    W_C: float = 2.0
    nobody_threshold: float = 1.2
    tactile_half_width_rad: float = math.radians(45.0)
    band_cover_fraction: float = 0.5

    def __post_init__(self) -> None:
        _check(bool(np.all(self.damping_per_s.array() > 0)), "damping_per_s", "every d_k must be > 0")
        _check(
            _finite(self.comfort_damping_per_s) and self.comfort_damping_per_s > 0,
            "comfort_damping_per_s",
            f"must be > 0, got {self.comfort_damping_per_s!r}",
        )
        _check(_finite(self.W_L) and self.W_L > 0, "W_L", f"must be > 0, got {self.W_L!r}")
        _check(
            _finite(self.W_C) and self.W_C > self.W_L,
            "W_C",
            f"must be > W_L = {self.W_L} (paper Sec. 2.2.4), got {self.W_C!r}",
        )
        _check(_finite(self.nobody_threshold), "nobody_threshold", "must be a finite number")
        _check(
            _finite(self.tactile_half_width_rad) and 0 < self.tactile_half_width_rad <= math.pi,
            "tactile_half_width_deg",
            "must be in (0, 180]",
        )
        _check(
            _finite(self.band_cover_fraction) and 0 < self.band_cover_fraction <= 1,
            "band_cover_fraction",
            "must be in (0, 1]",
        )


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
            _check(
                _finite(getattr(self, f.name)),
                f.name,
                f"must be a finite number, got {getattr(self, f.name)!r}",
            )
        for n in ("hit_log_odds", "free_log_odds", "free_margin_m", "report_rate_hz", "silence_grace_s"):
            _check(getattr(self, n) >= 0, n, "must be >= 0")
        _check(self.tau_s > 0, "tau_s", "must be > 0")
        _check(self.unseen_mean_s > 0, "unseen_mean_s", "must be > 0")
        _check(0 <= self.unseen_prob <= 1, "unseen_prob", "must be a probability in [0, 1]")
        _check(0 < self.reset_mass <= 1, "reset_mass", "must be in (0, 1]")
        _check(self.clamp_min <= 0 <= self.clamp_max, "clamp_min", "need clamp_min <= 0 <= clamp_max")

    def silence(self, dt_s: np.ndarray) -> np.ndarray:
        """Log-odds lost after ``dt_s`` [s] (>= 0, any shape) without a report; 0 when off.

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
        q = self.unseen_prob
        a = -dt / self.unseen_mean_s + math.log(q) if q > 0 else np.full_like(dt, -np.inf)
        b = -self.report_rate_hz * dt + math.log1p(-q) if q < 1 else np.full_like(dt, -np.inf)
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
class TrackingParams:
    """The per-person position filters that locate the partner (:mod:`probdet.partner.track`).

    People either stand or walk (an interacting multiple model). Standing, the feet drift by
    ``stand_speed_sigma_m_s`` per axis [m/s] (weight shifts); walking, the feet's velocity is
    an Ornstein-Uhlenbeck process of spread ``walk_speed_sigma_m_s`` [m/s] kept for
    ``walk_speed_tau_s`` [s]. A standing person starts walking at the rate ``start_walk_hz``
    and a walking one stops at ``stop_walk_hz`` [1/s]. The head, where faces are located,
    sways around the feet by ``sway_sigma_m`` per axis [m] over ``sway_tau_s`` [s].
    A face report joins the nearest track within the chi-square gate ``gate_chi2`` (2 degrees
    of freedom), else starts one with a feet-position spread of ``new_sigma_m`` [m]; a touch
    constrains the most likely toucher when its weight (probability within reach times the
    touched direction's likelihood) reaches ``min_touch_weight``; tracks whose position spread
    exceeds ``drop_sigma_m`` [m] are dropped.
    """

    stand_speed_sigma_m_s: float = 0.005
    walk_speed_sigma_m_s: float = 0.7
    walk_speed_tau_s: float = 2.0
    start_walk_hz: float = 0.1
    stop_walk_hz: float = 0.3
    sway_sigma_m: float = 0.025
    sway_tau_s: float = 1.5
    gate_chi2: float = 13.8
    new_sigma_m: float = 1.0
    min_touch_weight: float = 0.05
    drop_sigma_m: float = 1.0

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            _check(_finite(v) and v > 0, f.name, f"must be a finite number > 0, got {v!r}")
        _check(self.min_touch_weight <= 1, "min_touch_weight", "must be in (0, 1]")


@dataclass(frozen=True, slots=True)
class EvidenceParams:
    """Our decaying evidence grid (DESIGN.md "The evidence grid"; docs/partner.md).

    Friendliness of a cell is ``p * (W_L * (proximity + engagement) + W_C * comfort)`` with
    ``p`` the occupancy probability, ``proximity = proximity_gain * exp(-band middle /
    proximity_scale_m)``, ``engagement`` in [0, 1] raised by recognised speech and ``comfort``
    in [-1, 1] raised or lowered by touch stimuli. The reported cell is the one holding the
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
    proximity_gain: float = 0.7
    proximity_scale_m: float = 1.5
    engagement_gain: float = 0.5
    engagement_tau_s: float = 10.0
    speech_sound_window_s: float = 2.0
    comfort_gain: float = 0.6
    comfort_tau_s: float = 20.0
    comfort_reach_m: float = 1.2
    nobody_threshold: float = 0.25
    release_threshold: float = 0.2
    switch_margin: float = 0.15
    min_occupancy: float = 0.5
    position_tau_s: float = 0.5
    settle_tau_s: float = 4.0
    move_gate_m: float = 0.1

    def __post_init__(self) -> None:
        for f in fields(self):
            if f.name not in ("functions", "tracking"):
                _check(
                    _finite(getattr(self, f.name)),
                    f.name,
                    f"must be a finite number, got {getattr(self, f.name)!r}",
                )
        _check(0 < self.prior_prob < 1, "prior_prob", f"must be in (0, 1), got {self.prior_prob}")
        lp = math.log(self.prior_prob / (1 - self.prior_prob))
        _check(
            self.log_odds_min < lp < self.log_odds_max,
            "log_odds_min",
            f"need log_odds_min < logit(prior_prob) = {lp:.3f} < log_odds_max",
        )
        _check(self.W_L > 0, "W_L", "must be > 0")
        _check(self.W_C > self.W_L, "W_C", f"must be > W_L = {self.W_L}, got {self.W_C}")
        for n in (
            "proximity_scale_m",
            "engagement_tau_s",
            "comfort_tau_s",
            "speech_sound_window_s",
            "position_tau_s",
            "settle_tau_s",
        ):
            _check(getattr(self, n) > 0, n, "must be > 0")
        for n in (
            "proximity_gain",
            "engagement_gain",
            "comfort_gain",
            "comfort_reach_m",
            "switch_margin",
            "move_gate_m",
        ):
            _check(getattr(self, n) >= 0, n, "must be >= 0")
        _check(0 <= self.min_occupancy < 1, "min_occupancy", "must be in [0, 1)")
        _check(
            self.release_threshold <= self.nobody_threshold,
            "release_threshold",
            "must be <= nobody_threshold (hysteresis)",
        )


@dataclass(frozen=True, slots=True)
class SensorModel:
    """A ``models/sensors/*.yaml`` file: the functions and both methods' parameters.

    ``SensorModel()`` is the shipped ``models/sensors/default.yaml`` (a test keeps them equal).
    """

    functions: Functions = field(default_factory=Functions)
    paper: PaperParams = field(default_factory=PaperParams)
    evidence: EvidenceParams = field(default_factory=EvidenceParams)
