"""The randomised scene: its draw per seed, the factor ranges, scenario.yaml, a short rendered sequence."""

from __future__ import annotations

import numpy as np
import pytest

from probdet.errors import InputError
from probdet.io.camera_file import check_annulus_in_image
from probdet.io.yamlio import dump_yaml, load_yaml
from probdet.odometry import OdometryNoise
from probdet.sim.random_build import random_camera_from
from probdet.sim.random_draw import draw_factors, grey, mover_route, occlusions
from probdet.sim.random_ranges import parse_random_ranges
from probdet.sim.wheel_odometry import WheelErrors, simulate_wheel_odometry

SEEDS = range(60)


@pytest.fixture(scope="module")
def draws():
    return [draw_factors(s) for s in SEEDS]


def test_the_same_seed_gives_the_same_draw_and_seeds_differ(draws):
    assert draw_factors(7) == draws[7]
    assert dump_yaml(draw_factors(7)) == dump_yaml(draws[7])
    assert len({dump_yaml(d) for d in draws}) == len(draws)


def test_default_ranges_hold_and_every_camera_passes_the_input_checks(draws):
    pats = set()
    for d in draws:
        c = d["camera"]
        s = c["width"] / 320
        assert 200 * s <= c["focal_px"] <= 340 * s and 0.9 <= c["focus_height_m"] <= 1.3
        assert np.hypot(c["cx"] - c["width"] / 2, c["cy"] - c["height"] / 2) <= 3 * s + 0.01
        cam = random_camera_from(c)
        assert cam.floor_r_max_px <= cam.r_max_px and cam.floor_r_max_px < cam.horizon_px  # the floor: inside it
        assert (cam.r_max_px > cam.horizon_px) == bool(d["bins"]["wide_mirror"])  # a wide rim: beyond it
        check_annulus_in_image(cam, c["width"], c["height"])
        assert 0 < cam.r_min_px < cam.r_max_px
        assert len(d["statics"]) <= 15 and sum(m["kind"] == "person" for m in d["movers"]) <= 3
        for m in d["movers"]:
            lo, hi = (0.3, 0.8) if m["kind"] == "robot" else ((2.0, 3.5) if m["running"] else (0.5, 1.5))
            assert lo <= m["speed_m_s"] <= hi
        assert d["ego"]["turn_rate_rad_s"] <= 1.0 + 1e-9
        o = d["odometry"]
        assert abs(o["wheel_radius_error"]) <= 0.03 and abs(o["wheel_base_error"]) <= 0.025
        assert abs(o["left_right_difference"]) <= 0.007
        assert o["slip"] is None or 0.05 <= o["slip"]["extra"] <= 0.10
        ramp = d["light"]["gain_ramp"]
        assert ramp is None or 0.7 <= ramp["factor"] <= 1.3
        pats.add(d["ego"]["pattern"])
    assert pats == {"straight", "arc", "turn_in_place", "stop_and_go", "reverse"}
    # some annuli come within 3 % of the horizon, some walls and objects within 15-30 grey levels of the floor
    assert any(d["camera"]["horizon_fraction"] > 0.97 for d in draws)
    assert any(d["room"]["floor_like_walls"] for d in draws)
    assert any(s["floor_coloured"] for d in draws for s in d["statics"])
    assert any(d["bins"]["occlusions"] > 0 for d in draws)


def test_narrowed_ranges_are_honoured():
    over = parse_random_ranges(
        {
            "camera": {"focal_px": [250, 260], "mirrors": ["steep"], "p_vga": 0.0},
            "statics": {"count": [2, 4]},
            "movers": {"people": [2, 2], "p_run": 1.0, "p_other_robot": 0.0},
            "ego": {"patterns": ["turn_in_place"], "turn_rate_rad_s": [0.4, 0.5]},
            "odometry": {"wheel_radius_error": [0.01, 0.02], "p_slip": 0.0},
        }
    )
    for s in range(40):
        d = draw_factors(s, over)
        assert 250 <= d["camera"]["focal_px"] <= 260 and d["camera"]["mirror"] == "steep"
        assert d["camera"]["width"] == 320
        assert len(d["statics"]) <= 4
        people = [m for m in d["movers"] if m["kind"] == "person"]
        assert all(m["running"] and 2.0 <= m["speed_m_s"] <= 3.5 for m in people) and len(people) <= 2
        assert d["ego"]["pattern"] == "turn_in_place" and 0.4 <= d["ego"]["turn_rate_rad_s"] <= 0.5
        assert 0.01 <= d["odometry"]["wheel_radius_error"] <= 0.02 and d["odometry"]["slip"] is None


