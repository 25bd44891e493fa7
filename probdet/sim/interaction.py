"""Interaction simulator: a standing robot, 3-5 people, four sensor functions, two labelers.

People play roles (paper Section 4.2 and Section 2.2.3):

- *caller*: walks up, stops at personal distance, talks to the robot, often steps into
  intimate distance to pat its head (comfortable touch), sometimes steps back, then leaves;
- *teaser*: walks up to intimate distance, hits the robot (uncomfortable), laughs, leaves;
- *passer*: crosses the scene in a straight line at social or public distance, looking where
  it walks, sometimes talking (on the phone, to a companion), glancing at the robot;
- *watcher*: stands at social distance looking at the robot for a while, silent.

The functions report only from inside their effective areas (Table 1, Sec. 2.1.2, and the
:class:`~probdet.partner.sensor_functions.FunctionSpec` of the sensor model): faces turned toward the
robot and not hidden behind a nearer person, to 4.5 m, with a bearing error, a range error
growing as r^2 and a per-person range bias (faces differ in size); the loudest sounding person
within 3 m, bearing only; recognised utterances within 1.5 m; touches within 0.5 m on the
nearest of eight body sensors. Faces and voices are located at the head, which sways a few
centimetres around the feet; ``people.csv`` holds where the person stands. Every function has
missed detections and false alarms, and half the scenes hold a poster whose printed face is
sometimes detected. People look away now and then. Two labelers with different reaction times
and patience pick, each second, the person who is calling (nobody otherwise); with two callers
each keeps the current one until the other calls more recently for long enough or pats.

Each scenario is ``function(seed, output_dir) -> Path`` in :data:`INTERACTION_SCENARIOS`; the
same name and seed give byte-identical directories.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from scipy.signal import lfilter

from probdet.geometry import wrap_angle_rad
from probdet.io.interaction import Interaction, write_interaction
from probdet.io.interaction_meta import InteractionMeta
from probdet.io.interaction_truth import Labels, People
from probdet.partner.map_cells import Cells
from probdet.partner.model import FACE, SOUND, SPEECH, TACTILE, Events, SensorModel

__all__ = ["INTERACTION_SCENARIOS", "SimulatedInteraction", "generate_interaction", "simulate_interaction"]

DT_S = 0.1  # motion time step [s]
SPAWN_M = 6.2  # people enter and leave beyond every function's range [m]
BODY_RADIUS_M = 0.2  # a person's footprint, for occlusion of faces [m]
PEOPLE_SAMPLE_S = 0.2  # people.csv sampling [s]


@dataclass(slots=True)
class _Person:
    """One simulated person on the motion grid (internal; arrays have shape (T,))."""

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


@dataclass(frozen=True, slots=True)
class SimulatedInteraction:
    """A generated interaction: what the directory holds, plus each event's true source.

    ``source`` (N,) is the person index of each event, -1 for a false alarm, -2 for the poster.
    """

    meta: InteractionMeta
    events: Events
    people: People
    labels: Labels
    source: np.ndarray
    roles: tuple[str, ...]
    t_grid: np.ndarray
    x: np.ndarray  # (P, T) true positions on the motion grid [m], NaN when absent
    y: np.ndarray

    def as_run(self, root: str | Path = ".") -> Interaction:
        """The log, people and labels as an :class:`~probdet.io.interaction.Interaction` named ``root``,
        unrounded: to run and score the partner methods without writing the directory."""
        return Interaction(root=Path(root), meta=self.meta, events=self.events, people=self.people,
                           labels=self.labels)


class _Plan:
    """Keyframes (t, x, y) of a walk; ``go`` walks straight at a speed, ``wait`` stands."""

    def __init__(self, t0: float, r: float, b: float):
        self.kf = [(t0, r * math.cos(b), r * math.sin(b))]

    @property
    def t(self) -> float:
        return self.kf[-1][0]

    def go(self, r: float, b: float, speed: float) -> _Plan:
        t, x0, y0 = self.kf[-1]
        x, y = r * math.cos(b), r * math.sin(b)
        self.kf.append((t + math.hypot(x - x0, y - y0) / speed, x, y))
        return self

    def wait_until(self, t_end: float) -> _Plan:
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


def _build(
    rng: np.random.Generator,
    tg: np.ndarray,
    pid: str,
    role: str,
    plan: _Plan,
    utter: list[tuple[float, float]],
    sounds: list[tuple[float, float]],
    touches: list[tuple[float, int]],
    calling: tuple[float, float] | None,
    attentive: bool,
) -> _Person:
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
    return _Person(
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


def _caller(
    rng: np.random.Generator, tg: np.ndarray, pid: str, t0: float, b: float, t_leave_by: float
) -> _Person:
    """Walks up to personal distance, talks, often steps in to pat the head, maybe steps back, leaves."""
    d_p = rng.uniform(0.6, 1.1)
    b_stand = b + math.radians(rng.uniform(-8, 8))
    plan = _Plan(t0, SPAWN_M, b + math.radians(rng.uniform(-15, 15))).go(d_p, b_stand, rng.uniform(0.8, 1.3))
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
            plan.wait_until(min(t + rng.uniform(1.0, 5.0), t_end - 1.5)).go(
                rng.uniform(0.6, 1.0), b_stand, 0.5
            )
    plan.wait_until(t_end).go(SPAWN_M, b + math.radians(rng.uniform(-70, 70)), rng.uniform(0.9, 1.3))
    utter = _utterances(rng, t_call, t_end - 0.5, gap=(1.5, 5.0), length=(0.8, 2.5))
    return _build(rng, tg, pid, "caller", plan, utter, [], touches, (t_call, t_end), attentive=True)


def _teaser(rng: np.random.Generator, tg: np.ndarray, pid: str, t0: float, b: float) -> _Person:
    """Walks up to intimate distance, hits the robot one to three times, laughs, leaves."""
    plan = _Plan(t0, SPAWN_M, b + math.radians(rng.uniform(-15, 15)))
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
    return _build(rng, tg, pid, "teaser", plan, utter, laughs, touches, None, attentive=True)


def _passer(
    rng: np.random.Generator, tg: np.ndarray, pid: str, t0: float, d_min: float, talk_prob: float = 0.5
) -> _Person:
    """Crosses the scene on a straight line passing ``d_min`` from the robot, maybe talking."""
    phi = rng.uniform(-math.pi, math.pi)  # bearing of the closest point
    heading = phi + rng.choice([-1.0, 1.0]) * math.pi / 2
    half = math.sqrt(SPAWN_M**2 - d_min**2)
    cx, cy = d_min * math.cos(phi), d_min * math.sin(phi)
    xa, ya = cx - half * math.cos(heading), cy - half * math.sin(heading)
    xb, yb = cx + half * math.cos(heading), cy + half * math.sin(heading)
    plan = _Plan(t0, math.hypot(xa, ya), math.atan2(ya, xa))
    plan.go(math.hypot(xb, yb), math.atan2(yb, xb), rng.uniform(1.0, 1.5))
    talks = (
        _utterances(rng, t0, plan.t, gap=(0.5, 3.0), length=(1.0, 4.0)) if rng.random() < talk_prob else []
    )
    return _build(rng, tg, pid, "passer", plan, talks, [], [], None, attentive=False)


def _watcher(rng: np.random.Generator, tg: np.ndarray, pid: str, t0: float, b: float) -> _Person:
    """Stands at social distance looking at the robot for a while, silent but for a cough."""
    plan = _Plan(t0, SPAWN_M, b).go(
        rng.uniform(1.6, 3.2), b + math.radians(rng.uniform(-10, 10)), rng.uniform(0.8, 1.2)
    )
    plan.wait_until(plan.t + rng.uniform(10.0, 30.0)).go(SPAWN_M, b + math.radians(rng.uniform(-60, 60)), 1.1)
    coughs = [(t, t + 0.5) for t in rng.uniform(plan.kf[1][0], plan.kf[-2][0], size=int(rng.integers(0, 3)))]
    return _build(rng, tg, pid, "watcher", plan, [], coughs, [], None, attentive=True)


def _free_bearing(rng: np.random.Generator, taken: list[float], sep_deg: float = 50.0) -> float:
    for _ in range(200):
        b = rng.uniform(-math.pi, math.pi)
        if all(abs(wrap_angle_rad(b - o)) > math.radians(sep_deg) for o in taken):
            return float(b)
    return float(rng.uniform(-math.pi, math.pi))


def _cast(name: str, rng: np.random.Generator, tg: np.ndarray, duration: float) -> list[_Person]:
    """The people of scenario ``name``: 3 to 5 of them, roles and timing drawn from ``rng``."""
    people: list[_Person] = []
    near: list[float] = []

    def pid() -> str:
        return f"p{len(people) + 1}"

    def caller(t0: float, leave_by: float) -> _Person:
        b = _free_bearing(rng, near)
        near.append(b)
        people.append(_caller(rng, tg, pid(), t0, b, leave_by))
        return people[-1]

    def teaser(t0: float) -> None:
        b = _free_bearing(rng, near)
        near.append(b)
        people.append(_teaser(rng, tg, pid(), t0, b))

    def call_span(p: _Person) -> tuple[float, float]:
        c = tg[p.calling]
        return float(c[0]), float(c[-1])

    n_total = int(rng.integers(3, 6))
    if name == "interaction_two_callers":
        a = caller(rng.uniform(0.0, 8.0), duration - 12.0)
        s0, s1 = call_span(a)
        caller(max(0.0, s0 - 4.0 + rng.uniform(3.0, 12.0)), duration - 8.0)
    elif name == "interaction_teasing":
        a = caller(rng.uniform(0.0, 25.0), duration - 10.0)
        s0, s1 = call_span(a)
        teaser(rng.uniform(s0, max(s0, s1 - 8.0)))
        # the second teaser comes when nobody calls: after the caller, or before
        teaser(rng.uniform(s1 + 2.0, duration - 20.0) if s1 < duration - 22 else rng.uniform(0.0, 4.0))
        n_total = max(n_total, 4)
    else:
        a = caller(rng.uniform(0.0, 12.0), duration - 10.0)
        s0, s1 = call_span(a)
        if duration - s1 > 40.0 and (name == "interaction_default" or rng.random() < 0.5):
            caller(s1 + rng.uniform(0.0, 8.0), duration - 8.0)
        if name == "interaction_default" and rng.random() < 0.6:
            teaser(rng.uniform(0.0, duration - 20.0))
    if name == "interaction_passers_by":
        n_total = max(n_total, 4)
    fill = max(0, n_total - len(people))
    for j in range(fill):
        t0 = rng.uniform(-3.0, duration - 8.0)
        if name == "interaction_passers_by" and j < 2:  # close, talking passers-by at social distance
            people.append(_passer(rng, tg, pid(), t0, rng.uniform(1.3, 2.2), talk_prob=0.8))
        elif rng.random() < 0.25:
            b = _free_bearing(rng, near, 30.0)
            people.append(_watcher(rng, tg, pid(), rng.uniform(0.0, duration - 25.0), b))
        else:
            people.append(_passer(rng, tg, pid(), t0, rng.uniform(1.4, 4.5)))
    return people


def _sense(
    rng: np.random.Generator, people: list[_Person], tg: np.ndarray, duration: float, model: SensorModel
) -> list[tuple[float, int, float, float, int, int]]:
    """Events ``(t, function, bearing_rad, range_m, stimulus, source)`` from the people and clutter."""
    F = model.functions
    X = np.stack([p.x for p in people])
    Y = np.stack([p.y for p in people])
    R, Bear = np.hypot(X, Y), np.arctan2(Y, X)  # the person: effective areas, touch
    HX = np.stack([p.head_x for p in people])
    HY = np.stack([p.head_y for p in people])
    HR, HB = np.hypot(HX, HY), np.arctan2(HY, HX)  # the head: what face and sound measure
    present = np.isfinite(R)
    ev: list[tuple[float, int, float, float, int, int]] = []
    # face: turned toward the robot, not hidden behind a nearer person, inside the range
    stride = max(1, int(round(1.0 / (F.face.scan_hz * DT_S))))
    idx = np.arange(0, tg.size, stride)
    r, b = R[:, idx], Bear[:, idx]
    gaze = np.stack([p.gaze_rad for p in people])[:, idx]
    facing = np.abs(wrap_angle_rad(gaze - np.arctan2(-Y[:, idx], -X[:, idx]))) < F.face.facing_half_angle_rad
    rr = np.where(np.isfinite(r), r, np.inf)
    hide = np.arctan2(BODY_RADIUS_M, np.maximum(rr, 1e-3))
    db = np.abs(wrap_angle_rad(b[:, None, :] - b[None, :, :]))
    occluded = np.any((rr[None, :, :] < rr[:, None, :]) & (db < hide[None, :, :]), axis=1)
    pd = F.face.detection_probability(np.where(np.isfinite(r), r, np.inf))
    det = present[:, idx] & facing & ~occluded & (rng.random(r.shape) < pd)
    pis, sis = np.nonzero(det)
    rt = HR[:, idx][pis, sis]
    # faces differ in size: each person's measured range is biased by a factor of its own
    face_scale = np.clip(rng.normal(1.0, F.face.range_rel_sigma, len(people)), 0.8, 1.2)
    rm = rt * face_scale[pis] + rng.normal(0.0, F.face.range_sigma(rt))
    bm = HB[:, idx][pis, sis] + rng.normal(0.0, F.face.bearing_sigma_rad, pis.size)
    ev += [
        (float(tg[idx[s_]]), FACE, float(bm_), max(0.2, float(rm_)), 0, int(p_))
        for s_, bm_, rm_, p_ in zip(sis, bm, rm, pis, strict=True)
    ]
    if rng.random() < 0.5:  # a poster with a printed face
        pb, pr = rng.uniform(-math.pi, math.pi), rng.uniform(2.0, 4.4)
        for t in tg[idx][rng.random(idx.size) < 0.04]:
            ev.append(
                (
                    t,
                    FACE,
                    pb + rng.normal(0.0, F.face.bearing_sigma_rad),
                    pr + rng.normal(0.0, F.face.range_sigma(pr)),
                    0,
                    -2,
                )
            )
    # sound: the loudest sounding person within range (1 / r^2), bearing only
    stride = max(1, int(round(1.0 / (F.sound.scan_hz * DT_S))))
    idx = np.arange(0, tg.size, stride)
    loud = np.where(
        np.stack([p.sounding for p in people])[:, idx] & (R[:, idx] <= F.sound.range_m),
        1.0 / np.maximum(R[:, idx], 0.3) ** 2,
        0.0,
    )
    tot = loud.sum(axis=0)
    pick = (np.cumsum(loud, axis=0) < (rng.random(idx.size) * tot)[None, :]).sum(axis=0)
    heard = (tot > 0) & (rng.random(idx.size) < F.sound.detection_prob)
    for si in np.flatnonzero(heard):
        pi = int(pick[si])
        ev.append(
            (
                tg[idx[si]],
                SOUND,
                HB[pi, idx[si]] + rng.normal(0.0, F.sound.bearing_sigma_rad),
                math.nan,
                0,
                pi,
            )
        )
    # speech: an utterance ending within range is recognised with detection_prob
    for pi, p in enumerate(people):
        for _, t1 in p.utterances:
            k = min(int(round(t1 / DT_S)), tg.size - 1)
            if (
                np.isfinite(R[pi, k])
                and R[pi, k] <= F.speech.range_m
                and rng.random() < F.speech.detection_prob
            ):
                ev.append((tg[k], SPEECH, math.nan, math.nan, 0, pi))
    # touch: on the body sensor nearest the person (sometimes its neighbour)
    sens = np.asarray(F.tactile.sensor_bearings_rad)
    for pi, p in enumerate(people):
        for t, nu in p.touches:
            k = min(int(round(t / DT_S)), tg.size - 1)
            within = np.isfinite(R[pi, k]) and R[pi, k] <= F.tactile.range_m
            if not within or rng.random() >= F.tactile.detection_prob:
                continue
            j = int(np.argmin(np.abs(wrap_angle_rad(sens - Bear[pi, k]))))
            if rng.random() < F.tactile.adjacent_touch_prob:
                j = (j + int(rng.choice([-1, 1]))) % sens.size
            stim = -nu if rng.random() < F.tactile.stimulus_error_prob else nu
            ev.append((tg[k], TACTILE, float(sens[j]), math.nan, stim, pi))
    # false alarms, inside each function's area
    for k, spec in ((FACE, F.face), (SOUND, F.sound), (SPEECH, F.speech), (TACTILE, F.tactile)):
        n = int(rng.poisson(spec.false_alarm_hz * duration))
        ts = np.round(rng.uniform(0.0, duration, n), 1)
        for t in ts:
            if k == FACE:
                r = spec.range_m * math.sqrt(rng.uniform(0.01, 1.0))  # uniform over the area
                ev.append((t, k, rng.uniform(-math.pi, math.pi), r, 0, -1))
            elif k == SOUND:
                ev.append((t, k, rng.uniform(-math.pi, math.pi), math.nan, 0, -1))
            elif k == SPEECH:
                ev.append((t, k, math.nan, math.nan, 0, -1))
            else:
                ev.append((t, k, float(rng.choice(sens)), math.nan, int(rng.choice([-1, 1])), -1))
    return ev


def _label(
    rng: np.random.Generator,
    people: list[_Person],
    tg: np.ndarray,
    steps: np.ndarray,
    lag_s: float,
    patience_s: float,
    lapse: float,
) -> list[str]:
    """One labeler: at each step, the calling person (with inertia), or nobody."""
    out, current = [], -1
    for t in steps:
        tp = t - lag_s
        k = int(np.clip(round(tp / DT_S), 0, tg.size - 1))
        cands = [i for i, p in enumerate(people) if tp >= 0 and p.calling[k]]
        last = {
            i: (people[i].acts[people[i].acts <= tp].max() if np.any(people[i].acts <= tp) else -np.inf)
            for i in cands
        }
        if current not in cands:
            current = max(cands, key=lambda i: last[i]) if cands else -1
        else:
            for i in cands:
                touched = [tt for tt, nu in people[i].touches if nu > 0 and tt <= tp]
                fresh_touch = bool(touched) and max(touched) > last[current]
                if i != current and (
                    fresh_touch or (tp - last[current] > patience_s and last[i] > last[current])
                ):
                    current = i
        out.append("" if current < 0 or rng.random() < lapse else people[current].pid)
    return out


def generate_interaction(name: str, seed: int, model: SensorModel | None = None) -> SimulatedInteraction:
    """Simulate scenario ``name`` (a key of :data:`INTERACTION_SCENARIOS`) with ``seed``, in memory."""
    if name not in INTERACTION_SCENARIOS:
        raise KeyError(f"unknown interaction scenario {name!r}; known: {', '.join(INTERACTION_SCENARIOS)}")
    model = model or SensorModel()
    rng = np.random.default_rng([int(seed), zlib.crc32(name.encode())])
    duration = float(rng.integers(60, 121))
    tg = np.round(np.arange(0.0, duration + 1e-9, DT_S), 6)
    people = _cast(name, rng, tg, duration)
    raw = _sense(rng, people, tg, duration, model)
    raw = [e for e in raw if 0.0 <= e[0] <= duration]
    t = np.round(np.array([e[0] for e in raw]), 3)
    func = np.array([e[1] for e in raw], dtype=int)
    order = np.lexsort((func, t))
    bear = wrap_angle_rad(np.array([e[2] for e in raw]))
    rng_m = np.array([e[3] for e in raw])
    events = Events(
        t=t[order],
        function=func[order],
        bearing_rad=np.round(bear[order], 6),
        range_m=np.round(rng_m[order], 3),
        stimulus=np.array([e[4] for e in raw], dtype=int)[order],
    )
    source = np.array([e[5] for e in raw], dtype=int)[order]
    step_s = 1.0
    steps = np.arange(int(duration / step_s) + 1) * step_s
    labs = {
        "A": _label(rng, people, tg, steps, rng.uniform(0.0, 0.8), 5.0, 0.02),
        "B": _label(rng, people, tg, steps, rng.uniform(0.3, 1.5), 8.0, 0.02),
    }
    labels = Labels(
        t=np.repeat(steps, 2),
        labeler=np.array(["A", "B"] * steps.size, dtype=object),
        partner_id=np.array([labs[lab][k] for k in range(steps.size) for lab in ("A", "B")], dtype=object),
    )
    samp = np.arange(0, tg.size, int(round(PEOPLE_SAMPLE_S / DT_S)))
    X = np.stack([p.x for p in people])
    Y = np.stack([p.y for p in people])
    ti, pi = np.meshgrid(samp, np.arange(len(people)), indexing="ij")
    ok = np.isfinite(X[pi, ti])
    pt = tg[ti[ok]]
    ppl = People(
        t=pt,
        person_id=np.array([people[i].pid for i in pi[ok]], dtype=object),
        bearing_rad=np.round(np.arctan2(Y[pi, ti][ok], X[pi, ti][ok]), 6),
        range_m=np.round(np.hypot(X[pi, ti][ok], Y[pi, ti][ok]), 3),
    )
    meta = InteractionMeta(
        name=f"{name} seed {seed}", duration_s=duration, step_s=step_s, cells=Cells.default()
    )
    return SimulatedInteraction(
        meta=meta,
        events=events,
        people=ppl,
        labels=labels,
        source=source,
        roles=tuple(p.role for p in people),
        t_grid=tg,
        x=X,
        y=Y,
    )


def simulate_interaction(
    name: str, seed: int, output_dir: str | Path, *, model: SensorModel | None = None
) -> Path:
    """Simulate scenario ``name`` with ``seed`` and write it as an interaction directory ``output_dir``."""
    sim = generate_interaction(name, seed, model)
    return write_interaction(output_dir, sim.meta, sim.events, people=sim.people, labels=sim.labels)


@dataclass(frozen=True, slots=True)
class _Scenario:
    """A named interaction scenario: ``scenario(seed, output_dir) -> Path``."""

    name: str
    description: str

    def __call__(self, seed: int, output_dir: Path) -> Path:
        return simulate_interaction(self.name, seed, output_dir)


#: scenario name -> function(seed, output_dir) writing the directory and returning its path
INTERACTION_SCENARIOS: dict[str, Callable[[int, Path], Path]] = {
    s.name: s
    for s in (
        _Scenario("interaction_default", "standing robot: one or two callers, maybe a teaser, passers-by"),
        _Scenario("interaction_teasing", "standing robot: a caller, a teaser during the call, another after"),
        _Scenario("interaction_two_callers", "standing robot: two callers at once, passers-by"),
        _Scenario(
            "interaction_passers_by", "standing robot: a caller, talking passers-by at social distance"
        ),
    )
}
