"""Randomised interaction logs, ``interaction_random``: people, behaviour, sensors and labelers drawn per seed.

Each seed draws a :class:`RandomDraw` (written beside the log as ``scenario.yaml``, so results can be binned by
factor) from its own generator, then plays it:

- a *caller* who stops anywhere from 0.4 to 2 m and calls by speech only, by touch only (stepping in to pat the
  head and back), by face only (turned to the robot the whole call, waving: a wave every 1-3 s is a call act for
  the labelers, as an utterance or a pat is), or by several of these;
- maybe a second caller at the same time, a teaser, a *watcher* who stands close (0.4-2 m) without calling (silent,
  looking around the room, glancing at the robot now and then), passers-by who talk, a poster with a printed face;
- *sensors* with per-seed rates and detection probabilities: faces at 2-15 frames/s, 40-95 % found; speech
  recognised 50-95 % of the time; sound localised within 2-10 degrees at 3-10 scans/s; false alarms of every
  function at 0.3-3 times the defaults (log-uniform);
- two *labelers* with reaction times of 0-1.5 s and 0.3-2.5 s and patience of 3-10 s.

The same seed gives the same draw and byte-identical files. Design seeds are 0-199; 10000-10199 are the sealed
test seeds (experiments/partner_generalization.yaml).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, replace
from pathlib import Path

import numpy as np

from probdet.io.atomic import atomic_write_text
from probdet.io.interaction import write_interaction
from probdet.partner.model import SensorModel
from probdet.sim.interaction_log import Labeler, SimulatedInteraction, assemble
from probdet.sim.interaction_people import (
    DT_S,
    SPAWN_M,
    Plan,
    SimPerson,
    _utterances,
    free_bearing,
    passer,
    person_from_plan,
    teaser,
)

__all__ = [
    "RANDOM_NAME",
    "RANGES",
    "MODALITIES",
    "RandomDraw",
    "RandomInteraction",
    "draw_scenario",
    "random_sensors",
    "generate_random",
    "simulate_random",
    "scenario_yaml",
    "RANDOM_SCENARIO",
]

RANDOM_NAME = "interaction_random"
SCENARIO_FILE = "scenario.yaml"
MODALITIES: tuple[str, ...] = ("speech", "touch", "face", "several")
#: the ranges each numeric factor is drawn from (uniform; false_alarm_scale log-uniform)
RANGES: dict[str, tuple[float, float]] = {
    "duration_s": (60.0, 120.0),
    "caller_distance_m": (0.4, 2.0),
    "second_distance_m": (0.4, 2.0),
    "watcher_distance_m": (0.4, 2.0),
    "face_hz": (2.0, 15.0),
    "face_found": (0.40, 0.95),
    "speech_found": (0.50, 0.95),
    "sound_sigma_deg": (2.0, 10.0),
    "sound_hz": (3.0, 10.0),
    "false_alarm_scale": (0.3, 3.0),
    "labeler_a_lag_s": (0.0, 1.5),
    "labeler_b_lag_s": (0.3, 2.5),
    "labeler_a_patience_s": (3.0, 10.0),
    "labeler_b_patience_s": (3.0, 10.0),
}


@dataclass(frozen=True, slots=True)
class RandomDraw:
    """The factors of one randomised log (``scenario.yaml``); a role that is absent has distance NaN."""

    seed: int
    duration_s: float
    caller_distance_m: float
    caller_modality: str
    second_caller: bool
    second_distance_m: float
    second_modality: str
    teaser: bool
    watcher: bool
    watcher_distance_m: float
    talking_passers: int
    poster: bool
    face_hz: float
    face_found: float
    speech_found: float
    sound_sigma_deg: float
    sound_hz: float
    false_alarm_scale: float
    labeler_a_lag_s: float
    labeler_b_lag_s: float
    labeler_a_patience_s: float
    labeler_b_patience_s: float


@dataclass(frozen=True, slots=True)
class RandomInteraction:
    """A randomised log and the draw that made it."""

    sim: SimulatedInteraction
    draw: RandomDraw
    model: SensorModel


def _rng(seed: int, part: int) -> np.random.Generator:
    return np.random.default_rng([int(seed), 0x5EED_21, part])


def draw_scenario(seed: int) -> RandomDraw:
    """The factors of seed ``seed``: drawn first, from a generator of their own (the cast uses another)."""
    rng = _rng(seed, 0)
    u = {k: float(rng.uniform(*v)) for k, v in RANGES.items() if k != "false_alarm_scale"}
    lo, hi = RANGES["false_alarm_scale"]
    fa = float(math.exp(rng.uniform(math.log(lo), math.log(hi))))
    modality = MODALITIES[int(rng.integers(len(MODALITIES)))]
    second, second_mod = bool(rng.random() < 0.3), MODALITIES[int(rng.integers(len(MODALITIES)))]
    teases, watches = bool(rng.random() < 0.4), bool(rng.random() < 0.5)
    talkers, poster = int(rng.integers(0, 3)), bool(rng.random() < 0.5)
    return RandomDraw(
        seed=int(seed),
        duration_s=float(round(u["duration_s"])),
        caller_distance_m=u["caller_distance_m"],
        caller_modality=modality,
        second_caller=second,
        second_distance_m=u["second_distance_m"] if second else math.nan,
        second_modality=second_mod if second else "",
        teaser=teases,
        watcher=watches,
        watcher_distance_m=u["watcher_distance_m"] if watches else math.nan,
        talking_passers=talkers,
        poster=poster,
        face_hz=u["face_hz"],
        face_found=u["face_found"],
        speech_found=u["speech_found"],
        sound_sigma_deg=u["sound_sigma_deg"],
        sound_hz=u["sound_hz"],
        false_alarm_scale=fa,
        labeler_a_lag_s=u["labeler_a_lag_s"],
        labeler_b_lag_s=u["labeler_b_lag_s"],
        labeler_a_patience_s=u["labeler_a_patience_s"],
        labeler_b_patience_s=u["labeler_b_patience_s"],
    )


def random_sensors(d: RandomDraw, base: SensorModel | None = None) -> SensorModel:
    """The sensors of draw ``d``: ``base`` (the defaults) with its rates, detection probabilities, sound error and
    false-alarm rates replaced (the face's detection probability fades with range in the defaults' proportion)."""
    base = base or SensorModel()
    F = base.functions
    fa = d.false_alarm_scale
    face = replace(
        F.face,
        scan_hz=d.face_hz,
        detection_prob=d.face_found,
        detection_prob_at_range=d.face_found * F.face.detection_prob_at_range / F.face.detection_prob,
        false_alarm_hz=F.face.false_alarm_hz * fa,
    )
    sound = replace(
        F.sound,
        scan_hz=d.sound_hz,
        bearing_sigma_rad=math.radians(d.sound_sigma_deg),
        false_alarm_hz=F.sound.false_alarm_hz * fa,
    )
    speech = replace(F.speech, detection_prob=d.speech_found, false_alarm_hz=F.speech.false_alarm_hz * fa)
    tactile = replace(F.tactile, false_alarm_hz=F.tactile.false_alarm_hz * fa)
    return replace(base, functions=replace(F, face=face, sound=sound, speech=speech, tactile=tactile))


def _steady_gaze(p: SimPerson, tg: np.ndarray, t0: float, t1: float) -> None:
    """The person faces the robot from ``t0`` to ``t1`` [s] wherever it stands (a face-only call: waving)."""
    sel = (tg >= t0) & (tg < t1) & np.isfinite(p.x)
    p.gaze_rad = np.where(sel, np.arctan2(-p.y, -p.x), p.gaze_rad)


def _glancing_gaze(rng: np.random.Generator, p: SimPerson, tg: np.ndarray, t0: float, t1: float) -> None:
    """From ``t0`` to ``t1`` the person looks around the room (65-150 degrees off the robot, a new direction every
    2-6 s) and glances at the robot for about a second every 8 s."""
    to_robot = np.arctan2(-p.y, -p.x)
    off = np.zeros(tg.size)
    t = t0
    while t < t1:
        d = rng.uniform(2.0, 6.0)
        sel = (tg >= t) & (tg < t + d)
        off[sel] = rng.choice([-1.0, 1.0]) * rng.uniform(math.radians(65), math.radians(150))
        t += d
    t = t0 + rng.exponential(8.0)
    while t < t1:
        sel = (tg >= t) & (tg < t + 0.3 + rng.exponential(0.7))
        off[sel] = rng.uniform(-math.radians(15), math.radians(15))
        t += rng.exponential(8.0) + 1.0
    sel = (tg >= t0) & (tg < t1) & np.isfinite(p.x)
    p.gaze_rad = np.where(sel, np.angle(np.exp(1j * (to_robot + off))), p.gaze_rad)


def random_caller(
    rng: np.random.Generator,
    tg: np.ndarray,
    pid: str,
    t0: float,
    b: float,
    t_leave_by: float,
    d_stand: float,
    modality: str,
) -> SimPerson:
    """A caller who walks up to ``d_stand`` [m] at bearing ``b`` [rad] and calls by ``modality``, then leaves.

    ``several`` is two or three of speech, touch and face (drawn). A touch caller beyond arm's length steps in
    to pat the head and back to where it stood. The call starts when the caller has stopped (touch only: half
    a second before the first pat) and ends when it turns to leave.
    """
    ways = (
        {modality}
        if modality != "several"
        else set(rng.choice(["speech", "touch", "face"], size=int(rng.integers(2, 4)), replace=False).tolist())
    )
    b_stand = b + math.radians(rng.uniform(-8, 8))
    plan = Plan(t0, SPAWN_M, b + math.radians(rng.uniform(-15, 15))).go(d_stand, b_stand, rng.uniform(0.8, 1.3))
    t_call = plan.t + rng.uniform(0.5, 2.0)
    t_end = max(t_call + 10.0, min(t_call + rng.uniform(15.0, 35.0), t_leave_by))
    touches: list[tuple[float, int]] = []
    plan.wait_until(t_call)
    if "touch" in ways:
        t_in = rng.uniform(t_call, max(t_call, t_end - 8.0))
        if d_stand > 0.47:
            plan.wait_until(t_in).go(rng.uniform(0.38, 0.47), b_stand + math.radians(rng.uniform(-4, 4)), 0.6)
        t = max(plan.t, t_in) + rng.uniform(0.3, 1.0)
        for _ in range(int(rng.integers(1, 5))):
            touches.append((t, 1))
            t += rng.uniform(0.6, 1.5)
        if d_stand > 0.47:
            plan.wait_until(min(t + rng.uniform(0.5, 3.0), t_end - 1.5)).go(d_stand, b_stand, 0.5)
        if ways == {"touch"}:
            t_call = touches[0][0] - 0.5
            t_end = min(t_end, max(t, plan.t) + rng.uniform(3.0, 8.0))
    plan.wait_until(t_end).go(SPAWN_M, b + math.radians(rng.uniform(-70, 70)), rng.uniform(0.9, 1.3))
    utter = _utterances(rng, t_call, t_end - 0.5, gap=(1.5, 5.0), length=(0.8, 2.5)) if "speech" in ways else []
    p = person_from_plan(rng, tg, pid, "caller", plan, utter, [], touches, (t_call, t_end), attentive=True)
    extra = [t_call] if not utter else []  # a silent call starts when the caller has stopped
    if "face" in ways:  # turned to the robot and waving: a wave every 1-3 s is a call act as a word is
        _steady_gaze(p, tg, t_call, t_end)
        t = t_call + rng.uniform(1.0, 3.0)
        while t < t_end:
            extra.append(t)
            t += rng.uniform(1.0, 3.0)
    p.acts = np.unique(np.concatenate([p.acts, np.asarray(extra, dtype=float)]))
    return p


def close_watcher(rng: np.random.Generator, tg: np.ndarray, pid: str, t0: float, b: float, d: float) -> SimPerson:
    """Stands at ``d`` [m] for 10-30 s without calling: silent, looking around the room, glancing at the robot."""
    plan = Plan(t0, SPAWN_M, b).go(d, b + math.radians(rng.uniform(-10, 10)), rng.uniform(0.8, 1.2))
    t_stop = plan.t
    plan.wait_until(plan.t + rng.uniform(10.0, 30.0))
    t_go = plan.t
    plan.go(SPAWN_M, b + math.radians(rng.uniform(-60, 60)), 1.1)
    p = person_from_plan(rng, tg, pid, "watcher", plan, [], [], [], None, attentive=True)
    _glancing_gaze(rng, p, tg, t_stop, t_go)
    return p


def _cast(d: RandomDraw, rng: np.random.Generator, tg: np.ndarray) -> list[SimPerson]:
    dur = d.duration_s
    people: list[SimPerson] = []
    near: list[float] = []

    def bearing() -> float:
        b = free_bearing(rng, near)
        near.append(b)
        return b

    t0 = rng.uniform(0.0, 15.0)
    first = random_caller(rng, tg, "p1", t0, bearing(), dur - 10.0, d.caller_distance_m, d.caller_modality)
    people.append(first)
    call = tg[first.calling]
    c0, c1 = (float(call[0]), float(call[-1])) if call.size else (t0, t0 + 10.0)
    if d.second_caller:
        people.append(
            random_caller(
                rng,
                tg,
                f"p{len(people) + 1}",
                max(0.0, c0 - 4.0 + rng.uniform(2.0, 10.0)),
                bearing(),
                dur - 8.0,
                d.second_distance_m,
                d.second_modality,
            )
        )
    if d.teaser:
        people.append(teaser(rng, tg, f"p{len(people) + 1}", rng.uniform(0.0, dur - 20.0), bearing()))
    if d.watcher:
        people.append(
            close_watcher(rng, tg, f"p{len(people) + 1}", rng.uniform(0.0, dur - 25.0), bearing(), d.watcher_distance_m)
        )
    for _ in range(d.talking_passers):
        people.append(
            passer(rng, tg, f"p{len(people) + 1}", rng.uniform(-3.0, dur - 8.0), rng.uniform(0.8, 2.5), talk_prob=1.0)
        )
    for _ in range(max(0, int(rng.integers(3, 6)) - len(people))):
        people.append(passer(rng, tg, f"p{len(people) + 1}", rng.uniform(-3.0, dur - 8.0), rng.uniform(1.4, 4.5)))
    return people


def generate_random(seed: int) -> RandomInteraction:
    """The randomised log of ``seed``, in memory, with its draw and its sensors."""
    d = draw_scenario(seed)
    model = random_sensors(d)
    rng = _rng(seed, 1)
    tg = np.round(np.arange(0.0, d.duration_s + 1e-9, DT_S), 6)
    people = _cast(d, rng, tg)
    labelers = (Labeler(d.labeler_a_lag_s, d.labeler_a_patience_s), Labeler(d.labeler_b_lag_s, d.labeler_b_patience_s))
    sim = assemble(
        RANDOM_NAME, seed, rng, d.duration_s, tg, people, model, labelers, poster_prob=1.0 if d.poster else 0.0
    )
    return RandomInteraction(sim=sim, draw=d, model=model)


def scenario_yaml(d: RandomDraw) -> str:
    """``scenario.yaml``: the draw, one ``key: value`` a line (YAML; NaN as ``.nan``)."""
    lines = ["format: probdet-interaction-scenario/1", f"scenario: {RANDOM_NAME}"]
    for k, v in asdict(d).items():
        if isinstance(v, bool):
            s = "true" if v else "false"
        elif isinstance(v, float):
            s = ".nan" if math.isnan(v) else f"{v:.6g}"
        elif isinstance(v, str):
            s = f"'{v}'"
        else:
            s = str(v)
        lines.append(f"{k}: {s}")
    return "\n".join(lines) + "\n"


def simulate_random(seed: int, output_dir: str | Path) -> Path:
    """Write the randomised log of ``seed`` as an interaction directory, with its draw as ``scenario.yaml``."""
    r = generate_random(seed)
    out = write_interaction(output_dir, r.sim.meta, r.sim.events, people=r.sim.people, labels=r.sim.labels)
    atomic_write_text(Path(out) / SCENARIO_FILE, scenario_yaml(r.draw))
    return out


@dataclass(frozen=True, slots=True)
class _RandomScenario:
    """``interaction_random(seed, output_dir) -> Path``."""

    name: str = RANDOM_NAME
    description: str = (
        "randomised: callers at 0.4-2 m by speech, touch, face or several; watchers, teasers, "
        "talking passers-by; per-seed sensor rates and labelers (scenario.yaml)"
    )

    def __call__(self, seed: int, output_dir: Path) -> Path:
        return simulate_random(seed, output_dir)


RANDOM_SCENARIO = _RandomScenario()
