"""Scenario suite: every scenario is sensible, free space is free, same name + seed = same bytes."""

from __future__ import annotations

import sys
import types
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from probdet.errors import InputError
from probdet.io.sequence import read_sequence
from probdet.sim import all_scenarios
from probdet.sim.motion import simulate_odometry
from probdet.sim.scenarios import FREE_SPACE, SCENARIOS
from probdet.sim.simulation import groundtruth_rows, streams, true_poses, write_simulation

REQUIRED = {
    "table2_pass_robot",
    "p1",
    "p2",
    "p3",
    "p4",
    "p5",
    "two_people_crossing",
    "illumination_change",
    "dense_clutter",
    "two_colour_floor",
    "odometry_scale_3pct",
    "static_drive",
    "table2_paper_conditions",
}


@pytest.fixture(scope="module")
def built():
    return {name: SCENARIOS[name].build(1) for name in sorted(SCENARIOS)}


def _rect_distance(xy: np.ndarray) -> np.ndarray:
    """Distance [m] of (N, 2) points to the free-space rectangle (0 inside)."""
    dx = np.maximum.reduce([FREE_SPACE.x[0] - xy[:, 0], xy[:, 0] - FREE_SPACE.x[1], np.zeros(len(xy))])
    dy = np.maximum.reduce([FREE_SPACE.y[0] - xy[:, 1], xy[:, 1] - FREE_SPACE.y[1], np.zeros(len(xy))])
    return np.hypot(dx, dy)


def test_the_suite_has_the_required_scenarios():
    assert REQUIRED <= set(SCENARIOS)
    assert REQUIRED <= set(all_scenarios())


def test_free_space_is_free_in_frame_0(built):
    for name, sim in built.items():
        P = true_poses(sim)
        np.testing.assert_allclose(P[0], 0.0, atol=1e-12)
        rows = [r for r in groundtruth_rows(sim, P) if r["frame"] == 0]
        xy = np.array([[r["x"], r["y"]] for r in rows]).reshape(-1, 2)
        radius = np.array([r["radius"] for r in rows])
        assert np.all(_rect_distance(xy) > radius), name
        for prim in sim.scene.primitives(0.0):  # every drawn shape, not only the footprints
            assert _rect_distance(np.array([[prim.x, prim.y]]))[0] > prim.radius, (name, prim)


def test_objects_stay_in_the_room_and_clear_of_the_robot(built):
    for name, sim in built.items():
        t = sim.times()
        P = true_poses(sim)
        room = sim.scene.room
        for ob in sim.scene.obstacles:
            assert room.contains(np.array([[ob.x, ob.y]]), margin_m=ob.radius)[0], (name, ob.object_id)
            assert np.min(np.hypot(ob.x - P[:, 0], ob.y - P[:, 1])) > ob.radius + 0.3, (name, ob.object_id)
        for a in sim.scene.actors:
            xy, _ = a.footprint(t)
            assert np.all(room.contains(xy, margin_m=a.radius)), (name, a.object_id)
            assert np.min(np.hypot(*(xy - P[:, :2]).T)) > a.radius + 0.3, (name, a.object_id)
        for ob, other in ((o, p) for o in sim.scene.obstacles for p in sim.scene.obstacles if o is not p):
            assert np.hypot(ob.x - other.x, ob.y - other.y) > ob.radius + other.radius, name


def test_seeds_vary_the_world_within_sensible_ranges():
    cams = [SCENARIOS["p1"].build(s).camera for s in range(6)]
    f = np.array([c.f for c in cams])
    assert np.all(np.abs(f / 320.0 - 1.0) <= 0.1) and np.ptp(f) > 5.0
    assert all(abs(c.cx - 160.0) <= 3.0 and abs(c.cy - 120.0) <= 3.0 for c in cams)
    a, b = SCENARIOS["p1"].build(0), SCENARIOS["p1"].build(1)
    assert not np.array_equal(a.scene.floor.fine[:50, :50], b.scene.floor.fine[:50, :50])


