"""interaction_random: the draw is deterministic and honours its ranges; the grid's band-free call rules and its
face-rate estimate on small synthetic logs."""

from __future__ import annotations

import math
from dataclasses import asdict

import numpy as np
import pytest

from probdet.io.interaction import read_interaction
from probdet.io.yamlio import load_yaml
from probdet.partner.evidence import run_evidence
from probdet.partner.map_cells import Cells
from probdet.partner.model import FACE, SOUND, SPEECH, Events, SensorModel
from probdet.partner.rates import FaceRate
from probdet.sim.interaction_random import (
    MODALITIES,
    RANGES,
    draw_scenario,
    generate_random,
    random_sensors,
    simulate_random,
)

CELLS = Cells.default()


def test_the_draw_is_deterministic_and_within_its_ranges():
    draws = [draw_scenario(s) for s in range(300)]
    assert draws == [draw_scenario(s) for s in range(300)]
    assert draw_scenario(10000) != draw_scenario(0)
    for d in draws:
        for k, (lo, hi) in RANGES.items():
            v = getattr(d, k)
            if k == "second_distance_m" and not d.second_caller or k == "watcher_distance_m" and not d.watcher:
                assert math.isnan(v)
                continue
            assert lo <= v <= hi, (d.seed, k, v)
        assert d.caller_modality in MODALITIES and 0 <= d.talking_passers <= 2
    # the ranges are explored, not a corner of them
    dist = np.array([d.caller_distance_m for d in draws])
    assert dist.min() < 0.5 and dist.max() > 1.9
    assert {d.caller_modality for d in draws} == set(MODALITIES)
    hz = np.array([d.face_hz for d in draws])
    assert hz.min() < 2.5 and hz.max() > 14.5
    fa = np.array([d.false_alarm_scale for d in draws])
    assert fa.min() < 0.35 and fa.max() > 2.6 and 0.8 < np.median(fa) < 1.2  # log-uniform around 1


def test_the_sensors_follow_the_draw():
    d = draw_scenario(7)
    m, base = random_sensors(d), SensorModel()
    assert m.functions.face.scan_hz == d.face_hz and m.functions.face.detection_prob == d.face_found
    assert m.functions.speech.detection_prob == d.speech_found
    assert math.isclose(math.degrees(m.functions.sound.bearing_sigma_rad), d.sound_sigma_deg)
    for k in ("tactile", "speech", "sound", "face"):
        fa = getattr(m.functions, k).false_alarm_hz
        assert math.isclose(fa, getattr(base.functions, k).false_alarm_hz * d.false_alarm_scale)


def test_the_log_is_deterministic_and_its_draw_is_written_beside_it(tmp_path):
    a, b = generate_random(3), generate_random(3)
    assert np.array_equal(a.sim.events.t, b.sim.events.t)
    assert np.array_equal(a.sim.events.bearing_rad, b.sim.events.bearing_rad, equal_nan=True)
    assert a.sim.roles[0] == "caller" and ("watcher" in a.sim.roles) == a.draw.watcher
    # faces come at the drawn frame rate (not rounded to the motion grid)
    tf = np.unique(a.sim.events.t[(a.sim.events.function == FACE) & (a.sim.source >= 0)])
    assert abs(np.diff(tf).min() - 1.0 / a.draw.face_hz) < 0.002
    out = simulate_random(3, tmp_path / "run")
    run = read_interaction(out)  # the reader ignores scenario.yaml
    assert len(run.events) == len(a.sim.events)
    got = load_yaml(out / "scenario.yaml")
    for k, v in asdict(a.draw).items():
        if isinstance(v, float):
            assert (math.isnan(v) and math.isnan(got[k])) or math.isclose(got[k], v, rel_tol=1e-5), k
        else:
            assert got[k] == v, k


def _log(rows: list[tuple[float, int, float, float]]) -> Events:
    rows.sort(key=lambda r: (r[0], r[1]))
    t, f, b, r = (np.array(x) for x in zip(*rows, strict=True))
    return Events(
        t=np.round(t, 3),
        function=f.astype(int),
        bearing_rad=np.deg2rad(b),
        range_m=r,
        stimulus=np.zeros(t.size, dtype=int),
    )


