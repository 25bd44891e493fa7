"""The robot's four interaction functions: effective areas, errors and rates (paper Table 1, Sec. 2.1.2).

Also the field checks every partner parameter class shares.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from probdet.errors import InputError

__all__ = ["FUNCTIONS", "FunctionSpec", "Functions", "PerFunction", "check_field", "is_finite_number"]

FUNCTIONS: tuple[str, ...] = ("tactile", "speech", "sound", "face")


def check_field(cond: bool, name: str, problem: str) -> None:
    """Raise an InputError naming the field ``name`` (its file key) unless ``cond`` holds."""
    if not cond:
        raise InputError(problem, where=f"field '{name}'")


def is_finite_number(v: object) -> bool:
    """True for a finite int or float that is not a bool."""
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
                check_field(all(is_finite_number(x) for x in self.sensor_bearings_rad), f.name, "must be finite angles")
                continue
            check_field(
                is_finite_number(v) or (f.name == "detection_fade_from_m" and v == math.inf),
                f.name,
                f"must be a finite number, got {v!r}",
            )
            shown = f"{v:g} rad ({math.degrees(v):g} deg)" if f.name.endswith("_rad") else f"{v}"  # both units
            check_field(v >= 0, f.name, f"must be >= 0, got {shown}")
        check_field(self.range_m > 0, "range_m", f"must be > 0, got {self.range_m}")
        for name in ("detection_prob", "detection_prob_at_range", "adjacent_touch_prob", "stimulus_error_prob"):
            check_field(getattr(self, name) <= 1, name, f"must be a probability in [0, 1], got {getattr(self, name)}")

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
            range_m=3.0, bearing_sigma_rad=math.radians(3.0), scan_hz=5.0, detection_prob=0.8, false_alarm_hz=0.2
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
            check_field(is_finite_number(getattr(self, n)), n, f"must be a finite number, got {getattr(self, n)!r}")

    def array(self) -> np.ndarray:
        """(4,) values in :data:`FUNCTIONS` order."""
        return np.array([getattr(self, n) for n in FUNCTIONS], dtype=float)
