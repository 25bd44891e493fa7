"""Grouping that respects a person's footprint: links capped on the floor, bearing from the contact, flanks."""

import numpy as np
import pytest

from probdet.detectors.grouping import group_points, group_points_labelled


def _polar(deg, rng_m):
    deg, rng_m = np.broadcast_arrays(np.asarray(deg, float), np.asarray(rng_m, float))
    return np.stack([rng_m * np.cos(np.radians(deg)), rng_m * np.sin(np.radians(deg))], axis=1)


def _person_and_wall_base():
    """A person's contact at 2 m on rays -3..3 deg, the wall base it uncovers at 3.5 m on rays 4..9 deg."""
    person = _polar(np.arange(-3, 4), 2.0)
    wall = _polar(np.arange(4, 10), 3.5)
    return np.concatenate([person, wall]), np.ones(13)


def test_a_person_and_the_farther_wall_base_on_the_next_rays_are_two_groups():
    pts, s = _person_and_wall_base()
    old = group_points(pts, s, max_gap_rad=np.radians(10), max_gap_m=0.8)
    assert len(old) == 1 and np.degrees(old[0].bearing_rad) > 2.0  # the centroid is pulled onto the wall base
    dets = group_points(pts, s, max_gap_rad=np.radians(10), max_gap_m=0.8, max_link_m=0.6)
    assert len(dets) == 2
    person = min(dets, key=lambda d: d.range_m)
    assert abs(np.degrees(person.bearing_rad)) < 1e-9 and person.range_m == pytest.approx(2.0)
    wall = max(dets, key=lambda d: d.range_m)
    assert np.degrees(wall.bearing_rad) == pytest.approx(6.5) and wall.range_m == pytest.approx(3.5)


def test_the_bearing_comes_from_the_contact_not_the_background():
    pts, s = _person_and_wall_base()
    dets = group_points(pts, s, max_gap_rad=np.radians(10), max_gap_m=0.8, contact_m=0.3)
    assert len(dets) == 1
    assert abs(np.degrees(dets[0].bearing_rad)) < 1e-9 and dets[0].range_m == pytest.approx(2.0)
    np.testing.assert_allclose([dets[0].x_m, dets[0].y_m], [2.0, 0.0], atol=1e-12)


def test_the_flank_behind_a_nearer_group_is_dropped_and_a_lone_far_group_kept():
    pts, s = _person_and_wall_base()
    dets = group_points(pts, s, max_gap_rad=np.radians(10), max_link_m=0.6, flank_reach_m=0.07, flank_m=0.5)
    assert len(dets) == 1 and dets[0].range_m == pytest.approx(2.0)
    far = _polar(np.arange(40, 46), 3.5)  # the same wall base, away from any person: a group of its own
    both = np.concatenate([pts, far])
    dets = group_points(both, np.ones(19), max_gap_rad=np.radians(10), max_link_m=0.6, flank_reach_m=0.07)
    assert sorted(round(np.degrees(d.bearing_rad), 6) for d in dets) == [0.0, 42.5]


def test_two_people_side_by_side_are_two_detections():
    # two people at 1 m whose nearest contacts are 0.65 m apart: group_m (0.8 m, one person's legs) joins them
    a, b = _polar(np.arange(-25, -18), 1.0), _polar(np.arange(19, 26), 1.0)
    pts = np.concatenate([a, b])
    assert len(group_points(pts, np.ones(14), max_gap_rad=np.radians(10), max_gap_m=0.8)) == 1
    dets = group_points(pts, np.ones(14), max_gap_rad=np.radians(10), max_gap_m=0.8, max_link_m=0.6)
    assert sorted(round(np.degrees(d.bearing_rad), 6) for d in dets) == [-22.0, 22.0]


def test_capped_contact_grouping_matches_a_union_find_reference(rng, reference_groups):
    for trial in range(200):
        n = int(rng.integers(1, 40))
        cluster = rng.integers(0, 4, size=n)
        bearing = rng.uniform(-np.pi, np.pi, size=4)[cluster] + rng.normal(0, 0.15, size=n)
        rng_m = rng.uniform(0.5, 4.0, size=n)
        pts = np.stack([rng_m * np.cos(bearing), rng_m * np.sin(bearing)], axis=1)
        got = group_points(pts, np.ones(n), max_gap_rad=np.radians(10), max_gap_m=0.8, max_link_m=0.6, contact_m=0.3)
        ref = reference_groups(
            pts, np.ones(n), max_gap_rad=np.radians(10), max_gap_m=0.8, max_link_m=0.6, contact_m=0.3
        )
        assert len(got) == len(ref), trial
        for d, (mean, near, _) in zip(got, ref, strict=True):
            assert abs(np.angle(np.exp(1j * (d.bearing_rad - mean)))) < 1e-9
            assert d.range_m == pytest.approx(near)


def test_a_group_wider_than_a_person_is_cut_and_one_stride_is_not():
    # two people at 1.2 m, 0.66 m apart at their nearest contacts: group_m joins them into a group 1.2 m wide
    a, b = _polar(np.arange(-30, -15), 1.2), _polar(np.arange(16, 31), 1.2)
    pts = np.concatenate([a, b])
    assert len(group_points(pts, np.ones(30), max_gap_rad=np.radians(10), max_gap_m=0.8)) == 1
    dets = group_points(pts, np.ones(30), max_gap_rad=np.radians(10), max_gap_m=0.8, max_extent_m=1.0)
    assert sorted(round(np.degrees(d.bearing_rad), 6) for d in dets) == [-23.0, 23.0]
    # one person's two feet at the ends of a 0.7 m stride across the line of sight at 1.5 m: one group
    feet = np.concatenate([_polar([-14.0, -13.0], 1.5), _polar([13.0, 14.0], 1.5)])
    dets = group_points(feet, np.ones(4), max_gap_rad=np.radians(10), max_gap_m=0.8, max_extent_m=1.0)
    assert len(dets) == 1 and abs(dets[0].bearing_rad) < 1e-9


def test_labels_name_each_points_detection():
    pts, s = _person_and_wall_base()
    dets, labels = group_points_labelled(pts, s, max_gap_rad=np.radians(10), max_link_m=0.6, flank_reach_m=0.07)
    assert len(dets) == 1
    np.testing.assert_array_equal(labels, [0] * 7 + [-1] * 6)
