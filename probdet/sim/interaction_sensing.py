"""What the robot's four functions report about the simulated people (paper Table 1, Sec. 2.1.2).

The functions report only from inside their effective areas (the
:class:`~probdet.partner.sensor_functions.FunctionSpec` of the sensor model): faces turned toward the
robot and not hidden behind a nearer person, to 4.5 m, with a bearing error, a range error
growing as r^2 and a per-person range bias (faces differ in size); the loudest sounding person
within 3 m, bearing only; recognised utterances within 1.5 m; touches within 0.5 m on the
nearest of eight body sensors. Every function has missed detections and false alarms, and half the
scenes hold a poster whose printed face is sometimes detected.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from probdet.geometry import wrap_angle_rad
from probdet.partner.model import FACE, SOUND, SPEECH, TACTILE, SensorModel
from probdet.sim.interaction_people import DT_S, SimPerson

__all__ = ["BODY_RADIUS_M", "SensedEvent", "sense"]

BODY_RADIUS_M = 0.2  # a person's footprint, for occlusion of faces [m]


@dataclass(frozen=True, slots=True)
class SensedEvent:
    """One report of a sensor function, before rounding to the file's precision."""

    t: float  # time [s]
    function: int  # TACTILE, SPEECH, SOUND or FACE
    bearing_rad: float  # NaN where the function does not measure it
    range_m: float  # NaN where the function does not measure it
    stimulus: int  # +1 comfortable, -1 uncomfortable (touch), 0 otherwise
    source: int  # index of the person, -1 a false alarm, -2 the poster


def _frames(scan_hz: float, tg: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """A function's frame times [s] at ``scan_hz`` over the motion grid ``tg``, and the motion sample of each.

    At rates whose period is a multiple of the motion step these are the motion samples themselves.
    """
    tf = np.round(np.arange(0.0, tg[-1] + 1e-9, 1.0 / scan_hz), 6)
    return tf, np.minimum(np.round(tf / DT_S).astype(int), tg.size - 1)


def sense(
    rng: np.random.Generator,
    people: list[SimPerson],
    tg: np.ndarray,
    duration: float,
    model: SensorModel,
    poster_prob: float = 0.5,
) -> list[SensedEvent]:
    """The events the four functions report about ``people``, and the false alarms (one :class:`SensedEvent` each).

    A poster with a printed face hangs in the scene with probability ``poster_prob`` (one draw either way).
    """
    F = model.functions
    X = np.stack([p.x for p in people])
    Y = np.stack([p.y for p in people])
    R, Bear = np.hypot(X, Y), np.arctan2(Y, X)  # the person: effective areas, touch
    HX = np.stack([p.head_x for p in people])
    HY = np.stack([p.head_y for p in people])
    HR, HB = np.hypot(HX, HY), np.arctan2(HY, HX)  # the head: what face and sound measure
    present = np.isfinite(R)
    ev: list[SensedEvent] = []
    # face: turned toward the robot, not hidden behind a nearer person, inside the range
    tf, idx = _frames(F.face.scan_hz, tg)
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
        SensedEvent(float(tf[s_]), FACE, float(bm_), max(0.2, float(rm_)), 0, int(p_))
        for s_, bm_, rm_, p_ in zip(sis, bm, rm, pis, strict=True)
    ]
    if rng.random() < poster_prob:  # a poster with a printed face
        pb, pr = rng.uniform(-math.pi, math.pi), rng.uniform(2.0, 4.4)
        for t in tf[rng.random(idx.size) < 0.04]:
            ev.append(
                SensedEvent(
                    t,
                    FACE,
                    pb + rng.normal(0.0, F.face.bearing_sigma_rad),
                    pr + rng.normal(0.0, F.face.range_sigma(pr)),
                    0,
                    -2,
                )
            )
    # sound: the loudest sounding person within range (1 / r^2), bearing only
    tf, idx = _frames(F.sound.scan_hz, tg)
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
            SensedEvent(
                float(tf[si]), SOUND, HB[pi, idx[si]] + rng.normal(0.0, F.sound.bearing_sigma_rad), math.nan, 0, pi
            )
        )
    # speech: an utterance ending within range is recognised with detection_prob
    for pi, p in enumerate(people):
        for _, t1 in p.utterances:
            k = min(int(round(t1 / DT_S)), tg.size - 1)
            if np.isfinite(R[pi, k]) and R[pi, k] <= F.speech.range_m and rng.random() < F.speech.detection_prob:
                ev.append(SensedEvent(tg[k], SPEECH, math.nan, math.nan, 0, pi))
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
            ev.append(SensedEvent(tg[k], TACTILE, float(sens[j]), math.nan, stim, pi))
    # false alarms, inside each function's area
    for k, spec in ((FACE, F.face), (SOUND, F.sound), (SPEECH, F.speech), (TACTILE, F.tactile)):
        n = int(rng.poisson(spec.false_alarm_hz * duration))
        ts = np.round(rng.uniform(0.0, duration, n), 1)
        for t in ts:
            if k == FACE:
                r = spec.range_m * math.sqrt(rng.uniform(0.01, 1.0))  # uniform over the area
                ev.append(SensedEvent(t, k, rng.uniform(-math.pi, math.pi), r, 0, -1))
            elif k == SOUND:
                ev.append(SensedEvent(t, k, rng.uniform(-math.pi, math.pi), math.nan, 0, -1))
            elif k == SPEECH:
                ev.append(SensedEvent(t, k, math.nan, math.nan, 0, -1))
            else:
                ev.append(SensedEvent(t, k, float(rng.choice(sens)), math.nan, int(rng.choice([-1, 1])), -1))
    return ev
