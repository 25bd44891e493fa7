"""Inputs that used to slip through: YAML anchor bombs, impossible odometry, an annulus off the image."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from probdet.camera import HyperbolicMirror
from probdet.cli import main
from probdet.errors import InputError
from probdet.floor import FreeSpace
from probdet.io.camera_file import check_annulus_in_image, load_camera
from probdet.io.models import load_odometry_limits, load_odometry_model, odometry_model_names
from probdet.io.sequence import read_sequence, write_sequence
from probdet.io.video import read_video_odometry
from probdet.io.yamlio import load_yaml
from probdet.odometry import OdometryLimits, implausible_motion

ROOT = Path(__file__).resolve().parents[2]
LIMITS = OdometryLimits()


def bomb_lines(levels: int = 25, width: int = 9) -> list[str]:
    """A billion-laughs document: each anchor a list of ``width`` aliases of the one before."""
    lines = ["a0: &a0 [" + ", ".join(["lol"] * width) + "]"]
    lines += [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * width) + "]" for i in range(1, levels)]
    return lines


# ---------------------------------------------------------------- YAML limits
@pytest.fixture(scope="module")
def sequence_dir(tmp_path_factory):
    base = tmp_path_factory.mktemp("limits")
    cam = load_camera(ROOT / "models" / "cameras" / "default.yaml")
    rng = np.random.default_rng(5)
    images = [rng.integers(0, 255, (240, 320, 3), dtype=np.uint8) for _ in range(5)]
    pose = np.column_stack([0.01 * np.arange(5), np.zeros(5), 0.005 * np.arange(5)])
    return write_sequence(
        base / "seq",
        name="ok",
        fps=30,
        camera=cam,
        free_space=FreeSpace((-0.5, 0.5), (-1, 1)),
        images=images,
        t=np.arange(5) / 30.0,
        pose=pose,
    )


def test_an_anchor_bomb_in_the_name_of_a_sequence_is_refused_at_once(sequence_dir, tmp_path, capsys):
    import shutil

    root = tmp_path / "seq"
    shutil.copytree(sequence_dir, root)
    meta = root / "sequence.yaml"
    text = meta.read_text().replace("name: ok\n", "")
    meta.write_text(text + "\n".join(bomb_lines()).replace("a0:", "x0:", 1) + "\n")
    # the bomb as the value of the free-text field itself
    body = [ln for ln in meta.read_text().splitlines() if not ln.startswith(("x0", "a"))]
    meta.write_text("\n".join(body + ["junk:"] + ["  " + ln for ln in bomb_lines()] + ["name: *a24"]) + "\n")
    with pytest.raises(InputError, match="expands to more than") as err:
        read_sequence(root)
    assert err.value.source == str(meta) and err.value.where.startswith("line ")
    assert main(["detect", str(root), "--output", str(tmp_path / "d.csv")]) == 2
    out = capsys.readouterr()
    assert out.err.count("\n") == 1 and str(meta) in out.err and "expands" in out.err
    assert not (tmp_path / "d.csv").exists()


def test_an_anchor_bomb_in_the_description_of_an_experiment_is_refused(tmp_path, capsys):
    cfg = tmp_path / "exp.yaml"
    cfg.write_text(
        "format: probdet-experiment/1\nname: bomb\nscenarios: [p1]\nmethods: [paper]\nseeds: [0]\n"
        "defs:\n" + "".join(f"  {ln}\n" for ln in bomb_lines()) + "description: *a24\n"
    )
    assert main(["run", str(cfg), "--results", str(tmp_path / "results")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(cfg) in err and "alias" in err
    assert not (tmp_path / "results").exists()


@pytest.mark.parametrize("value", ["9" * 5000, "2001-13-45", "!!timestamp 2001-02-30", "!!float x1"])
def test_a_scalar_that_python_cannot_build_is_refused_naming_the_file(tmp_path, value):
    p = tmp_path / "s.yaml"
    p.write_text(f"format: probdet-sequence/1\nname: {value}\n")
    with pytest.raises(InputError) as err:
        load_yaml(p)
    assert err.value.source == str(p)


def test_yaml_limits_size_recursion_depth_and_legitimate_aliases(tmp_path):
    p = tmp_path / "a.yaml"
    p.write_text("x: 1\n" + "y: '" + "z" * 2000 + "'\n")
    with pytest.raises(InputError, match="larger than 1000 bytes"):
        load_yaml(p, max_bytes=1000)
    assert len(load_yaml(p)["y"]) == 2000
    p.write_text("a: &a [1, *a]\n")
    with pytest.raises(InputError, match="recursive"):
        load_yaml(p)
    p.write_text("a: " + "[" * 200 + "]" * 200 + "\n")
    with pytest.raises(InputError, match="nested more than"):
        load_yaml(p)
    p.write_text("base: &b {x: 1, y: 2}\nother: *b\nmerged: {<<: *b, z: 3}\n")
    assert load_yaml(p) == {"base": {"x": 1, "y": 2}, "other": {"x": 1, "y": 2}, "merged": {"x": 1, "y": 2, "z": 3}}
    p.write_bytes(b"a: \xff\xfe\n")
    with pytest.raises(InputError, match="not UTF-8"):
        load_yaml(p)
    p.write_text("a: \x1f\n")
    with pytest.raises(InputError, match="not valid YAML"):
        load_yaml(p)


# ---------------------------------------------------------------- odometry plausibility
def _drive(n: int = 120, fps: float = 30.0, v: float = 0.5, w: float = 0.3) -> tuple[np.ndarray, np.ndarray]:
    t = np.arange(n) / fps
    th = w * t
    x = np.cumsum(np.r_[0.0, v / fps * np.cos(th[:-1])])
    y = np.cumsum(np.r_[0.0, v / fps * np.sin(th[:-1])])
    return t, np.column_stack([x, y, th])


def test_a_plausible_drive_and_every_shipped_model_has_limits():
    t, pose = _drive()
    assert implausible_motion(t, pose, LIMITS) is None
    for name in odometry_model_names():
        assert load_odometry_limits(name) == OdometryLimits(speed_m_s=3.0, yaw_rate_rad_s=6.0, accel_m_s2=10.0)
        load_odometry_model(name)  # the limits entry does not disturb the noise model


def test_theta_in_degrees_is_named_as_the_probable_cause():
    t, pose = _drive(w=1.5)
    deg = pose.copy()
    deg[:, 2] = np.rad2deg(pose[:, 2])  # 1.5 rad/s = 2.9 degrees per frame, read as radians: 86 rad/s
    v = implausible_motion(t, deg, LIMITS)
    assert v is not None and v.quantity == "yaw rate" and v.index == 1
    assert v.value == pytest.approx(np.rad2deg(1.5), rel=1e-6) and "theta looks like degrees" in v.problem
    # theta that jumps by a radian once (not a units problem) is named as a jump
    jump = pose.copy()
    jump[60:, 2] += 1.0
    v = implausible_motion(t, jump, LIMITS)
    assert v.index == 60 and "theta jumps" in v.problem


def test_millimetres_and_a_pose_jump_are_named():
    t, pose = _drive()
    mm = pose * [1000.0, 1000.0, 1.0]
    v = implausible_motion(t, mm, LIMITS)
    assert v.quantity == "speed" and v.index == 1 and "millimetres" in v.problem
    cm = pose * [100.0, 100.0, 1.0]
    assert "centimetres" in implausible_motion(t, cm, LIMITS).problem
    jump = pose.copy()
    jump[70:, 0] += 0.5  # 0.5 m in one frame: 15 m/s
    v = implausible_motion(t, jump, LIMITS)
    assert v.index == 70 and "jumps" in v.problem and v.value > 14.0


def test_acceleration_beyond_the_limit_is_refused_and_noise_is_not():
    rng = np.random.default_rng(11)
    t, pose = _drive(n=300, v=0.0, w=0.0)
    # 2.5 m/s reached from rest within one 30 fps frame: speed is plausible, acceleration is 75 m/s^2
    pose[150:, 0] = 2.5 * (t[150:] - t[149])
    v = implausible_motion(t, pose, LIMITS)
    assert v is not None and v.quantity == "acceleration" and abs(v.index - 150) <= 7
    # wheel noise at 100 Hz (1 mm per step) is no acceleration
    t2 = np.arange(1000) / 100.0
    noisy = np.column_stack([0.5 * t2 + np.cumsum(rng.normal(0, 1e-3, 1000)), np.zeros(1000), np.zeros(1000)])
    assert implausible_motion(t2, noisy, LIMITS) is None


def test_every_simulated_scenario_passes_the_checks():
    from probdet.sim.motion import simulate_odometry
    from probdet.sim.scenarios import SCENARIOS
    from probdet.sim.simulation import streams, true_poses

    limits = load_odometry_limits()
    for name, scenario in SCENARIOS.items():
        for seed in (0, 1, 2):
            sim = scenario.build(seed)
            odo = simulate_odometry(true_poses(sim), sim.odometry, streams(sim.name, sim.seed)["odometry"])
            assert implausible_motion(sim.times(), odo, limits) is None, (name, seed)


def test_the_sequence_and_video_readers_name_file_and_row(sequence_dir, tmp_path, capsys):
    import shutil

    root = tmp_path / "seq"
    shutil.copytree(sequence_dir, root)
    odo = root / "odometry.csv"
    rows = odo.read_text().splitlines()
    rows[1:] = [f"{i},{i / 30:.6f},{0.01 * i},0,{3.0 * i}" for i in range(5)]  # 3 degrees a frame
    odo.write_text("\n".join(rows) + "\n")
    assert main(["detect", str(root), "--output", str(tmp_path / "d.csv")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{odo}: row 3: yaw rate" in err and "theta looks like degrees" in err
    video_odo = tmp_path / "odo.csv"
    video_odo.write_text("t,x,y,theta\n0,0,0,0\n0.1,0,0,0\n0.2,5,0,0\n0.3,5,0,0\n")
    with pytest.raises(InputError, match=r"row 4: speed 50 m/s") as e:
        read_video_odometry(video_odo)
    assert e.value.source == str(video_odo)


# ---------------------------------------------------------------- camera annulus
def _camera_yaml(tmp_path: Path, **changes) -> Path:
    text = (ROOT / "models" / "cameras" / "default.yaml").read_text()
    for k, v in changes.items():
        text = "\n".join(f"{k}: {v}" if ln.startswith(f"{k}:") else ln for ln in text.splitlines()) + "\n"
    p = tmp_path / "cam.yaml"
    p.write_text(text)
    return p


def test_r_max_500_on_a_320x240_image_is_refused_in_one_line(sequence_dir, tmp_path, capsys):
    import shutil

    with pytest.raises(InputError, match=r"field 'r_max_px': the usable annulus leaves the 320x240 image") as e:
        load_camera(_camera_yaml(tmp_path, r_max_px=500))
    assert e.value.source == str(tmp_path / "cam.yaml")
    # inline in a sequence: the same line, naming sequence.yaml
    root = tmp_path / "seq"
    shutil.copytree(sequence_dir, root)
    meta = root / "sequence.yaml"
    meta.write_text(meta.read_text().replace("r_max_px: 115.0", "r_max_px: 500"))
    assert main(["detect", str(root), "--output", str(tmp_path / "d.csv")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(meta) in err and "r_max_px" in err


def test_the_annulus_must_lie_inside_the_image():
    cam = load_camera(ROOT / "models" / "cameras" / "default.yaml")
    bare = HyperbolicMirror(b=cam.b, c=cam.c, f=cam.f, Z=cam.Z, cx=160.0, cy=120.0, r_min_px=20.0, r_max_px=130.0)
    # inside the horizon (147 px) but 10 px past the top and bottom edges of a 320x240 frame
    with pytest.raises(InputError, match=r"leaves the 320x240 image.*119 px from the nearest edge"):
        check_annulus_in_image(bare, 320, 240, source="s.yaml")
    # pixel centres run 0 .. 239: an annulus to row 239 fits, one reaching row 239.5 does not
    check_annulus_in_image(bare.with_params(r_max_px=119.0), 320, 240)
    with pytest.raises(InputError, match="leaves the 320x240 image"):
        check_annulus_in_image(bare.with_params(r_max_px=119.5), 320, 240)
    check_annulus_in_image(bare.with_params(cy=140.0), 320, 280)  # a taller frame holds it
    with pytest.raises(InputError, match="leaves the 320x280 image"):
        check_annulus_in_image(bare, 320, 280)  # ... but not 10 px off centre


def test_the_horizon_is_where_rays_reach_elevation_zero():
    cam = load_camera(ROOT / "models" / "cameras" / "default.yaml")
    uc = cam.unified()
    horizon = uc.gamma / uc.xi
    assert cam.horizon_px == pytest.approx(horizon, rel=1e-12)
    # floor points approach the horizon radius as their range grows, and never reach it
    r = cam.radius_px(np.array([10.0, 100.0, 1e6]))
    assert np.all(r < horizon) and horizon - r[-1] < 1e-3
    # a point at the focus height (elevation 0) far away is imaged at the horizon radius
    uv = cam.project(np.array([[1e6, 0.0, cam.c]]))
    assert uv[0, 0] - cam.cx == pytest.approx(horizon, rel=1e-5)


def test_a_wide_mirror_rim_beyond_the_horizon_is_read_and_its_floor_ends_below_the_horizon(tmp_path):
    cam = load_camera(ROOT / "models" / "cameras" / "default.yaml")
    inside = cam.with_params(r_max_px=0.9 * cam.horizon_px, width=None, height=None)
    assert inside.floor_r_max_px == inside.r_max_px  # a rim inside the horizon: the floor is seen to it
    wide = load_camera(
        _camera_yaml(tmp_path, r_max_px=round(cam.horizon_px + 8.0, 1), width=640, height=480, cx=320.0, cy=240.0)
    )
    assert wide.r_max_px > wide.horizon_px > wide.floor_r_max_px
    # the floor's end: rays half a degree below the horizontal, floor points h / tan(0.5 deg) away
    assert wide.range_m(np.array(wide.floor_r_max_px)) == pytest.approx(wide.h / math.tan(math.radians(0.5)), rel=1e-9)
    assert wide.floor_ring_m()[1] == pytest.approx(wide.h / math.tan(math.radians(0.5)), rel=1e-9)


def test_a_wide_mirror_is_noted_and_a_camera_seeing_no_floor_is_refused():
    from probdet.io.camera_file import wide_mirror_note

    cam = load_camera(ROOT / "models" / "cameras" / "default.yaml")
    assert wide_mirror_note(cam) is None  # the rim inside the horizon
    wide = cam.with_params(width=640, height=480, cx=320.0, cy=240.0, r_max_px=round(cam.horizon_px + 8.0, 1))
    note = wide_mirror_note(wide)
    assert note is not None and "\n" not in note and f"{wide.floor_r_max_px:.1f} px" in note
    # an annulus that starts beyond the floor's end sees no floor: one line naming r_min_px
    with pytest.raises(InputError, match=r"r_min_px.*sees no floor"):
        wide.with_params(r_min_px=wide.floor_r_max_px + 0.2)
