"""The draw of a randomised scene: every factor's value for one seed, as plain data.

:func:`draw_factors` turns (seed, ranges) into a nested mapping of numbers, strings and lists:
the camera, the room, the robot's route, the static objects, the movers, the odometry errors and
the light. Nothing is rendered here; :mod:`probdet.sim.random_build` makes the simulation from the
mapping, and the mapping is what ``scenario.yaml`` holds, so results can be binned by factor. The
ranges are those of :mod:`probdet.sim.random_ranges` (docs/simulator.md has them as tables).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from probdet.sim.motion import Route, Waypoint
from probdet.sim.random_effects import draw_effects
from probdet.sim.random_elements import (
    _FREE,
    DURATION_S,
    FPS,
    MIRRORS,
    _camera,
    _ego,
    _i,
    _mover,
    _r,
    _room,
    _statics,
    _u,
    grey,
    route_segments,
)
from probdet.sim.random_ranges import merged_ranges
from probdet.sim.simulation import streams
from probdet.sim.world import polyline_samples

__all__ = [
    "draw_factors",
    "MIRRORS",
    "DURATION_S",
    "FPS",
    "route_segments",
    "mover_route",
    "occlusions",
    "grey",
    "FORMAT",
]

FORMAT = "probdet-random-scene/1"


def occlusions(statics: list[dict[str, Any]]) -> int:
    """Static objects partly or wholly hidden by a nearer one, seen from the robot's start (the origin)."""
    if len(statics) < 2:
        return 0
    xy = np.array([[s["x"], s["y"]] for s in statics])
    r = np.array([s["radius_m"] for s in statics])
    d = np.hypot(xy[:, 0], xy[:, 1])
    phi = np.arctan2(xy[:, 1], xy[:, 0])
    half = np.arcsin(np.clip(r / d, 0.0, 1.0))
    gap = np.abs((phi[:, None] - phi[None, :] + np.pi) % (2 * np.pi) - np.pi)
    hides = (gap < half[:, None] + half[None, :]) & (d[:, None] < d[None, :])  # [i, j]: i hides j
    return int(hides.any(axis=0).sum())


def _widen(camera: dict[str, Any], fraction: float) -> None:
    """A wide mirror: the camera's rim ``fraction`` of its horizon radius out, cut to the image (2 px margin), where
    the image leaves room beyond the horizon (else the camera is left as drawn)."""
    cx, cy, w, h = camera["cx"], camera["cy"], camera["width"], camera["height"]
    limit = min(cx, w - cx, cy, h - cy) - 2.0
    horizon = camera["horizon_px"]
    r_max = math.floor(min(fraction * horizon, limit))
    if r_max > horizon + 1.0:
        camera["r_max_px"] = float(r_max)
        camera["horizon_fraction"] = _r(r_max / horizon, 3)


def draw_factors(seed: int, overrides: tuple[tuple[str, Any], ...] = ()) -> dict[str, Any]:
    """Every factor of the randomised scene for ``seed`` (plain data, ``scenario.yaml``).

    Parameters
    ----------
    seed : int
        Non-negative; the same seed and ``overrides`` give the same mapping.
    overrides : tuple of (str, value)
        From :func:`probdet.sim.random_ranges.parse_random_ranges` (a ``sim.random:`` block).
    """
    R = merged_ranges(overrides)
    rng = streams("random", seed)["layout"]
    camera = _camera(rng, R["camera"])
    ego = _ego(rng, R["ego"])
    t = np.arange(int(DURATION_S * FPS)) / FPS
    poses = route_segments(ego["segments"]).poses(t)
    room = _room(rng, R["room"], poses)
    floor, flg = room["floor_bgr"], R["room"]["floor_like_grey"]
    rm = R["movers"]
    movers = []
    n_people = _i(rng, rm["people"])
    kinds = [False] * n_people + ([True] if rng.random() < rm["p_other_robot"] else [])
    for robot in kinds:
        for _ in range(10):  # redraw a route that would run into the robot
            m = _mover(rng, rm, room, poses, t, robot, floor, flg)
            if _closest_m(m, poses, t) > (m.get("body_radius_m", 0.45) + 0.35) and not _in_free_space(m):
                movers.append(m)
                break
    free = np.stack(np.meshgrid(np.linspace(*_FREE[0], 11), np.linspace(*_FREE[1], 21)), -1).reshape(-1, 2)
    keep = [(poses[:, :2], 0.6), (free, 0.1)]
    keep += [(polyline_samples(np.array(m["waypoints"])), 0.8) for m in movers]
    statics = _statics(rng, R["statics"], room, keep, floor, flg)
    ro = R["odometry"]
    slip = None
    if rng.random() < ro["p_slip"]:
        slip = {
            "t_start_s": _r(rng.uniform(1.0, DURATION_S - 2.0)),
            "duration_s": _r(rng.uniform(0.5, 1.5)),
            "extra": _r(_u(rng, ro["slip_extra"])),
        }
    odometry = {
        "wheel_radius_error": _r(_u(rng, ro["wheel_radius_error"]), 5),
        "wheel_base_error": _r(_u(rng, ro["wheel_base_error"]), 5),
        "left_right_difference": _r(_u(rng, ro["left_right_difference"]), 5),
        "noise_scale": _r(_u(rng, ro["noise_scale"]), 3),
        "slip": slip,
    }
    rl = R["light"]
    ramp = None
    if rng.random() < rl["p_gain_ramp"]:
        ramp = {
            "t_start_s": _r(rng.uniform(0.5, DURATION_S - 2.0)),
            "duration_s": _r(rng.uniform(0.5, 3.0)),
            "factor": _r(1.0 + _u(rng, rl["gain_ramp"])),
        }
    light = {
        "white_balance": [_r(v) for v in rng.uniform(0.97, 1.03, 3) * rng.uniform(0.9, 1.1)],
        "gain_ramp": ramp,
        "flicker_amplitude": _r(_u(rng, rl["flicker_amplitude"])),
        "flicker_hz": _r(_u(rng, rl["flicker_hz"])),
        "flicker_phase_rad": _r(rng.uniform(0, 2 * math.pi)),
        "noise_sigma": _r(_u(rng, rl["noise_sigma"]), 3),
    }
    fx = draw_effects(seed, R, room)
    room["gloss"] = fx["gloss"]
    light["cast_shadow_strength"] = fx["cast_shadow_strength"]
    light["exposure_ms"] = fx["exposure_ms"]
    if fx["wide_fraction"] is not None:
        _widen(camera, fx["wide_fraction"])
    out = {
        "format": FORMAT,
        "seed": int(seed),
        "duration_s": DURATION_S,
        "fps": FPS,
        "camera": camera,
        "ego": ego,
        "room": room,
        "statics": statics,
        "movers": movers,
        "odometry": odometry,
        "light": light,
    }
    out["bins"] = _bins(out, poses, t)
    return out


