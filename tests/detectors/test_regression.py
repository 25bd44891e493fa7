"""End-to-end regressions on simulated sequences: the paper's headline and ours (issues 4 and 5)."""

from pathlib import Path

import numpy as np
import pytest

from probdet.detectors.run_on_source import run_sequence
from probdet.io.sequence import read_sequence
from probdet.metrics.detection import prf, score_detections
from probdet.sim.scenarios import SCENARIOS

SEEDS = (0, 1, 2, 3)


@pytest.fixture(scope="module")
def table2(tmp_path_factory):
    root = tmp_path_factory.mktemp("table2")
    return [read_sequence(SCENARIOS["table2_pass_robot"](s, Path(root) / f"s{s}")) for s in SEEDS]


_CACHE: dict[str, tuple[float, float, float]] = {}


def _pooled(seqs, method, config=None):
    """R, P, F of ``method`` pooled over ``seqs`` (computed once per method in this module)."""
    if config is None and method in _CACHE:
        return _CACHE[method]
    totals = np.zeros(3, dtype=int)
    for seq in seqs:
        res = run_sequence(seq, method, config)
        frames = np.array([f for f, _, ds in res for _ in ds], dtype=int)
        bearings = np.array([d.bearing_rad for _, _, ds in res for d in ds])
        gt = seq.groundtruth
        s = score_detections(gt_frame=gt.frame, gt_moving=gt.moving, gt_x_m=gt.x, gt_y_m=gt.y,
                             det_frame=frames, det_bearing_rad=bearings, ring_m=seq.camera.floor_ring_m())
        totals += (s.N_A, s.N_O, s.N_C)
    out = prf(*totals)
    if config is None:
        _CACHE[method] = out
    return out


def test_paper_beats_simple_and_previous_on_table2(table2):
    """Paper Table 2's headline: the dynamic threshold beats the constant one and the image-only method."""
    _, _, F_paper = _pooled(table2, "paper")
    _, _, F_simple = _pooled(table2, "simple")
    _, _, F_previous = _pooled(table2, "previous")
    assert F_paper > F_simple
    assert F_paper > F_previous + 0.2


def test_probabilistic_is_precise_and_beats_the_paper_on_table2(table2):
    R, P, F = _pooled(table2, "probabilistic")
    _, _, F_paper = _pooled(table2, "paper")
    assert P >= 0.8
    assert F > F_paper + 0.1


def test_static_drive_has_few_false_alarms(tmp_path):
    seq = read_sequence(SCENARIOS["static_drive"](0, tmp_path / "s"))
    for method, limit in (("paper", 10), ("probabilistic", 5)):
        res = run_sequence(seq, method)
        late = sum(len(ds) for _, t, ds in res if t >= 1.0)
        assert late <= limit, (method, late)


def test_recentred_windows_do_not_slide_into_false_alarms(tmp_path):
    """Far walls along the drive (this seed's camera sees 6.8 m): chained tracking windows slide
    along the wall-floor edge and the slide reads as motion; windows re-centred on the filtered
    point do not accumulate it."""
    seq = read_sequence(SCENARIOS["static_drive"](1, tmp_path / "s"))
    late = {}
    for recentre in (True, False):
        res = run_sequence(seq, "probabilistic", {"recentre": recentre})
        late[recentre] = sum(len(ds) for _, t, ds in res if t >= 1.0)
    assert late[True] <= 40 and 3 * late[True] < late[False], late


def test_a_light_change_does_not_read_as_motion(tmp_path):
    """The light drops or rises by a factor 0.6-1.25 mid-sequence: Lucas-Kanade without the global
    gain between frames shifts windows on every edge, which the filters take for motion."""
    seq = read_sequence(SCENARIOS["illumination_change"](0, tmp_path / "s"))
    P = {}
    for gain in (True, False):
        _, P[gain], _ = _pooled([seq], "probabilistic", {"gain_compensation": gain})
    assert P[True] >= 0.9 and P[True] > P[False] + 0.1, P