def test_moving_flags_follow_the_story(built):
    for name, sim in built.items():
        rows = groundtruth_rows(sim, true_poses(sim))
        moving = {r["object_id"] for r in rows if r["moving"]}
        kinds = {r["object_id"]: r["kind"] for r in rows}
        if name == "static_drive":
            assert moving == set(), "nothing moves in static_drive"
        elif name in ("table2_pass_robot", "table2_paper_conditions"):
            assert moving == {"r1"} and kinds["r1"] == "robot"
        elif name == "two_people_crossing":
            assert moving == {"p1", "p2"}
        elif name == "random":  # every drawn mover moves at some time, nothing else does
            assert moving == {a.object_id for a in sim.scene.actors}
        else:
            assert moving == {"p1"} and kinds["p1"] == "person", name
        assert {r["kind"] for r in rows} <= {"person", "robot", "box", "other"}


def test_robot_speeds_and_the_3pct_odometry(built):
    for name, sim in built.items():
        P = true_poses(sim)
        v = np.hypot(*np.diff(P[:, :2], axis=0).T) * sim.fps
        if name == "p5":
            assert v.max() < 1e-9 and 0.3 < np.abs(np.diff(np.unwrap(P[:, 2]))).max() * sim.fps <= 0.6 + 1e-9
        elif name == "random":
            assert v.max() <= 0.5 + 1e-9 and np.abs(np.diff(np.unwrap(P[:, 2]))).max() * sim.fps <= 1.0 + 1e-9
        else:
            assert 0.3 - 1e-9 <= v.max() <= 0.5 + 1e-9, name
    sim = built["odometry_scale_3pct"]
    P = true_poses(sim)
    odo = simulate_odometry(P, sim.odometry, streams(sim.name, sim.seed)["odometry"])

    def forward(p):  # each step's forward component in its own start frame [m]
        d = np.diff(p[:, :2], axis=0)
        return np.cos(p[:-1, 2]) * d[:, 0] + np.sin(p[:-1, 2]) * d[:, 1]

    f_true = forward(P)
    sigma = np.sqrt(np.sum((sim.odometry.trans_frac * np.abs(f_true) + sim.odometry.trans_floor_m) ** 2))
    ratio = forward(odo).sum() / f_true.sum()
    assert abs(ratio - 1.03) < 4 * sigma / f_true.sum()


def _files(root: Path) -> dict[str, bytes]:
    return {str(p.relative_to(root)): p.read_bytes() for p in sorted(root.rglob("*")) if p.is_file()}


def test_same_name_and_seed_give_byte_identical_files(tmp_path):
    a = SCENARIOS["table2_pass_robot"](4, tmp_path / "a", duration_s=0.1)
    b = SCENARIOS["table2_pass_robot"](4, tmp_path / "b", duration_s=0.1)
    fa, fb = _files(a), _files(b)
    assert len([k for k in fa if k.startswith("frames")]) == 3
    assert fa == fb
    c = SCENARIOS["table2_pass_robot"](5, tmp_path / "c", duration_s=0.1)
    assert _files(c)["frames/000000.png"] != fa["frames/000000.png"]


def test_a_written_sequence_reads_back(tmp_path):
    sim = replace(SCENARIOS["p4"].build(2), n_frames=4)
    seq = read_sequence(write_simulation(sim, tmp_path / "p4"))
    assert len(seq) == 4 and (seq.width, seq.height) == (320, 240)
    assert seq.camera == sim.camera and seq.free_space == FREE_SPACE
    n_obj = len(sim.scene.obstacles) + len(sim.scene.actors)
    assert len(seq.groundtruth.frame) == 4 * n_obj
    np.testing.assert_allclose(seq.odometry.pose[0], 0.0)
    img = seq.image(3)
    assert img.dtype == np.uint8 and img.shape == (240, 320, 3)
    with pytest.raises(InputError, match="duration_s"):
        SCENARIOS["p4"](2, tmp_path / "x", duration_s=0.0)


def test_interaction_scenarios_merge_into_the_lookup(monkeypatch):
    def fake(seed: int, output: Path) -> Path:
        return Path(output)

    mod = types.ModuleType("probdet.sim.interaction_generator")
    mod.INTERACTION_SCENARIOS = {"zz_fake_interaction": fake}
    monkeypatch.setitem(sys.modules, "probdet.sim.interaction_generator", mod)
    names = all_scenarios()
    assert names["zz_fake_interaction"] is fake and REQUIRED <= set(names)
    mod.INTERACTION_SCENARIOS = {"p1": fake}
    with pytest.raises(RuntimeError, match="p1"):
        all_scenarios()