def mover_route(mover: dict[str, Any]) -> Route:
    """The :class:`Route` of a mover of the draw (a pause at the middle waypoint when it has three)."""
    wps = mover["waypoints"]
    out = [Waypoint(wps[0][0], wps[0][1])]
    for k, (x, y) in enumerate(wps[1:], start=1):
        out.append(
            Waypoint(x, y, speed_m_s=mover["speed_m_s"], pause_s=mover["pause_s"] if 0 < k < len(wps) - 1 else 0.0)
        )
    return Route(tuple(out), start_s=mover["start_s"])


def _closest_m(mover: dict[str, Any], poses: np.ndarray, t: np.ndarray) -> float:
    """Closest approach [m] of the mover's centre to the robot over the sequence."""
    xy = mover_route(mover).state(t).xy
    return float(np.min(np.hypot(*(xy - poses[:, :2]).T)))


def _in_free_space(mover: dict[str, Any], margin: float = 0.45) -> bool:
    x, y = mover["waypoints"][0]
    return _FREE[0][0] - margin < x < _FREE[0][1] + margin and _FREE[1][0] - margin < y < _FREE[1][1] + margin


def _bins(f: dict[str, Any], poses: np.ndarray, t: np.ndarray) -> dict[str, Any]:
    """The summary factors results are binned by (docs/simulator.md, 'Factors for binning')."""
    floor = grey(f["room"]["floor_bgr"])
    low = [s["colour_bgr"] for s in f["statics"]]
    low += [m["shoes_bgr"] for m in f["movers"] if m["kind"] == "person"]
    low += [m["trousers_bgr"] for m in f["movers"] if m["kind"] == "person"]
    if f["room"]["skirting_bgr"] is not None:
        low.append(f["room"]["skirting_bgr"])
    dist = min((abs(grey(c) - floor) for c in low), default=None)
    o = f["odometry"]
    ranges = [_closest_m(m, poses, t) for m in f["movers"]]
    return {
        "focal_px": _r(f["camera"]["focal_px"] * 320.0 / f["camera"]["width"], 1),
        "colour_distance": None if dist is None else _r(dist, 1),
        "turn_rate_rad_s": f["ego"]["turn_rate_rad_s"],
        "odometry_error_pct": _r(
            100 * max(abs(o["wheel_radius_error"]), abs(o["wheel_base_error"]), (o["slip"] or {}).get("extra", 0.0)), 2
        ),
        "occlusions": occlusions(f["statics"]),
        "mover_speed_m_s": max((m["speed_m_s"] for m in f["movers"]), default=0.0),
        "mover_range_m": _r(min(ranges), 2) if ranges else None,
        "glossy_floor": int(f["room"]["gloss"] is not None),
        "cast_shadows": f["light"]["cast_shadow_strength"],
        "exposure_ms": f["light"]["exposure_ms"],
        "wide_mirror": int(f["camera"]["r_max_px"] > f["camera"]["horizon_px"]),
    }
