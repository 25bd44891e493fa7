"""Both partner methods do a fixed amount of work per frame of events, whatever the history.

Not timed: the properties are structural. Each method visits the log frame by frame (the
events of one time stamp, batched), never event by event, and what a frame's update reads
and writes has the same size after a long history as after a short one; the person filters
do not accumulate. A frame of simultaneous reports in disjoint cells gives the state that the
same reports give one after the other.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from probdet.partner import evidence, friendliness, grid, track
from probdet.partner.map_cells import Cells
from probdet.partner.model import FACE, SOUND, SPEECH, TACTILE, Events, SensorModel, frames

CELLS = Cells.default()
MODEL = SensorModel()


def clutter(duration_s: float, per_frame: int, rng: np.random.Generator, frame_s: float = 0.1) -> Events:
    """``per_frame`` reports of all four functions at every frame of a ``duration_s`` log."""
    n_frames = int(round(duration_s / frame_s))
    t = np.repeat(np.round(np.arange(n_frames) * frame_s, 6), per_frame)
    k = rng.choice([FACE, SOUND, SPEECH, TACTILE], size=t.size, p=[0.5, 0.35, 0.05, 0.1])
    b = np.where(k == SPEECH, np.nan, rng.uniform(-math.pi, math.pi, t.size))
    r = np.where(k == FACE, 4.5 * np.sqrt(rng.uniform(0.01, 1.0, t.size)), np.nan)
    s = np.where(k == TACTILE, rng.choice([-1, 1], t.size), 0)
    return Events(t=t, function=k, bearing_rad=b, range_m=r, stimulus=s)


def _count(monkeypatch, module, name):
    calls: list[tuple[int, tuple[int, ...]]] = []
    real = getattr(module, name)

    def counted(state, events, start, stop, *rest):
        arrays = tuple(v.size for v in (getattr(state, f) for f in state.__slots__) if isinstance(v, np.ndarray))
        calls.append((stop - start, arrays))
        return real(state, events, start, stop, *rest)

    monkeypatch.setattr(module, name, counted)
    return calls


@pytest.mark.parametrize(
    ("method", "module", "name"), [("evidence", evidence, "update_frame"), ("paper", friendliness, "mark_frame")]
)
def test_the_log_is_visited_frame_by_frame_on_fixed_size_state(monkeypatch, method, module, name):
    rng = np.random.default_rng(22)
    for per_frame in (1, 40):
        ev = clutter(30.0, per_frame, rng)
        calls = _count(monkeypatch, module, name)
        run = evidence.run_evidence if method == "evidence" else friendliness.run_paper
        run(ev, CELLS, MODEL, np.arange(31.0))
        starts, _ = frames(ev)
        assert len(calls) == starts.size == 300  # one update per frame, however many reports it holds
        assert [c[0] for c in calls] == [per_frame] * 300
        sizes = {c[1] for c in calls}
        assert len(sizes) == 1  # the state read at the last frame is as big as at the first
        monkeypatch.undo()


def test_person_filters_do_not_accumulate():
    rng = np.random.default_rng(7)
    ev = clutter(60.0, 20, rng)
    starts, stops = frames(ev)
    tr = track.empty_tracks()
    sizes = []
    for a, e in zip(starts, stops, strict=True):
        tr = track.predict(tr, float(ev.t[a]), MODEL)
        face = ev.function[a:e] == FACE
        tr, _ = track.update_faces(tr, ev.bearing_rad[a:e][face], ev.range_m[a:e][face], MODEL)
        tr = track.prune(tr, MODEL)
        sizes.append(len(tr))
    first, second = max(sizes[150:300]), max(sizes[450:])
    assert 0 < second <= 1.3 * first  # steady clutter, steady number of filters: they are dropped


def _log(rows):
    t, k, b, r, s = zip(*rows, strict=True)
    return Events(
        t=np.array(t, float),
        function=np.array(k),
        bearing_rad=np.array(b, float),
        range_m=np.array(r, float),
        stimulus=np.array(s),
    )


def test_a_frame_of_reports_in_disjoint_cells_is_the_reports_one_after_the_other():
    ctx = grid.make_context(CELLS, MODEL)
    warm = _log([(0.0, FACE, 0.3, 1.0, 0), (0.0, SOUND, 2.0, math.nan, 0)])
    s0 = grid.initial_state(ctx)
    for i in range(2):
        s0, _ = grid.update(s0, warm, i, ctx)
    s0 = grid.advance(s0, 0.5, ctx)
    frame = _log(
        [
            (0.5, TACTILE, math.radians(-90.0), math.nan, 1),
            (0.5, SPEECH, math.nan, math.nan, 0),
            (0.5, SOUND, 2.0, math.nan, 0),
            (0.5, FACE, 0.31, 1.05, 0),
            (0.5, FACE, -2.5, 3.0, 0),
        ]
    )
    batched, dep = grid.update_frame(s0, frame, 0, 5, ctx)
    one_by_one = s0
    for i in range(5):
        one_by_one, d = grid.update(one_by_one, frame, i, ctx)
        for key in dep:
            assert_allclose(dep[key][i], d[key], atol=1e-12)
    for f in ("L", "last_report_s", "engagement", "comfort", "sound_memory", "face_sums"):
        assert_allclose(getattr(batched, f), getattr(one_by_one, f), rtol=1e-12, atol=1e-12, err_msg=f)


def test_a_frame_of_faces_far_apart_updates_the_filters_as_one_after_the_other():
    tr = track.empty_tracks()
    for t in (0.0, 0.2, 0.4):
        tr = track.predict(tr, t, MODEL)
        tr, take = track.update_faces(tr, np.array([0.3, -2.0, 2.5]), np.array([1.0, 2.0, 3.0]), MODEL)
        assert_array_equal(take, [0, 1, 2])  # each person keeps the track started at the first frame
    seq = track.empty_tracks()
    for t in (0.0, 0.2, 0.4):
        seq = track.predict(seq, t, MODEL)
        for b, r in ((0.3, 1.0), (-2.0, 2.0), (2.5, 3.0)):
            seq, _ = track.update_face(seq, b, r, MODEL)
    for f in ("x", "P", "mu", "last_s", "n"):
        assert_allclose(getattr(tr, f), getattr(seq, f), rtol=1e-10, atol=1e-12, err_msg=f)


def test_two_reports_in_one_gate_share_no_track():
    tr = track.predict(track.update_face(track.empty_tracks(), 0.3, 1.0, MODEL)[0], 0.2, MODEL)
    tr2, take = track.update_faces(tr, np.array([0.301, 0.299]), np.array([1.0, 1.01]), MODEL)
    assert sorted(take.tolist()) == [0, 1] and len(tr2) == 2  # one face per person per frame


def test_a_log_of_distinct_time_stamps_is_taken_in_frames_of_the_grid(monkeypatch):
    # every report with its own time stamp (no two share one): the grid still takes them a frame
    # of FRAME_S at a time, no frame straddles a step, and the number of updates is set by the
    # duration, not by the number of reports
    rng = np.random.default_rng(31)
    for n in (3000, 30000):
        t = np.sort(rng.uniform(0.0, 10.0, n))
        ev = Events(
            t=t,
            function=rng.choice([FACE, SOUND], n),
            bearing_rad=rng.uniform(-3, 3, n),
            range_m=rng.uniform(0.5, 4.0, n),
            stimulus=np.zeros(n, int),
        )
        calls = _count(monkeypatch, evidence, "update_frame")
        steps = np.arange(11.0)
        evidence.run_evidence(ev, CELLS, MODEL, steps)
        assert sum(c[0] for c in calls) == n  # every report taken once
        assert len(calls) <= 10.0 / evidence.FRAME_S + steps.size
        starts, stops = frames(ev, window_s=evidence.FRAME_S, steps_t=steps)
        seen = np.searchsorted(steps, ev.t - 1e-9)
        assert np.all(seen[starts] == seen[stops - 1])  # a frame lies between two steps
        assert np.all(ev.t[stops - 1] - ev.t[starts] < evidence.FRAME_S)
        monkeypatch.undo()
