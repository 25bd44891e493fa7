"""Experiment configs: every kind of bad input is refused with file, key path and reason; cells expand
as the sweep semantics say; every shipped config loads."""

from __future__ import annotations

import copy
import re
from pathlib import Path

import pytest

from probdet.errors import InputError
from probdet.experiments.cells import data_specs, expand_cells, variants
from probdet.experiments.config import load_experiment
from probdet.experiments.simdata import apply_sim_change, parse_sim_change

from .conftest import ROOT, write_config

BASE = {"name": "t", "scenarios": ["p2"], "methods": ["paper", "probabilistic"], "seeds": [0, 1], "duration_s": 1.0}


def _with(path: str, value, base: dict = BASE) -> dict:
    """``base`` with the dotted ``path`` (list indices as numbers) set to ``value``; ``...`` deletes."""
    doc = copy.deepcopy(base)
    keys = [int(k) if k.isdigit() else k for k in path.split(".")]
    node = doc
    for k in keys[:-1]:
        node = node[k]
    if value is ...:
        del node[keys[-1]]
    else:
        node[keys[-1]] = value
    return doc


CASES = [
    # unknown keys
    ("unknown top-level key", _with("seed", [0]), "key 'seed'", "unknown key; valid keys are format, name"),
    (
        "unknown scenario key",
        _with("scenarios", [{"scenario": "p2", "duration": 2}]),
        "key 'scenarios[0].duration'",
        "unknown key",
    ),
    (
        "unknown sim key",
        _with("scenarios", [{"scenario": "p2", "sim": {"pixel_noise": 3}}]),
        "key 'scenarios[0].sim.pixel_noise'",
        "valid keys are pixel_noise_sigma",
    ),
    (
        "unknown method parameter",
        _with("methods", [{"method": "paper", "params": {"epsilon": 0.2}}]),
        "key 'methods[0].params'",
        "unknown parameter 'epsilon'; valid: chained, dsigma",
    ),
    (
        "unknown nested method parameter",
        _with("methods", [{"method": "probabilistic", "params": {"odometry": {"trans": 0.1}}}]),
        "key 'methods[0].params'",
        "unknown parameter 'odometry.trans'",
    ),
    (
        "unknown scenario name",
        _with("scenarios", ["p9"]),
        "key 'scenarios[0].scenario'",
        "unknown scenario 'p9'; valid:",
    ),
    (
        "unknown method name",
        _with("methods", ["ours"]),
        "key 'methods[0].method'",
        "unknown detection method 'ours'; valid: paper, previous, probabilistic, simple",
    ),
    ("unknown metric", _with("metrics", ["F1"]), "key 'metrics[0]'", "unknown detection metric 'F1'"),
    (
        "unknown sweep target",
        _with("sweep", {"parameter": "prob.confidence", "values": [0.9]}),
        "key 'sweep.parameter'",
        "'prob' is neither a method label (paper, probabilistic) nor 'sim'",
    ),
    # wrong types
    ("seed not an integer", _with("seeds", [0, "1"]), "key 'seeds[1]'", "must be a non-negative integer, got '1'"),
    ("seeds not a list", _with("seeds", 3), "key 'seeds'", "must be a non-empty list"),
    ("duration not a number", _with("duration_s", "long"), "key 'duration_s'", "must be a number, got 'long'"),
    ("methods not a list", _with("methods", {"paper": {}}), "key 'methods'", "must be a non-empty list"),
    (
        "parameter of the wrong type",
        _with("methods", [{"method": "paper", "params": {"dynamic": "yes"}}]),
        "key 'methods[0].params'",
        "parameter 'dynamic' must be true or false",
    ),
    (
        "sweep value of the wrong type",
        _with("sweep", {"parameter": "paper.epsilon_m", "values": [0.1, [0.2]]}),
        "key 'sweep.values[1]'",
        "must be a number, true/false or a string",
    ),
    # impossible values
    ("negative seed", _with("seeds", [-1]), "key 'seeds[0]'", "must be a non-negative integer, got -1"),
    ("repeated seed", _with("seeds", [0, 0]), "key 'seeds'", "repeats a seed"),
    ("zero duration", _with("duration_s", 0), "key 'duration_s'", "must be > 0 s"),
    ("match window too wide", _with("scoring", {"match_deg": 400}), "key 'scoring.match_deg'", "must be in (0, 180]"),
    (
        "impossible method value",
        _with("methods", [{"method": "probabilistic", "params": {"confidence": 1.5}}]),
        "key 'methods[0].params'",
        "confidence=1.5 must be in [0.5, 1)",
    ),
    (
        "impossible sweep value",
        _with("sweep", {"parameter": "probabilistic.confidence", "values": [0.9, 1.5]}),
        "key 'sweep.values[1]'",
        "probabilistic.confidence = 1.5: confidence=1.5 must be in [0.5, 1)",
    ),
    (
        "impossible sim value",
        _with("scenarios", [{"scenario": "p2", "sim": {"pixel_noise_sigma": -2}}]),
        "key 'scenarios[0].sim.pixel_noise_sigma'",
        "must be >= 0",
    ),
    (
        "impossible illumination",
        _with("scenarios", [{"scenario": "p2", "sim": {"illumination": {"factor": 0}}}]),
        "key 'scenarios[0].sim.illumination.factor'",
        "must be > 0",
    ),
    (
        "unknown camera",
        _with("scenarios", [{"scenario": "p2", "sim": {"camera": "fisheye"}}]),
        "key 'scenarios[0].sim.camera'",
        "must name a camera model in models/cameras (default, ",
    ),
    (
        "unknown camera in a sweep",
        _with("sweep", {"parameter": "sim.camera", "values": ["default", "fisheye"]}),
        "key 'sweep.values[1]'",
        "sim.camera = 'fisheye': must name a camera model",
    ),
    (
        "label used twice",
        _with("methods", ["paper", {"method": "paper"}]),
        "key 'methods[1].label'",
        "method label 'paper' is used twice",
    ),
    (
        "task and scenario disagree",
        _with("scenarios", ["interaction_default"]),
        "key 'scenarios[0]'",
        "'interaction_default' is an interaction scenario but the task is detection",
    ),
    (
        "unsupported format version",
        _with("format", "probdet-experiment/2"),
        "key 'format'",
        "unsupported version 'probdet-experiment/2'",
    ),
    ("missing required key", _with("methods", ...), "key 'methods'", "missing (required)"),
    (
        "overlay seed not run",
        _with("report", {"overlay": {"seed": 7}}),
        "key 'report.overlay.seed'",
        "7 is not one of the seeds [0, 1]",
    ),
]


