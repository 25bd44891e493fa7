"""The draws of each element of a randomised scene (:mod:`probdet.sim.random_draw`), as plain data.

One function per element: the camera, the robot's route (``ego``), the room, the movers and the
static objects, each drawn from its ranges (:mod:`probdet.sim.random_ranges`) with the layout
generator, plus the colour palettes and small helpers they share. Lengths are in metres, times in
seconds, angles in radians, colours BGR.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from probdet.sim.motion import Arc, Drive, RobotRoute, Rotate, Wait
from probdet.sim.palettes import CLOTHES_BGR, FLOORS_BGR, TROUSERS_BGR, WALLS_BGR

__all__ = ["MIRRORS", "DURATION_S", "FPS", "route_segments", "grey"]

DURATION_S = 6.0
FPS = 30.0
# mirror designs (b, c) [m]: the default camera's, the `steep` camera's, and a more compact one
MIRRORS = {"default": (0.0234, 0.0365), "steep": (0.030, 0.040), "compact": (0.0200, 0.0360)}
# the fixed scenes' palettes, with a neutral grey floor and two more shirt colours
_FLOORS = (*FLOORS_BGR, (110, 110, 112))
_WALLS = WALLS_BGR
_COLOURS = (*CLOTHES_BGR, (60, 110, 160), (180, 80, 40))
_TROUSERS = TROUSERS_BGR
_FREE = ((-0.5, 0.5), (-1.0, 1.0))  # the free-space rectangle, robot frame at frame 0 [m]


def grey(bgr: Any) -> float:
    """Grey level (BT.601 luma) of a BGR colour."""
    b, g, r = (float(v) for v in bgr)
    return 0.114 * b + 0.587 * g + 0.299 * r


def _r(v: float, nd: int = 4) -> float:
    return float(round(float(v), nd))


def _u(rng: np.random.Generator, lohi: tuple) -> float:
    return float(rng.uniform(lohi[0], lohi[1])) if lohi[1] > lohi[0] else float(lohi[0])


def _i(rng: np.random.Generator, lohi: tuple) -> int:
    return int(rng.integers(int(lohi[0]), int(lohi[1]) + 1))


def _pick(rng: np.random.Generator, choices: tuple) -> Any:
    return choices[int(rng.integers(len(choices)))]


def _col(rng: np.random.Generator, base: Any, amount: float) -> list[float]:
    c = np.clip(np.asarray(base, dtype=float) + rng.uniform(-amount, amount, 3), 0, 255)
    return [float(round(v)) for v in c]


def _floor_like(rng: np.random.Generator, floor_bgr: list[float], lohi: tuple) -> list[float]:
    """A colour ``lohi`` grey levels brighter or darker than the floor (same hue, 3 levels of jitter)."""
    d = _u(rng, lohi) * (1.0 if rng.random() < 0.5 else -1.0)
    if not 0 <= grey(floor_bgr) + d <= 255:
        d = -d
    return [float(round(np.clip(v + d + rng.uniform(-3, 3), 0, 255))) for v in floor_bgr]


def _camera(rng: np.random.Generator, rc: dict) -> dict[str, Any]:
    vga = bool(rng.random() < rc["p_vga"])
    s = 2.0 if vga else 1.0
    w, h = (640, 480) if vga else (320, 240)
    mirror = str(_pick(rng, rc["mirrors"]))
    b, c = MIRRORS[mirror]
    f = _u(rng, rc["focal_px"]) * s
    off = _u(rng, rc["centre_offset_px"]) * s
    a = float(rng.uniform(-math.pi, math.pi))
    cx, cy = w / 2 + off * math.cos(a), h / 2 + off * math.sin(a)
    horizon = f * (c * c - b * b) / (2 * b * c)
    image_limit = min(cx, w - cx, cy, h - cy) - 2.0
    frac = _u(rng, rc["horizon_fraction"])
    r_max = math.floor(min(frac * horizon, image_limit))
    return {
        "mirror": mirror,
        "b": b,
        "c": c,
        "focal_px": _r(f, 2),
        "focus_height_m": _r(_u(rng, rc["focus_height_m"]), 3),
        "cx": _r(cx, 2),
        "cy": _r(cy, 2),
        "width": w,
        "height": h,
        "r_max_px": float(r_max),
        "horizon_px": _r(horizon, 2),
        "horizon_fraction": _r(r_max / horizon, 3),
    }


def _ego(rng: np.random.Generator, re: dict) -> dict[str, Any]:
    pattern = str(_pick(rng, re["patterns"]))
    v = _u(rng, re["speed_m_s"])
    w = _u(rng, re["turn_rate_rad_s"])
    sign = 1.0 if rng.random() < 0.5 else -1.0
    T = DURATION_S + 1.0
    t1 = float(rng.uniform(1.0, 2.5))
    if pattern == "straight":
        segs = [("drive", v * T, v)]
    elif pattern == "arc":
        radius = max(v / w, 0.3)
        segs = [("drive", v * t1, v), ("arc", sign * (T - t1) * v / radius, radius, v)]
    elif pattern == "turn_in_place":
        segs = [("rotate", sign * w * T, w)]
    elif pattern == "stop_and_go":
        segs = [("drive", v * t1, v), ("wait", float(rng.uniform(0.8, 2.0))), ("drive", v * T, v)]
    else:  # reverse
        segs = [("drive", v * t1, v), ("wait", float(rng.uniform(0.3, 0.8))), ("drive", -0.8 * v * T, 0.8 * v)]
    segs = [tuple([s[0], *(_r(x) for x in s[1:])]) for s in segs]
    turn = {"straight": 0.0, "stop_and_go": 0.0, "reverse": 0.0, "turn_in_place": w}.get(pattern)
    if turn is None:
        turn = v / max(v / w, 0.3)
    return {"pattern": pattern, "speed_m_s": _r(v), "turn_rate_rad_s": _r(turn), "segments": [list(s) for s in segs]}


def route_segments(segments: list) -> RobotRoute:
    """The :class:`RobotRoute` of an ``ego.segments`` list of the draw."""
    out = []
    make = {"drive": Drive, "arc": Arc, "rotate": Rotate, "wait": Wait}
    for kind, *a in segments:
        out.append(make[kind](*a))
    return RobotRoute(tuple(out))


def _room(rng: np.random.Generator, rr: dict, poses: np.ndarray) -> dict[str, Any]:
    lo, hi = poses[:, :2].min(axis=0), poses[:, :2].max(axis=0)
    m = [_u(rng, rr["margin_m"]) for _ in range(4)]
    kind = str(_pick(rng, rr["floor_kinds"]))
    floor = _col(rng, _pick(rng, _FLOORS), 12)
    like = bool(rng.random() < rr["p_floor_like_wall"])
    walls = [
        _floor_like(rng, floor, rr["floor_like_grey"]) if like else _col(rng, _pick(rng, _WALLS), 10) for _ in range(4)
    ]
    skirting = _floor_like(rng, floor, rr["floor_like_grey"]) if like else None
    pools = [
        {
            "x": _r(rng.uniform(lo[0] - m[0] / 2, hi[0] + m[1] / 2)),
            "y": _r(rng.uniform(lo[1] - m[2] / 2, hi[1] + m[3] / 2)),
            "sigma_m": _r(rng.uniform(0.4, 1.0)),
            "gain": _r(_u(rng, rr["pool_gain"])),
        }
        for _ in range(_i(rng, rr["light_pools"]))
    ]
    return {
        "x0": _r(lo[0] - m[0]),
        "x1": _r(hi[0] + m[1]),
        "y0": _r(lo[1] - m[2]),
        "y1": _r(hi[1] + m[3]),
        "wall_height_m": _r(rng.uniform(2.4, 3.0)),
        "floor_kind": kind,
        "floor_bgr": floor,
        "tile_m": _r(rng.uniform(0.3, 0.6)),
        "speckle": _r(rng.uniform(8.0, 12.0) if kind == "carpet" else rng.uniform(3.0, 7.0)),
        "gradient": _r(_u(rng, rr["gradient"])),
        "gradient_dir_rad": _r(rng.uniform(-math.pi, math.pi)),
        "pools": pools,
        "floor_like_walls": like,
        "wall_bgr": walls,
        "skirting_bgr": skirting,
    }


def _clip_room(room: dict, x: float, y: float, margin: float = 0.55) -> tuple[float, float]:
    return (
        _r(min(max(x, room["x0"] + margin), room["x1"] - margin)),
        _r(min(max(y, room["y0"] + margin), room["y1"] - margin)),
    )


def _mover(
    rng: np.random.Generator,
    rm: dict,
    room: dict,
    poses: np.ndarray,
    t: np.ndarray,
    robot: bool,
    floor: list[float],
    floor_like_grey: tuple,
) -> dict[str, Any]:
    pattern = str(_pick(rng, rm["patterns"]))
    run = (not robot) and bool(rng.random() < rm["p_run"])
    v = float(rng.uniform(0.3, 0.8)) if robot else _u(rng, rm["run_speed_m_s" if run else "walk_speed_m_s"])
    side = 1.0 if rng.random() < 0.5 else -1.0
    start = float(rng.uniform(0.0, 1.5))
    if pattern == "crossing":
        tc = float(rng.uniform(1.5, DURATION_S - 1.0))
        k = int(min(len(t) - 1, round(tc * FPS)))
        x, y, th = poses[k]
        d = float(rng.uniform(1.2, 3.0))
        px, py = x + d * math.cos(th), y + d * math.sin(th)
        lx, ly = -math.sin(th) * side * 2.5, math.cos(th) * side * 2.5
        pts = [(px - lx, py - ly), (px + lx, py + ly)]
        start = max(0.0, tc - 2.5 / v)
    elif pattern == "approaching":
        lat = side * float(rng.uniform(0.6, 1.5))
        pts = [(float(rng.uniform(4.5, 6.5)), lat), (-3.0, lat)]
    elif pattern == "following":
        lat = side * float(rng.uniform(0.7, 1.5))
        pts = [(-float(rng.uniform(1.5, 3.0)), lat), (8.0, lat)]
    else:  # parallel, either way
        lat = side * float(rng.uniform(1.5, 3.0))
        pts = [(-3.0, lat), (7.0, lat)][:: 1 if rng.random() < 0.5 else -1]
    pts = [_clip_room(room, px, py) for px, py in pts]
    pause = 0.0
    if rng.random() < rm["p_stop_and_go"]:
        a = float(rng.uniform(0.35, 0.65))
        mid = (_r(pts[0][0] + a * (pts[1][0] - pts[0][0])), _r(pts[0][1] + a * (pts[1][1] - pts[0][1])))
        pts = [pts[0], mid, pts[1]]
        pause = _r(rng.uniform(0.5, 1.5))
    out: dict[str, Any] = {
        "kind": "robot" if robot else "person",
        "pattern": pattern,
        "running": run,
        "speed_m_s": _r(v),
        "start_s": _r(start),
        "pause_s": pause,
        "waypoints": [list(p) for p in pts],
    }
    if robot:
        out.update(body_radius_m=_r(rng.uniform(0.2, 0.3)), body_height_m=_r(rng.uniform(0.5, 0.8)))
        return out
    like = bool(rng.random() < rm["p_floor_like_clothes"])
    out.update(
        height_m=_r(rng.uniform(1.55, 1.9)),
        floor_like_clothes=like,
        shirt_bgr=_col(rng, _pick(rng, _COLOURS), 20),
        trousers_bgr=_floor_like(rng, floor, floor_like_grey) if like else _col(rng, _pick(rng, _TROUSERS), 15),
        shoes_bgr=_floor_like(rng, floor, floor_like_grey) if like else _col(rng, (30, 30, 35), 20),
    )
    return out


def _static(
    rng: np.random.Generator, kind: str, x: float, y: float, floor: list[float], rs: dict, floor_like_grey: tuple
) -> dict[str, Any]:
    like = bool(rng.random() < rs["p_floor_coloured"])
    col = _floor_like(rng, floor, floor_like_grey) if like else _col(rng, _pick(rng, _COLOURS), 15)
    d: dict[str, Any] = {
        "kind": kind,
        "x": _r(x),
        "y": _r(y),
        "yaw": _r(rng.uniform(-math.pi, math.pi)),
        "colour_bgr": col,
        "floor_coloured": like,
    }
    if kind == "box":
        d.update(
            half_x=_r(rng.uniform(0.15, 0.35)), half_y=_r(rng.uniform(0.15, 0.35)), height_m=_r(rng.uniform(0.3, 0.9))
        )
    elif kind == "cylinder":
        r = _r(rng.uniform(0.12, 0.3))
        d.update(half_x=r, half_y=r, height_m=_r(rng.uniform(0.4, 1.2)))
    elif kind == "table":
        d.update(half_x=_r(rng.uniform(0.3, 0.5)), half_y=_r(rng.uniform(0.3, 0.5)), height_m=0.72)
    else:  # chair
        hw = _r(rng.uniform(0.2, 0.25))
        d.update(half_x=hw, half_y=hw, height_m=_r(rng.uniform(0.85, 0.95)))
    d["radius_m"] = _r(math.hypot(d["half_x"], d["half_y"]) if kind != "cylinder" else d["half_x"])
    return d


def _statics(
    rng: np.random.Generator,
    rs: dict,
    room: dict,
    keep_out: list[tuple[np.ndarray, float]],
    floor: list[float],
    floor_like_grey: tuple,
) -> list[dict[str, Any]]:
    n = _i(rng, rs["count"])
    placed: list[dict[str, Any]] = []
    for _ in range(60 * n):
        if len(placed) >= n:
            break
        kind = str(_pick(rng, rs["kinds"]))
        if placed and rng.random() < rs["p_behind"]:  # right behind an earlier object, seen from the start
            o = placed[int(rng.integers(len(placed)))]
            d0 = math.hypot(o["x"], o["y"])
            half = math.asin(min(1.0, o["radius_m"] / d0))
            bearing = math.atan2(o["y"], o["x"]) + float(rng.uniform(-0.8, 0.8)) * half
            d = d0 + o["radius_m"] + float(rng.uniform(0.5, 1.5))
            x, y = d * math.cos(bearing), d * math.sin(bearing)
        else:
            x = float(rng.uniform(room["x0"] + 0.5, room["x1"] - 0.5))
            y = float(rng.uniform(room["y0"] + 0.5, room["y1"] - 0.5))
        ob = _static(rng, kind, x, y, floor, rs, floor_like_grey)
        r = ob["radius_m"]
        e = r + 0.05
        if not (room["x0"] + e < x < room["x1"] - e and room["y0"] + e < y < room["y1"] - e):
            continue
        if any(np.min(np.hypot(pts[:, 0] - x, pts[:, 1] - y)) <= clear + r for pts, clear in keep_out):
            continue
        if all(math.hypot(p["x"] - x, p["y"] - y) > p["radius_m"] + r + 0.15 for p in placed):
            placed.append(ob)
    return placed