def _faces(rng, t0, t1, hz, found, bearing_deg, range_m, on=None):
    tf = np.arange(t0, t1, 1.0 / hz)
    keep = rng.random(tf.size) < found
    if on is not None:
        keep &= on(tf)
    return [(float(t), FACE, bearing_deg + rng.normal(0, 1.0), range_m + rng.normal(0, 0.03)) for t in tf[keep]]


def _chosen(ev_log: Events, steps: np.ndarray, model: SensorModel | None = None):
    tr = run_evidence(ev_log, CELLS, model or SensorModel(), steps)
    return tr


def test_a_caller_at_social_distance_who_talks_is_selected():
    """1.3 m, facing the robot with look-aways, talking: sound localises the voice, speech recognises it."""
    rng = np.random.default_rng(0)
    rows = _faces(rng, 0.0, 30.0, 5.0, 0.85, 30.0, 1.3, on=lambda t: (t % 6.0) < 4.5)
    for u0 in np.arange(2.0, 30.0, 4.0):  # utterances of 2 s every 4 s
        rows += [(float(t), SOUND, 30.0 + rng.normal(0, 3.0), math.nan) for t in np.arange(u0, u0 + 2.0, 0.2)]
        rows.append((u0 + 2.0, SPEECH, math.nan, math.nan))
    steps = np.arange(0.0, 31.0)
    tr = _chosen(_log(rows), steps)
    late = steps >= 6
    assert np.all(tr.band[late] >= 0)
    x, y = tr.range_m[late] * np.cos(tr.bearing_rad[late]), tr.range_m[late] * np.sin(tr.bearing_rad[late])
    err = np.hypot(x - 1.3 * math.cos(math.radians(30)), y - 1.3 * math.sin(math.radians(30)))
    assert np.all(err < 0.5)


def test_a_silent_watcher_close_by_is_not_selected():
    """0.5 m, silent, looking around the room and glancing at the robot for a second every 8 s."""
    rng = np.random.default_rng(1)
    rows = _faces(rng, 0.0, 40.0, 5.0, 0.85, -90.0, 0.5, on=lambda t: (t % 8.0) < 1.0)
    tr = _chosen(_log(rows), np.arange(0.0, 41.0))
    assert np.all(tr.band < 0)


@pytest.mark.parametrize(("hz", "found"), [(2.5, 0.5), (12.0, 0.9)])
def test_a_face_only_caller_is_selected_whatever_the_face_rate(hz, found):
    """1.8 m, turned to the robot the whole time, silent: the attention is the share of the *estimated* rate."""
    rng = np.random.default_rng(2)
    rows = _faces(rng, 0.0, 40.0, hz, found, 120.0, 1.8)
    rows += _faces(rng, 0.0, 40.0, hz, found, -60.0, 1.0, on=lambda t: (t % 8.0) < 1.0)  # a glancing watcher
    steps = np.arange(0.0, 41.0)
    tr = _chosen(_log(rows), steps)
    late = steps >= 15
    assert np.mean(tr.band[late] >= 0) > 0.75  # at 1.25 faces/s the share of faces received is noisy
    chosen = tr.bearing_rad[late][tr.band[late] >= 0]
    assert np.all(np.abs(np.rad2deg(chosen) - 120.0) < 10.0)


def test_the_face_rate_estimate_converges_to_the_true_rate():
    """Frames at 7 Hz; a person found in 60 % of them, looking away now and then; false faces between frames."""
    rng = np.random.default_rng(3)
    est = FaceRate(4.25, 0.85)
    assert est.rate_hz() == 4.25  # nothing seen yet: the nominal rate
    frames = np.arange(0.0, 120.0, 1.0 / 7.0)
    away = (frames % 9.0) > 7.5
    found = (rng.random(frames.size) < 0.6) & ~away
    fa = np.sort(rng.uniform(0, 120, 40))
    last = -np.inf
    times = sorted([(t, "p") for t in frames[found]] + [(t, "fa") for t in fa])
    for t, who in times:
        if who == "p":
            est.add_frame(float(t), np.array([t - last]) if np.isfinite(last) else np.zeros(0))
            last = t
        else:
            est.add_frame(float(t), np.zeros(0))
    assert abs(est.period_s() - 1.0 / 7.0) < 0.005
    assert abs(est.detection_prob(est.period_s()) - 0.6) < 0.05
    assert abs(est.rate_hz() - 4.2) < 0.4