def test_scenario_yaml_round_trips(tmp_path, draws):
    for d in draws[:10]:
        path = tmp_path / "scenario.yaml"
        path.write_text(dump_yaml(d), encoding="utf-8")
        assert load_yaml(path) == d


@pytest.mark.parametrize(
    ("block", "where", "reason"),
    [
        ({"cam": {}}, "sim.random.cam", "unknown key; valid keys are camera, room"),
        ({"camera": {"focal": [1, 2]}}, "sim.random.camera.focal", "unknown key; valid keys are focal_px"),
        ({"camera": {"focal_px": [300, 250]}}, "sim.random.camera.focal_px", "low <= high"),
        ({"camera": {"focal_px": [100, 250]}}, "sim.random.camera.focal_px", "must lie within [150, 420]"),
        ({"camera": {"focal_px": 250}}, "sim.random.camera.focal_px", "must be a range"),
        ({"camera": {"p_vga": 2}}, "sim.random.camera.p_vga", "probability"),
        ({"ego": {"patterns": ["moonwalk"]}}, "sim.random.ego.patterns", "'moonwalk' is not one of"),
        ({"statics": {"count": [0, 2.5]}}, "sim.random.statics.count", "whole number"),
    ],
)
def test_bad_ranges_are_refused_naming_the_key(block, where, reason):
    with pytest.raises(InputError) as info:
        parse_random_ranges(block)
    assert f"key '{where}'" in str(info.value) and reason in str(info.value), str(info.value)


def test_occlusions_count_objects_behind_nearer_ones():
    near = {"x": 1.0, "y": 0.0, "radius_m": 0.2}
    far = {"x": 3.0, "y": 0.1, "radius_m": 0.3}
    aside = {"x": 0.0, "y": 2.0, "radius_m": 0.2}
    assert occlusions([near, far, aside]) == 1
    assert occlusions([near, aside]) == 0


def test_movers_keep_clear_of_the_robot_and_of_the_free_space(draws):
    from probdet.sim.random_draw import route_segments

    for d in draws[:30]:
        t = np.arange(180) / 30.0
        poses = route_segments(d["ego"]["segments"]).poses(t)
        for m in d["movers"]:
            xy = mover_route(m).state(t).xy
            assert np.min(np.hypot(*(xy - poses[:, :2]).T)) > 0.55
            assert m["speed_m_s"] > 0


def test_wheel_errors_scale_distance_and_rotation_as_the_kinematics_say():
    quiet = OdometryNoise(trans_frac=0.0, trans_floor_m=0.0, rot_frac=0.0, rot_per_m=0.0, rot_floor_rad=0.0)
    t = np.arange(31) / 30.0
    rng = np.random.default_rng(0)
    spin = np.column_stack([np.zeros(31), np.zeros(31), 0.5 * t])  # 0.5 rad/s in place
    odo = simulate_wheel_odometry(spin, t, WheelErrors(wheel_base_error=0.025), quiet, rng)
    assert odo[-1, 2] == pytest.approx(0.5 / 1.025, rel=1e-9)
    line = np.column_stack([0.4 * t, np.zeros(31), np.zeros(31)])  # 0.4 m straight
    odo = simulate_wheel_odometry(line, t, WheelErrors(left_right_difference=0.007, wheel_base_m=0.4), quiet, rng)
    assert odo[-1, 2] == pytest.approx(-0.007 * 0.4 / 0.4, rel=1e-6)  # the right wheel reports less: turns right
    slip = WheelErrors(slip_start_s=0.0, slip_duration_s=0.5, slip_extra=0.1)
    odo = simulate_wheel_odometry(line, t, slip, quiet, rng)
    assert odo[-1, 0] == pytest.approx(0.4 + 0.1 * 0.2, rel=1e-6)  # half the drive 10 % long


def test_floor_like_colours_are_within_their_grey_distance(draws):
    for d in draws:
        fg = grey(d["room"]["floor_bgr"])
        for s in d["statics"]:
            if s["floor_coloured"]:
                assert 15 - 3.5 <= abs(grey(s["colour_bgr"]) - fg) <= 30 + 3.5
