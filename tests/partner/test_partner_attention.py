"""The attention's exposure (probdet.partner.grid_readout.py): a person who has just arrived is judged on the
faces expected since its arrival, not over a whole attention window."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np

from probdet.partner.evidence import run_evidence
from probdet.partner.grid import initial_state, make_context, window_s
from probdet.partner.grid_readout import exposure, face_onset
from probdet.partner.map_cells import Cells
from probdet.partner.model import FACE, Events, SensorModel

CELLS = Cells.default()
MODEL = SensorModel()
CTX = make_context(CELLS, MODEL)


def test_exposure_is_the_window_weight_since_the_onset():
    s = replace(initial_state(CTX), t_s=50.0)
    W = window_s(s, CTX)
    floor = min(MODEL.evidence.attention_min_exposure_s, W)
    ages = np.array([0.1, 1.0, 3.0, 10.0, 50.0])
    onset = np.full(CELLS.shape, np.inf)
    onset[1, : ages.size] = 50.0 - ages
    e = exposure(s, CTX, onset)
    assert np.allclose(e[1, : ages.size], np.clip(W * (1 - np.exp(-ages / W)), floor, W))
    assert np.all(np.diff(e[1, : ages.size]) >= 0) and e[1, 0] == floor  # a face or two: the floor
    assert np.all(e[onset == np.inf] == W)  # no spell: the whole window, as without exposure
    # without the floor, three seconds into a spell weigh W (1 - exp(-3 / W)) of the window
    low = make_context(CELLS, replace(MODEL, evidence=replace(MODEL.evidence, attention_min_exposure_s=0.5)))
    assert math.isclose(exposure(s, low, onset)[1, 2], W * (1 - math.exp(-3.0 / W)))


def test_a_spell_lasts_through_a_look_away_and_ends_after_a_long_absence():
    s = initial_state(CTX)
    gap = MODEL.evidence.attention_window_max_s
    last = s.last_report_s.copy()
    onset = np.full(CELLS.shape, np.inf)
    last[FACE, 1, 5] = 10.4  # a face arrives between the steps at 10 and 11
    onset = face_onset(replace(s, t_s=11.0, last_report_s=last), CTX, onset, 10.0)
    assert onset[1, 5] == 10.0 and onset[2, 6] == 10.0 and onset[0, 4] == 10.0  # the cell and its neighbours
    assert onset[3, 5] == np.inf and onset[1, 8] == np.inf
    onset = face_onset(replace(s, t_s=11.0 + gap - 1.0, last_report_s=last), CTX, onset, 10.0 + gap - 1.0)
    assert onset[1, 5] == 10.0  # looked away for less than the gap: the same spell
    onset = face_onset(replace(s, t_s=11.0 + gap, last_report_s=last), CTX, onset, 10.0 + gap)
    assert onset[1, 5] == np.inf  # gone for longer: the spell is over


def _faces(rng, t0, t1, hz, found, bearing_deg, range_m, on=None):
    tf = np.arange(t0, t1, 1.0 / hz)
    keep = rng.random(tf.size) < found
    if on is not None:
        keep &= on(tf)
    return [(float(t), bearing_deg + rng.normal(0, 1.0), range_m + rng.normal(0, 0.03)) for t in tf[keep]]


def _first_selected(rows, steps, bearing_deg, model=MODEL):
    rows.sort()
    t, b, r = (np.array(x) for x in zip(*rows, strict=True))
    ev = Events(
        t=np.round(t, 3),
        function=np.full(t.size, FACE),
        bearing_rad=np.deg2rad(b),
        range_m=r,
        stimulus=np.zeros(t.size, dtype=int),
    )
    tr = run_evidence(ev, CELLS, model, steps)
    hit = (tr.band >= 0) & (np.abs(np.rad2deg(np.angle(np.exp(1j * tr.bearing_rad))) - bearing_deg) < 10.0)
    return float(steps[np.argmax(hit)]) if hit.any() else math.inf


def test_an_arriving_face_only_caller_is_selected_within_seconds_whatever_the_face_rate():
    """A caller turns up at 1.6 m at t = 20 s, facing the robot, silent, while a watcher glances from 1 m."""
    steps = np.arange(0.0, 41.0)
    for seed, (hz, found) in enumerate([(2.5, 0.6), (5.0, 0.85), (12.0, 0.5)]):
        rng = np.random.default_rng(seed)
        rows = _faces(rng, 0.0, 40.0, hz, found, -60.0, 1.0, on=lambda t: (t % 8.0) < 1.5)  # the watcher
        rows += _faces(rng, 20.0, 40.0, hz, found, 120.0, 1.6)
        t_first = _first_selected(list(rows), steps, 120.0)
        assert 20.0 < t_first <= 24.0, (hz, found, t_first)
        # judged over the whole window instead, the same caller waits for the window to fill: the longer the
        # window (16 expected faces: 10 s at 1.5 faces/s), the longer the wait
        whole = replace(MODEL, evidence=replace(MODEL.evidence, attention_min_exposure_s=1e3))
        t_whole = _first_selected(list(rows), steps, 120.0, whole)
        assert t_whole >= t_first and (t_whole >= t_first + 5.0 or hz > 2.5), (hz, t_whole, t_first)