@pytest.mark.parametrize(("doc", "where", "reason"), [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_configs_are_refused_with_file_key_and_reason(tmp_path, doc, where, reason):
    path = write_config(tmp_path, doc, name="bad.yaml")
    with pytest.raises(InputError) as info:
        load_experiment(path)
    msg = str(info.value)
    assert msg.startswith(f"{path}: {where}: "), msg
    assert reason in msg, msg
    assert "\n" not in msg


def test_a_directory_that_is_no_sequence_is_refused(tmp_path):
    (tmp_path / "empty").mkdir()
    path = write_config(tmp_path, _with("scenarios", [{"path": "empty"}]))
    with pytest.raises(InputError, match=r"key 'scenarios\[0\].path': .*empty is not a sequence directory"):
        load_experiment(path)


def test_the_cli_exits_2_with_one_line(tmp_path, capsys):
    from probdet.cli import main

    path = write_config(tmp_path, _with("seeds", [0, "x"]), name="typo.yaml")
    assert main(["run", str(path), "--results", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err.strip()
    assert err == f"probdet run: error: {path}: key 'seeds[1]': must be a non-negative integer, got 'x'"
    assert not (tmp_path / "r").exists()


def test_grid_sweeps_each_method_along_its_own_axes(tmp_path):
    doc = {
        **BASE,
        "methods": ["paper", "probabilistic", "simple"],
        "scenarios": ["p2", "p1"],
        "sweep": {"grid": {"probabilistic.confidence": [0.9, 0.99, 0.999], "paper.epsilon_m": [0.05, 0.2]}},
    }
    exp = load_experiment(write_config(tmp_path, doc))
    vs = variants(exp)
    assert [v.column for v in vs] == [
        "paper epsilon_m=0.05",
        "paper epsilon_m=0.2",
        "probabilistic confidence=0.9",
        "probabilistic confidence=0.99",
        "probabilistic confidence=0.999",
        "simple",
    ]
    assert vs[3].params == {"confidence": 0.99}
    cells = expand_cells(exp)
    assert len(cells) == 2 * len(vs) * 2  # scenarios x variants x seeds: the sweeps do not multiply each other
    assert len({c.cell_id for c in cells}) == len(cells)
    assert len({c.digest for c in cells}) == len(cells)
    # all variants of one (scenario, seed) share one sequence
    assert len({c.data.key for c in cells}) == 2 * 2


def test_sim_sweeps_multiply_the_data_and_keep_the_scenarios_changes(tmp_path):
    doc = {
        **BASE,
        "scenarios": [{"scenario": "p2", "label": "p2_dim", "sim": {"illumination": {"factor": 0.6}}}],
        "sweep": {"parameter": "sim.pixel_noise_sigma", "values": [0, 4]},
    }
    exp = load_experiment(write_config(tmp_path, doc))
    specs = data_specs(exp)
    assert [(d.seed, d.sim.pixel_noise_sigma, d.sim.illumination.factor) for d in specs] == [
        (0, 0.0, 0.6),
        (1, 0.0, 0.6),
        (0, 4.0, 0.6),
        (1, 4.0, 0.6),
    ]
    assert len({d.key for d in specs}) == 4
    assert specs[2].row == "p2_dim · pixel_noise_sigma=4"
    assert len(expand_cells(exp)) == 4 * 2


def test_sim_changes_reach_the_simulation():
    from probdet.sim.scenarios import SCENARIOS

    sim = SCENARIOS["p2"].build(3)
    change = parse_sim_change(
        {
            "pixel_noise_sigma": 7,
            "odometry_noise_scale": 2.0,
            "odometry": {"scale_error": 0.05},
            "illumination": {"factor": 0.5, "t_start_s": 1.0},
        }
    )
    new = apply_sim_change(sim, change, duration_s=2.0)
    assert new.n_frames == 60 and new.sensor.noise_sigma == 7.0
    assert new.odometry.scale_error == 0.05
    assert new.odometry.trans_frac == pytest.approx(2 * sim.odometry.trans_frac, rel=1e-12)
    assert new.odometry.heading_drift_rad_per_m == sim.odometry.heading_drift_rad_per_m  # bias left alone
    assert new.sensor.change.factor(0.9).tolist() == [1.0, 1.0, 1.0]
    assert new.sensor.change.factor(1.6).tolist() == [0.5, 0.5, 0.5]
    assert apply_sim_change(sim, parse_sim_change({})) is not sim  # a copy, unchanged
    assert apply_sim_change(sim, parse_sim_change({})).odometry == sim.odometry


def test_a_camera_change_keeps_the_scenes_and_the_per_seed_jitter():
    from probdet.io.models import load_camera_model
    from probdet.sim.scenarios import SCENARIOS

    sim = SCENARIOS["p1"].build(4)
    default, vga = load_camera_model("default"), load_camera_model("vga")
    same = apply_sim_change(sim, parse_sim_change({"camera": "default"}))
    assert same.camera == sim.camera  # naming the default camera changes nothing
    new = apply_sim_change(sim, parse_sim_change({"camera": "vga"}))
    cam = new.camera
    assert (cam.width, cam.height, cam.r_max_px) == (640, 480, 230.0)
    # the scenario's offsets of the mirror centre and its focal-length ratio, on the other camera
    assert cam.cx - vga.cx == pytest.approx(sim.camera.cx - default.cx, abs=0.011)
    assert cam.cy - vga.cy == pytest.approx(sim.camera.cy - default.cy, abs=0.011)
    assert cam.f / vga.f == pytest.approx(sim.camera.f / default.f, abs=1e-4)
    assert new.scene == sim.scene and new.robot == sim.robot and new.odometry == sim.odometry
    assert parse_sim_change({"camera": "vga"}).to_mapping() == {"camera": "vga"}


def test_the_noise_scale_covers_every_random_odometry_term():
    import dataclasses

    from probdet.experiments.simdata import ODOMETRY_SIGMA_FIELDS
    from probdet.odometry import OdometryNoise

    names = {f.name for f in dataclasses.fields(OdometryNoise)}
    assert set(ODOMETRY_SIGMA_FIELDS) == names - {"scale_error", "heading_drift_rad_per_m"}


@pytest.mark.parametrize(
    "path",
    sorted(
        p
        for p in (ROOT / "experiments").glob("*.yaml")
        if "format: probdet-regression/" not in p.read_text(encoding="utf-8")
    ),
    ids=lambda p: p.name,
)
def test_every_shipped_config_loads(path):  # the regression suite has its own test (test_regression_baseline.py)
    exp = load_experiment(path)
    assert exp.name == path.stem
    assert expand_cells(exp)
    assert re.fullmatch(r"[0-9a-f]{64}", exp.digest())


def test_the_headline_is_the_baseline_against_the_probabilistic_method():
    exp = load_experiment(ROOT / "experiments" / "headline.yaml")
    assert {m.method for m in exp.methods} == {"paper", "simple", "previous", "probabilistic"}
    assert {s.name for s in exp.scenarios} == {"table2_pass_robot", "p1", "p2", "p3", "p4", "p5"}
    assert 3 <= len(exp.seeds) <= 6


def test_relative_paths_are_read_from_the_config_folder(tmp_path):
    from probdet.sim.scenarios import SCENARIOS

    SCENARIOS["p2"](0, tmp_path / "data" / "seq", duration_s=0.2)
    path = write_config(tmp_path / "cfg", _with("scenarios", [{"path": "../data/seq", "label": "real"}]))
    exp = load_experiment(path)
    assert Path(exp.scenarios[0].path) == (tmp_path / "data" / "seq").resolve()
    assert [c.data.seed for c in expand_cells(exp)] == [None, None]  # a directory runs once per method


def test_a_contrast_change_rebuilds_floor_like_bases_and_is_refused_elsewhere(tmp_path):
    from probdet.sim.scenarios import SCENARIOS, paper_conditions

    sim = SCENARIOS["table2_paper_conditions"].build(2)
    new = apply_sim_change(sim, parse_sim_change({"contrast": 33, "pixel_noise_sigma": 1.0}), duration_s=1.0)
    ref = paper_conditions(2, contrast=33.0)
    assert [o.primitives[0] for o in new.scene.obstacles] == [o.primitives[0] for o in ref.scene.obstacles]
    assert new.n_frames == 30 and new.sensor.noise_sigma == 1.0
    assert parse_sim_change({"contrast": 33}).to_mapping() == {"contrast": 33.0}
    with pytest.raises(InputError, match="no floor-like bases"):
        apply_sim_change(SCENARIOS["p1"].build(0), parse_sim_change({"contrast": 10}))
    with pytest.raises(InputError, match="grey levels"):
        parse_sim_change({"contrast": -1})
    doc = {**BASE, "scenarios": ["p1"], "sweep": {"parameter": "sim.contrast", "values": [10, 20]}}
    with pytest.raises(InputError, match="no floor-like bases"):
        load_experiment(write_config(tmp_path, doc))


def test_a_new_default_of_a_method_changes_its_cells_digests(tmp_path, monkeypatch):
    """A cell's digest holds the method's parameters as resolved, not the config's overrides alone: a
    stored result computed under other defaults is not reused for the same config."""
    import probdet.experiments.cells as cells_mod
    from probdet.experiments.methods import resolved_params

    exp = load_experiment(write_config(tmp_path, {**BASE, "scenarios": ["p2"]}))
    before = {c.cell_id: c.digest for c in expand_cells(exp)}
    assert resolved_params("detection", "probabilistic", {})["lit_floor"] is True  # the defaults are in it

    def other_default(task, method, params):  # as if the detector's default confidence had changed
        out = resolved_params(task, method, params)
        return {**out, "confidence": 0.5} if method == "probabilistic" else out

    monkeypatch.setattr(cells_mod, "resolved_params", other_default)
    after = {c.cell_id: c.digest for c in expand_cells(exp)}
    changed = {cid for cid in before if before[cid] != after[cid]}
    assert changed and all("--probabilistic--" in cid for cid in changed)
    assert all(before[cid] == after[cid] for cid in before if "--probabilistic--" not in cid)
