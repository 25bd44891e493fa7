"""The people of a simulated interaction: walks planned as keyframes, and the four roles that move them.

- *caller*: walks up, stops at personal distance, talks to the robot, often steps into
  intimate distance to pat its head (comfortable touch), sometimes steps back, then leaves;
- *teaser*: walks up to intimate distance, hits the robot (uncomfortable), laughs, leaves;
- *passer*: crosses the scene in a straight line at social or public distance, looking where
  it walks, sometimes talking (on the phone, to a companion), glancing at the robot;
- *watcher*: stands at social distance looking at the robot for a while, silent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.signal import lfilter

from probdet.geometry import wrap_angle_rad

__all__ = [
    "DT_S",
    "SPAWN_M",
    "SimPerson",
    "Plan",
    "person_from_plan",
    "caller",
    "teaser",
    "passer",
    "watcher",
    "free_bearing",
]

DT_S = 0.1  # motion time step [s]
SPAWN_M = 6.2  # people enter and leave beyond every function's range [m]


@dataclass(slots=True)
class SimPerson:
    """One simulated person on the motion grid (arrays have shape (T,))."""

    pid: str
    role: str
    x: np.ndarray  # the person's position on the floor (people.csv) [m]
    y: np.ndarray
    head_x: np.ndarray  # where the face and the voice are [m]
    head_y: np.ndarray
    gaze_rad: np.ndarray
    sounding: np.ndarray
    calling: np.ndarray
    utterances: list[tuple[float, float]]
    touches: list[tuple[float, int]]
    acts: np.ndarray  # times of call acts (utterance starts, comfortable touches) [s]


class Plan:
    """Keyframes (t, x, y) of a walk; ``go`` walks straight at a speed, ``wait`` stands."""

    def __init__(self, t0: float, r: float, b: float):
        self.kf = [(t0, r * math.cos(b), r * math.sin(b))]

    @property
    def t(self) -> float:
        return self.kf[-1][0]

    def go(self, r: float, b: float, speed: float) -> Plan:
        t, x0, y0 = self.kf[-1]
        x, y = r * math.cos(b), r * math.sin(b)
        self.kf.append((t + math.hypot(x - x0, y - y0) / speed, x, y))
        return self

    def wait_until(self, t_end: float) -> Plan:
        t, x, y = self.kf[-1]
        if t_end > t:
            self.kf.append((t_end, x, y))
        return self


def _intervals_mask(tg: np.ndarray, intervals: list[tuple[float, float]]) -> np.ndarray:
    m = np.zeros(tg.size, dtype=bool)
    for a, b in intervals:
        m |= (tg >= a) & (tg < b)
    return m


def _utterances(
    rng: np.random.Generator, t0: float, t1: float, gap: tuple[float, float], length: tuple[float, float]
) -> list[tuple[float, float]]:
    out, t = [], t0
    while t < t1:
        d = rng.uniform(*length)
        out.append((t, min(t + d, t1)))
        t += d + rng.uniform(*gap)
    return out


def _smooth_noise(rng: np.random.Generator, n: int, tau_s: float, rms: float) -> np.ndarray:
    """(2, n) smooth noise on the motion grid: white noise low-passed twice (time constant tau_s)."""
    a = math.exp(-DT_S / tau_s)
    z = lfilter([1 - a], [1, -a], lfilter([1 - a], [1, -a], rng.standard_normal((2, n)), axis=1), axis=1)
    return z * (rms / math.sqrt((1 - a) ** 4 * (1 + a * a) / (1 - a * a) ** 3))


def person_from_plan(
    rng: np.random.Generator,
    tg: np.ndarray,
    pid: str,
    role: str,
    plan: Plan,
    utter: list[tuple[float, float]],
    sounds: list[tuple[float, float]],
    touches: list[tuple[float, int]],
    calling: tuple[float, float] | None,
    attentive: bool,
) -> SimPerson:
    """Sample a plan on the motion grid, add sway, gaze (with aversion) and sound."""
    kt, kx, ky = (np.array(v) for v in zip(*plan.kf, strict=True))
    present = (tg >= kt[0]) & (tg <= kt[-1])
    x = np.where(present, np.interp(tg, kt, kx), np.nan)
    y = np.where(present, np.interp(tg, kt, ky), np.nan)
    vx, vy = np.gradient(np.interp(tg, kt, kx), DT_S), np.gradient(np.interp(tg, kt, ky), DT_S)
    # the feet shift weight slowly (1.5 cm rms, 4 s); the head, where faces and voices are
    # located, sways around them (2.5 cm rms, 0.8 s)
    feet = _smooth_noise(rng, tg.size, 4.0, 0.015)
    head = _smooth_noise(rng, tg.size, 0.8, 0.025)
    x, y = x + feet[0], y + feet[1]
    hx, hy = x + head[0], y + head[1]
    to_robot = np.arctan2(-y, -x)
    walking = np.hypot(vx, vy) > 0.25
    # attentive people look at the robot and turn away now and then (~1.5 s every ~6 s);
    # passers-by look where they walk and glance at the robot now and then (~1 s every ~8 s)
    mean_gap, mean_len = (6.0, 1.5) if attentive else (8.0, 1.0)
    episode = np.zeros(tg.size, dtype=bool)
    offset = np.zeros(tg.size)
    t = tg[0] + rng.exponential(mean_gap)
    while t < tg[-1]:
        d = rng.exponential(mean_len) + 0.3
        sel = (tg >= t) & (tg < t + d)
        episode |= sel
        offset[sel] = (
            rng.choice([-1.0, 1.0]) * rng.uniform(math.radians(65), math.radians(150))
            if attentive
            else rng.uniform(-math.radians(20), math.radians(20))
        )
        t += d + rng.exponential(mean_gap)
    heading = np.arctan2(vy, vx)
    if attentive:
        busy = _intervals_mask(
            tg, [(a0 - 0.5, b0 + 0.3) for a0, b0 in utter] + [(tt - 1.0, tt + 1.0) for tt, _ in touches]
        )
        gaze = np.where(walking, heading, to_robot + np.where(episode & ~busy, offset, 0.0))
    else:
        gaze = np.where(episode, to_robot + offset, heading)
    sounding = _intervals_mask(tg, utter + sounds) & present
    call = _intervals_mask(tg, [calling]) & present if calling else np.zeros(tg.size, dtype=bool)
    acts = np.sort(np.array([u[0] for u in utter] + [tt for tt, nu in touches if nu > 0] + [np.inf]))[:-1]
    acts = acts[(acts >= calling[0]) & (acts < calling[1])] if calling else np.zeros(0)
    return SimPerson(
        pid=pid,
        role=role,
        x=x,
        y=y,
        head_x=hx,
        head_y=hy,
        gaze_rad=wrap_angle_rad(gaze),
        sounding=sounding,
        calling=call,
        utterances=utter,
        touches=touches,
        acts=acts,
    )


def caller(rng: np.random.Generator, tg: np.ndarray, pid: str, t0: float, b: float, t_leave_by: float) -> SimPerson:
    """Walks up to personal distance, talks, often steps in to pat the head, maybe steps back, leaves."""
    d_p = rng.uniform(0.6, 1.1)
    b_stand = b + math.radians(rng.uniform(-8, 8))
    plan = Plan(t0, SPAWN_M, b + math.radians(rng.uniform(-15, 15))).go(d_p, b_stand, rng.uniform(0.8, 1.3))
    t_call = plan.t + rng.uniform(0.5, 2.0)
    t_end = max(t_call + 8.0, min(t_call + rng.uniform(15.0, 35.0), t_leave_by))
    touches: list[tuple[float, int]] = []
    plan.wait_until(t_call)
    if rng.random() < 0.7 and t_end - t_call > 10:  # step in and pat the head
        t_in = rng.uniform(t_call + 2.0, t_end - 7.0)
        d_i = rng.uniform(0.38, 0.47)
        plan.wait_until(t_in).go(d_i, b_stand + math.radians(rng.uniform(-4, 4)), 0.6)
        t = plan.t + rng.uniform(0.3, 1.0)
        for _ in range(int(rng.integers(1, 4))):
            touches.append((t, 1))
            t += rng.uniform(0.6, 1.5)
        if rng.random() < 0.6:  # step back to talk
            plan.wait_until(min(t + rng.uniform(1.0, 5.0), t_end - 1.5)).go(rng.uniform(0.6, 1.0), b_stand, 0.5)
    plan.wait_until(t_end).go(SPAWN_M, b + math.radians(rng.uniform(-70, 70)), rng.uniform(0.9, 1.3))
    utter = _utterances(rng, t_call, t_end - 0.5, gap=(1.5, 5.0), length=(0.8, 2.5))
    return person_from_plan(rng, tg, pid, "caller", plan, utter, [], touches, (t_call, t_end), attentive=True)


def teaser(rng: np.random.Generator, tg: np.ndarray, pid: str, t0: float, b: float) -> SimPerson:
    """Walks up to intimate distance, hits the robot one to three times, laughs, leaves."""
    plan = Plan(t0, SPAWN_M, b + math.radians(rng.uniform(-15, 15)))
    plan.go(rng.uniform(0.38, 0.47), b, rng.uniform(0.9, 1.4))
    t = plan.t + rng.uniform(0.5, 1.5)
    touches, laughs = [], []
    for _ in range(int(rng.integers(1, 4))):
        touches.append((t, -1))
        laughs.append((t + 0.2, t + rng.uniform(0.8, 2.0)))
        t += rng.uniform(0.5, 2.0)
    utter = [(plan.t + 0.2, plan.t + 1.2)] if rng.random() < 0.5 else []  # "hey, robot!"
    plan.wait_until(t + rng.uniform(3.0, 10.0))
    plan.go(SPAWN_M, b + math.radians(rng.uniform(-70, 70)), rng.uniform(1.0, 1.5))
    return person_from_plan(rng, tg, pid, "teaser", plan, utter, laughs, touches, None, attentive=True)


def passer(
    rng: np.random.Generator, tg: np.ndarray, pid: str, t0: float, d_min: float, talk_prob: float = 0.5
) -> SimPerson:
    """Crosses the scene on a straight line passing ``d_min`` from the robot, maybe talking."""
    phi = rng.uniform(-math.pi, math.pi)  # bearing of the closest point
    heading = phi + rng.choice([-1.0, 1.0]) * math.pi / 2
    half = math.sqrt(SPAWN_M**2 - d_min**2)
    cx, cy = d_min * math.cos(phi), d_min * math.sin(phi)
    xa, ya = cx - half * math.cos(heading), cy - half * math.sin(heading)
    xb, yb = cx + half * math.cos(heading), cy + half * math.sin(heading)
    plan = Plan(t0, math.hypot(xa, ya), math.atan2(ya, xa))
    plan.go(math.hypot(xb, yb), math.atan2(yb, xb), rng.uniform(1.0, 1.5))
    talks = _utterances(rng, t0, plan.t, gap=(0.5, 3.0), length=(1.0, 4.0)) if rng.random() < talk_prob else []
    return person_from_plan(rng, tg, pid, "passer", plan, talks, [], [], None, attentive=False)


def watcher(rng: np.random.Generator, tg: np.ndarray, pid: str, t0: float, b: float) -> SimPerson:
    """Stands at social distance looking at the robot for a while, silent but for a cough."""
    plan = Plan(t0, SPAWN_M, b).go(rng.uniform(1.6, 3.2), b + math.radians(rng.uniform(-10, 10)), rng.uniform(0.8, 1.2))
    plan.wait_until(plan.t + rng.uniform(10.0, 30.0)).go(SPAWN_M, b + math.radians(rng.uniform(-60, 60)), 1.1)
    coughs = [(t, t + 0.5) for t in rng.uniform(plan.kf[1][0], plan.kf[-2][0], size=int(rng.integers(0, 3)))]
    return person_from_plan(rng, tg, pid, "watcher", plan, [], coughs, [], None, attentive=True)


def free_bearing(rng: np.random.Generator, taken: list[float], sep_deg: float = 50.0) -> float:
    for _ in range(200):
        b = rng.uniform(-math.pi, math.pi)
        if all(abs(wrap_angle_rad(b - o)) > math.radians(sep_deg) for o in taken):
            return float(b)
    return float(rng.uniform(-math.pi, math.pi))
