"""The factor ranges of the randomised scene (``probdet simulate random``) and their checking.

Every factor of :func:`probdet.sim.random_draw.draw_factors` is drawn from a range, a probability
or a set of choices listed in :data:`DEFAULT_RANGES`, grouped as docs/simulator.md documents them
(camera, room, statics, movers, ego, odometry, light). An experiment's ``sim.random:`` block
overrides any of them (:func:`parse_random_ranges`); each override is checked against
:data:`LIMITS`, the widest values the simulator can render plausibly.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

from probdet.errors import InputError

__all__ = ["DEFAULT_RANGES", "LIMITS", "CHOICES", "parse_random_ranges", "merged_ranges", "ranges_to_mapping"]

# group -> key -> (lo, hi) for a uniform range, a float for a probability, a tuple of str for choices
DEFAULT_RANGES: dict[str, dict[str, Any]] = {
    "camera": {
        "focal_px": (200.0, 340.0),  # focal length at 320x240 [px]; doubled at 640x480
        "mirrors": ("default", "steep", "compact"),
        "focus_height_m": (0.9, 1.3),  # mirror focus above the floor [m]
        "centre_offset_px": (0.0, 3.0),  # mirror axis off the image centre [px] (at 320x240)
        "p_vga": 0.2,  # probability of 640x480 rather than 320x240
        "horizon_fraction": (0.8, 0.985),  # r_max_px as a fraction of the horizon radius (or the image)
        "p_wide": 0.15,  # probability of a wide mirror whose rim lies beyond the horizon (walls and ceiling)
        "wide_fraction": (1.02, 1.2),  # ... its r_max_px as a fraction of the horizon radius (cut to the image)
    },
    "room": {
        "floor_kinds": ("plain", "tiles", "carpet", "planks"),
        "gradient": (0.0, 0.25),  # brightness change across the room [1]
        "light_pools": (0, 3),  # number of pools of light on the floor
        "pool_gain": (0.1, 0.35),  # brightness added at a pool's centre [1]
        "p_floor_like_wall": 0.3,  # probability of walls and skirting close to the floor's grey
        "floor_like_grey": (15.0, 30.0),  # grey-level distance of a floor-like colour from the floor
        "margin_m": (1.8, 4.5),  # room walls beyond the robot's route, each side [m]
        "p_glossy": 0.25,  # probability of a glossy floor that reflects the ceiling lamps
        "lamps": (1, 3),  # ceiling lamps reflected by a glossy floor
        "gloss_strength": (40.0, 140.0),  # a lamp's highlight at normal incidence [grey levels]
        "gloss_spread_rad": (0.04, 0.15),  # angular width of the highlight (roughness) [rad]
    },
    "statics": {
        "count": (0, 15),
        "kinds": ("box", "cylinder", "table", "chair"),
        "p_floor_coloured": 0.25,
        "p_behind": 0.4,  # probability that an object is placed right behind an earlier one
    },
    "movers": {
        "people": (0, 3),
        "p_other_robot": 0.2,
        "patterns": ("crossing", "approaching", "following", "parallel"),
        "walk_speed_m_s": (0.5, 1.5),
        "run_speed_m_s": (2.0, 3.5),
        "p_run": 0.25,
        "p_stop_and_go": 0.3,
        "p_floor_like_clothes": 0.2,
    },
    "ego": {
        "patterns": ("straight", "arc", "turn_in_place", "stop_and_go", "reverse"),
        "speed_m_s": (0.2, 0.5),
        "turn_rate_rad_s": (0.2, 1.0),
    },
    "odometry": {
        "wheel_radius_error": (-0.03, 0.03),  # both wheels report this much too far [1]
        "wheel_base_error": (-0.025, 0.025),  # assumed wheel base off by this fraction [1]
        "left_right_difference": (-0.007, 0.007),  # left wheel radius minus right, relative [1]
        "noise_scale": (0.5, 2.0),  # multiplies the default model's per-step sigmas
        "p_slip": 0.1,
        "slip_extra": (0.05, 0.10),  # wheels over-report this much during a slip burst [1]
    },
    "light": {
        "p_gain_ramp": 0.5,
        "gain_ramp": (-0.3, 0.3),  # exposure change over the ramp [1]
        "flicker_amplitude": (0.0, 0.04),  # relative gain modulation [1]
        "flicker_hz": (0.5, 3.0),
        "noise_sigma": (1.0, 4.0),  # pixel noise [grey levels]
        "p_cast_shadows": 0.6,  # probability that the light casts shadows on the floor
        "shadow_strength": (0.4, 1.0),  # 1: one sharp light; less: several or diffuse lights [1]
        "p_motion_blur": 0.3,  # probability of an exposure long enough to blur motion
        "exposure_ms": (4.0, 20.0),  # the shutter time then [ms]
    },
}

CHOICES: dict[tuple[str, str], tuple[str, ...]] = {
    ("camera", "mirrors"): ("default", "steep", "compact"),
    ("room", "floor_kinds"): ("plain", "tiles", "carpet", "planks"),
    ("statics", "kinds"): ("box", "cylinder", "table", "chair"),
    ("movers", "patterns"): ("crossing", "approaching", "following", "parallel"),
    ("ego", "patterns"): ("straight", "arc", "turn_in_place", "stop_and_go", "reverse"),
}

# the widest range a sim.random override may ask for, per (group, key)
LIMITS: dict[tuple[str, str], tuple[float, float]] = {
    ("camera", "focal_px"): (150.0, 420.0),
    ("camera", "focus_height_m"): (0.6, 1.6),
    ("camera", "centre_offset_px"): (0.0, 6.0),
    ("camera", "horizon_fraction"): (0.5, 0.99),
    ("camera", "wide_fraction"): (1.0, 1.3),
    ("room", "gradient"): (0.0, 0.5),
    ("room", "light_pools"): (0, 6),
    ("room", "pool_gain"): (0.0, 0.6),
    ("room", "floor_like_grey"): (0.0, 80.0),
    ("room", "margin_m"): (1.0, 8.0),
    ("room", "lamps"): (1, 6),
    ("room", "gloss_strength"): (0.0, 255.0),
    ("room", "gloss_spread_rad"): (0.01, 0.5),
    ("statics", "count"): (0, 25),
    ("movers", "people"): (0, 4),
    ("movers", "walk_speed_m_s"): (0.3, 2.0),
    ("movers", "run_speed_m_s"): (1.5, 4.5),
    ("ego", "speed_m_s"): (0.1, 0.8),
    ("ego", "turn_rate_rad_s"): (0.1, 1.2),
    ("odometry", "wheel_radius_error"): (-0.1, 0.1),
    ("odometry", "wheel_base_error"): (-0.1, 0.1),
    ("odometry", "left_right_difference"): (-0.03, 0.03),
    ("odometry", "noise_scale"): (0.0, 5.0),
    ("odometry", "slip_extra"): (0.0, 0.3),
    ("light", "gain_ramp"): (-0.5, 0.5),
    ("light", "flicker_amplitude"): (0.0, 0.15),
    ("light", "flicker_hz"): (0.1, 10.0),
    ("light", "noise_sigma"): (0.0, 10.0),
    ("light", "shadow_strength"): (0.0, 1.0),
    ("light", "exposure_ms"): (0.0, 40.0),
}
_INTEGER = {("room", "light_pools"), ("room", "lamps"), ("statics", "count"), ("movers", "people")}


def _number(v: Any, where: str, *, integer: bool) -> float | int:
    if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
        raise InputError(f"must be a finite number, got {v!r}", where=f"key '{where}'")
    if integer and not float(v).is_integer():
        raise InputError(f"must be a whole number, got {v!r}", where=f"key '{where}'")
    return int(v) if integer else float(v)


def _value(group: str, key: str, raw: Any, where: str) -> Any:
    default = DEFAULT_RANGES[group][key]
    if isinstance(default, float):  # a probability
        p = _number(raw, where, integer=False)
        if not 0.0 <= p <= 1.0:
            raise InputError(f"is a probability and must be in [0, 1], got {raw!r}", where=f"key '{where}'")
        return float(p)
    if isinstance(default[0], str):  # choices
        allowed = CHOICES[(group, key)]
        if not isinstance(raw, list | tuple) or not raw:
            raise InputError(f"must be a non-empty list of {', '.join(allowed)}", where=f"key '{where}'")
        for v in raw:
            if v not in allowed:
                raise InputError(f"{v!r} is not one of {', '.join(allowed)}", where=f"key '{where}'")
        return tuple(dict.fromkeys(str(v) for v in raw))
    if not isinstance(raw, list | tuple) or len(raw) != 2:
        raise InputError(f"must be a range [low, high], got {raw!r}", where=f"key '{where}'")
    integer = (group, key) in _INTEGER
    lo, hi = (_number(v, where, integer=integer) for v in raw)
    lim = LIMITS[(group, key)]
    if not lo <= hi:
        raise InputError(f"needs low <= high, got [{lo}, {hi}]", where=f"key '{where}'")
    if lo < lim[0] or hi > lim[1]:
        raise InputError(
            f"must lie within [{lim[0]:g}, {lim[1]:g}] (what the simulator renders plausibly), got [{lo:g}, {hi:g}]",
            where=f"key '{where}'",
        )
    return (lo, hi)


def parse_random_ranges(mapping: Any, *, where: str = "sim.random") -> tuple[tuple[str, Any], ...]:
    """The overrides of a ``sim.random:`` block as sorted ``("group.key", value)`` pairs.

    Errors name the key path under ``where``.

    Examples
    --------
    >>> parse_random_ranges({"camera": {"focal_px": [250, 300]}})
    (('camera.focal_px', (250.0, 300.0)),)
    >>> parse_random_ranges({"camera": {"focal": [250, 300]}})  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    probdet.errors.InputError: key 'sim.random.camera.focal': unknown key; valid keys are focal_px, ...
    """
    if not isinstance(mapping, Mapping):
        raise InputError(f"must be a mapping of factor groups, got {mapping!r}", where=f"key '{where}'")
    out: dict[str, Any] = {}
    for group, sub in mapping.items():
        if group not in DEFAULT_RANGES:
            raise InputError(f"unknown key; valid keys are {', '.join(DEFAULT_RANGES)}", where=f"key '{where}.{group}'")
        if not isinstance(sub, Mapping):
            raise InputError(f"must be a mapping, got {sub!r}", where=f"key '{where}.{group}'")
        for key, raw in sub.items():
            w = f"{where}.{group}.{key}"
            if key not in DEFAULT_RANGES[group]:
                raise InputError(f"unknown key; valid keys are {', '.join(DEFAULT_RANGES[group])}", where=f"key '{w}'")
            out[f"{group}.{key}"] = _value(group, key, raw, w)
    return tuple(sorted(out.items()))


def merged_ranges(overrides: tuple[tuple[str, Any], ...] = ()) -> dict[str, dict[str, Any]]:
    """:data:`DEFAULT_RANGES` with ``overrides`` (from :func:`parse_random_ranges`) applied."""
    out = {g: dict(v) for g, v in DEFAULT_RANGES.items()}
    for path, value in overrides:
        group, key = path.split(".", 1)
        out[group][key] = value
    return out


def ranges_to_mapping(overrides: tuple[tuple[str, Any], ...]) -> dict[str, dict[str, Any]]:
    """The nested ``sim.random:`` mapping (lists for ranges and choices) that parses back to ``overrides``."""
    out: dict[str, dict[str, Any]] = {}
    for path, value in overrides:
        group, key = path.split(".", 1)
        out.setdefault(group, {})[key] = list(value) if isinstance(value, tuple) else value
    return out
