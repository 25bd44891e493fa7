import math

import numpy as np

from probdet.metrics.detection import prf, score_detections


def _deg(b):
    return np.radians(np.asarray(b, dtype=float))


def test_prf_reproduces_paper_table2():
    R, P, F = prf(18, 22, 17)
    assert (round(R, 2), round(P, 2), round(F, 2)) == (0.94, 0.77, 0.85)
    assert math.isnan(prf(0, 0, 0)[2])
    assert prf(3, 4, 0)[2] == 0.0


def test_scoring_rules_by_hand():
    # frame 0: moving person at 2 m, bearing 0; static box at 1 m bearing 90 (not visible)
    # frame 1: person at 2 m bearing 20; a moving robot at 4.8 m (ring ends at 4.52 m: not visible)
    # frame 2: person at 0.1 m (inside the robot body: not visible)
    gt_frame = np.array([0, 0, 1, 1, 2])
    gt_moving = np.array([1, 0, 1, 1, 1])
    b = _deg([0, 90, 20, -90, 0])
    r = np.array([2.0, 1.0, 2.0, 4.8, 0.1])
    det_frame = np.array([0, 0, 0, 1, 1, 2])
    det_b = _deg([4, 6, 90, 31, -90, 0])
    s = score_detections(
        gt_frame=gt_frame,
        gt_moving=gt_moving,
        gt_x_m=r * np.cos(b),
        gt_y_m=r * np.sin(b),
        det_frame=det_frame,
        det_bearing_rad=det_b,
        ring_m=(0.3, 4.52),
    )
    # frame 0: the 4-degree detection matches the person; 6 deg and 90 deg are false
    # frame 1: 31 deg is 11 deg off: false; -90 deg: the robot is not visible: false
    # frame 2: nothing visible: false
    assert (s.N_A, s.N_C, s.N_O) == (2, 1, 6)
    # the pairs (frame 0 person, frame 1 person) are rows 0 and 2; only the 4-degree detection matched
    np.testing.assert_array_equal(s.projected_row, [0, 2])
    np.testing.assert_array_equal(s.det_matched_row, [0, -1, -1, -1, -1, -1])


def test_matches_beyond_evaluation_range_are_ignored():
    gt = dict(
        gt_frame=np.array([0, 0]), gt_moving=np.array([1, 1]), gt_x_m=np.array([2.0, 0.0]), gt_y_m=np.array([0.0, 4.0])
    )
    s = score_detections(
        **gt, det_frame=np.array([0, 0]), det_bearing_rad=_deg([1, 89]), ring_m=(0.3, 4.52), max_range_m=3.0
    )
    assert (s.N_A, s.N_O, s.N_C) == (1, 1, 1)
    assert s.R == 1.0 and s.P == 1.0
    # the 89-degree detection matched the unprojected object (row 1): ignored, but its row is given
    np.testing.assert_array_equal(s.det_matched_row, [0, 1])
    np.testing.assert_array_equal(s.projected_row, [0])


def test_greedy_one_to_one_smallest_error_first():
    gt = dict(
        gt_frame=np.array([0, 0]),
        gt_moving=np.array([1, 1]),
        gt_x_m=2 * np.cos(_deg([0, 8])),
        gt_y_m=2 * np.sin(_deg([0, 8])),
    )
    # detection at 7 deg is closest to the object at 8; the one at 1 deg takes the object at 0
    s = score_detections(**gt, det_frame=np.array([0, 0, 0]), det_bearing_rad=_deg([7, 1, 3]), ring_m=(0.3, 4.52))
    assert (s.N_A, s.N_O, s.N_C) == (2, 3, 2)
    np.testing.assert_array_equal(s.projected_hit, [True, True])
    np.testing.assert_array_equal(s.det_matched_row, [1, 0, -1])


def test_detections_in_a_scene_without_any_object_are_all_false_alarms():
    empty = np.zeros(0)
    s = score_detections(
        gt_frame=empty,
        gt_moving=empty,
        gt_x_m=empty,
        gt_y_m=empty,
        det_frame=np.array([0, 1, 1]),
        det_bearing_rad=np.array([0.1, 0.2, -1.0]),
        ring_m=(0.3, 4.5),
        mount_m=(0.0, 0.0),
        max_range_m=4.0,
        match_deg=10.0,
    )
    assert (s.N_A, s.N_O, s.N_C) == (0, 3, 0) and s.P == 0.0
