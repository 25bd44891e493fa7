"""Interaction directories, partners.csv and sensor-model files: round trips and refusals."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose

from probdet.cli import main
from probdet.errors import InputError
from probdet.io.interaction import read_interaction, write_interaction
from probdet.io.interaction_meta import InteractionMeta
from probdet.io.interaction_truth import Labels, People
from probdet.io.partners_file import read_partners, write_partners
from probdet.io.sensor_file import load_sensor_model
from probdet.io.yamlio import dump_yaml
from probdet.partner.map_cells import Cells
from probdet.partner.model import Events, PartnerTrack, SensorModel
from probdet.partner.sensor_mapping import sensor_model_mapping

ROOT = Path(__file__).resolve().parents[2]
GOOD_EVENTS = """t,function,bearing_deg,range_m,stimulus
3.20,face,35.0,2.10,
3.40,sound,40.0,,
4.00,speech,,,
5.10,tactile,90.0,,comfortable
"""
YAML = "format: probdet-interaction/1\nname: hand\nduration_s: 6\nstep_s: 1.0\n"


def make_run(
    tmp_path: Path, events: str = GOOD_EVENTS, yaml: str = YAML, people: str | None = None, labels: str | None = None
) -> Path:
    run = tmp_path / "run"
    run.mkdir()
    (run / "interaction.yaml").write_text(yaml)
    (run / "events.csv").write_text(events)
    if people is not None:
        (run / "people.csv").write_text(people)
    if labels is not None:
        (run / "labels.csv").write_text(labels)
    return run


def test_reads_the_formats_example(tmp_path):
    run = read_interaction(make_run(tmp_path))
    ev = run.events
    assert ev.function.tolist() == [3, 2, 1, 0]  # face, sound, speech, tactile
    assert_allclose(np.rad2deg(ev.bearing_rad[[0, 1, 3]]), [35.0, 40.0, 90.0])
    assert math.isnan(ev.bearing_rad[2]) and math.isnan(ev.range_m[1])
    assert ev.stimulus.tolist() == [0, 0, 0, 1]
    assert run.meta.cells == Cells.default()
    assert run.steps_t.tolist() == [0, 1, 2, 3, 4, 5, 6]


def test_round_trip_is_exact_and_atomic(tmp_path):
    ev = Events(
        t=np.array([0.0, 1.5, 2.0]),
        function=np.array([3, 2, 0]),
        bearing_rad=np.deg2rad([179.9999999, -180.0, 45.0]),
        range_m=np.array([1.25, np.nan, np.nan]),
        stimulus=np.array([0, 0, -1]),
    )
    people = People(
        t=np.array([0.0, 1.0]),
        person_id=np.array(["p1", "p1"], dtype=object),
        bearing_rad=np.deg2rad([10.0, 12.0]),
        range_m=np.array([1.0, 0.9]),
    )
    labels = Labels(
        t=np.array([0.0, 0.0]),
        labeler=np.array(["A", "B"], dtype=object),
        partner_id=np.array(["p1", ""], dtype=object),
    )
    cells = Cells.from_spec({"near": [0.0, 1.0], "far": [1.0, 4.0]}, 30)
    meta = InteractionMeta(name="rt", duration_s=2.0, step_s=1.0, cells=cells)
    out = write_interaction(tmp_path / "rt", meta, ev, people=people, labels=labels)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["rt"]  # no .partial left behind
    back = read_interaction(out)
    assert back.meta == meta
    assert_allclose(np.rad2deg(back.events.bearing_rad), [-180.0, -180.0, 45.0])  # wrapped into [-180, 180)
    assert back.events.stimulus.tolist() == [0, 0, -1]
    assert back.labels.partner_id.tolist() == ["p1", ""]
    write_interaction(out, meta, ev)  # overwrite in place
    assert not (out / "people.csv").exists()


def _cli_error(run: Path, tmp_path: Path, capsys) -> str:
    code = main(["partner", str(run), "--output", str(tmp_path / "p.csv")])
    err = capsys.readouterr().err
    assert code == 2, err
    assert err.count("\n") == 1  # one line
    assert not (tmp_path / "p.csv").exists()
    return err


@pytest.mark.parametrize(
    ("row", "match"),
    [
        ("4.5,lidar,10,1.0,", "row 6, column 'function': unknown value 'lidar'"),
        ("5.5,tactile,10,,", "row 6, column 'stimulus': a tactile event needs a stimulus"),
        ("5.5,face,10,1.0,comfortable", "row 6, column 'stimulus': only tactile events carry a stimulus"),
        ("1.0,sound,10,,", "row 6, column 't': time goes backwards"),
        ("5.5,face,nan,1.0,", "row 6, column 'bearing_deg': non-finite value 'nan'"),
        ("5.5,face,10,NaN,", "row 6, column 'range_m': non-finite value 'NaN'"),
        ("5.5,sound,180,,", "row 6, column 'bearing_deg': bearing 180 deg is out of range"),
        ("5.5,face,10,-1,", "row 6, column 'range_m': range -1 m is negative"),
        ("5.5,speech,10,,", "row 6, column 'bearing_deg': a speech event has no bearing"),
        ("5.5,face,10,,", "row 6, column 'range_m': a face event needs a range"),
        ("5.5,face,ten,1,", "row 6, column 'bearing_deg': expected a number"),
    ],
)
def test_bad_event_logs_are_refused_with_one_line_and_status_2(tmp_path, capsys, row, match):
    run = make_run(tmp_path, GOOD_EVENTS + row + "\n")
    err = _cli_error(run, tmp_path, capsys)
    assert "events.csv" in err and match in err


def test_missing_columns_and_unknown_format_are_refused(tmp_path, capsys):
    run = make_run(tmp_path, "t,function,bearing_deg,range_m\n1.0,speech,,\n")
    err = _cli_error(run, tmp_path, capsys)
    assert "events.csv: row 1: missing column(s) stimulus" in err
    (run / "events.csv").write_text(GOOD_EVENTS)
    (run / "interaction.yaml").write_text(YAML.replace("/1", "/2"))
    err = _cli_error(run, tmp_path, capsys)
    assert "interaction.yaml: field 'format': unsupported version 'probdet-interaction/2'" in err
    (run / "interaction.yaml").write_text(YAML + "fps: 3\n")
    assert "field 'fps': unknown field" in _cli_error(run, tmp_path, capsys)
    (run / "interaction.yaml").write_text(YAML.replace("step_s: 1.0", "step_s: 0"))
    assert "field 'step_s': must be a positive number" in _cli_error(run, tmp_path, capsys)


def test_truth_files_are_checked(tmp_path):
    people = "t,person_id,bearing_deg,range_m\n0,p1,10,1.0\n0,p1,11,1.0\n"
    with pytest.raises(InputError, match=r"people.csv: row 3, column 't': time of person 'p1' does not increase"):
        read_interaction(make_run(tmp_path, people=people))
    run = tmp_path / "run"
    (run / "people.csv").write_text("t,person_id,bearing_deg,range_m\n0,p1,10,1.0\n")
    (run / "labels.csv").write_text("t,labeler,partner_id\n0.5,A,p1\n")
    with pytest.raises(InputError, match=r"labels.csv: row 2, column 't': t=0.5 is not a step time"):
        read_interaction(run)
    (run / "labels.csv").write_text("t,labeler,partner_id\n0,A,p9\n")
    with pytest.raises(InputError, match=r"partner 'p9' is not in people.csv"):
        read_interaction(run)
    (run / "labels.csv").write_text("t,labeler,partner_id\n0,A,p1\n0,A,\n")
    with pytest.raises(InputError, match=r"labeler 'A' has two rows for t=0"):
        read_interaction(run)


def test_partners_round_trip_and_refusals(tmp_path):
    cells = Cells.default()
    track = PartnerTrack(
        t=np.arange(4.0),
        band=np.array([-1, 1, 0, -1]),
        sector=np.array([-1, 14, 0, -1]),
        bearing_rad=np.deg2rad([np.nan, 31.0, -179.0, np.nan]),
        range_m=np.array([np.nan, 0.8, 0.4, np.nan]),
        friendliness=np.array([np.nan, 1.5, 0.7, np.nan]),
    )
    path = tmp_path / "partners.csv"
    write_partners(path, track, cells)
    lines = path.read_text().splitlines()
    assert lines[0] == "t,band,sector_deg,bearing_deg,range_m,friendliness"
    assert lines[1] == "0,,,,," and lines[2] == "1,personal,30,31,0.8,1.5" and lines[3].startswith("2,intimate,-180,")
    back = read_partners(path, cells, duration_s=4.0, step_s=1.0)  # step 4 is missing: nobody
    assert back.band.tolist() == [-1, 1, 0, -1, -1] and back.sector.tolist() == [-1, 14, 0, -1, -1]
    for text, match in [
        ("t,band,sector_deg,bearing_deg,range_m,friendliness\n1,personal,31,,,\n", "not a sector centre"),
        ("t,band,sector_deg,bearing_deg,range_m,friendliness\n1,near,30,,,\n", "unknown value 'near'"),
        ("t,band,sector_deg,bearing_deg,range_m,friendliness\n1,personal,,,,\n", "both be given"),
        ("t,band,sector_deg,bearing_deg,range_m,friendliness\n1,,,,,\n1,,,,,\n", "two rows for t=1"),
        ("t,band,sector_deg,bearing_deg,range_m,friendliness\n9,,,,,\n", "outside the run"),
    ]:
        path.write_text(text)
        with pytest.raises(InputError, match=match):
            read_partners(path, cells, duration_s=4.0, step_s=1.0)


def test_the_shipped_sensor_model_is_the_built_in_default():
    assert load_sensor_model(ROOT / "models" / "sensors" / "default.yaml") == SensorModel()


def test_sensor_model_files_refuse_unknown_keys(tmp_path):
    path = tmp_path / "s.yaml"
    data = sensor_model_mapping(SensorModel())
    path.write_text(dump_yaml(data))
    assert load_sensor_model(path) == SensorModel()
    data["functions"]["face"]["range_km"] = 4.5
    path.write_text(dump_yaml(data))
    with pytest.raises(InputError, match=r"s.yaml: field 'functions.face.range_km': unknown key"):
        load_sensor_model(path)
    path.write_text("format: probdet-sensors/1\npaper: {W_L: 2.0, W_C: 1.0}\n")
    with pytest.raises(InputError, match=r"field 'paper.W_C': must be > W_L"):
        load_sensor_model(path)
    path.write_text("format: probdet-sensors/1\nfunctions: {sound: {bearing_sigma_deg: 6}}\n")
    assert_allclose(load_sensor_model(path).functions.sound.bearing_sigma_rad, math.radians(6.0))
    path.write_text("format: probdet-sensors/1\nfunctions: {sound: {bearing_sigma_deg: -2}}\n")
    with pytest.raises(InputError, match=r"field 'functions.sound.bearing_sigma_deg': must be >= 0, got .*\(-2 deg\)$"):
        load_sensor_model(path)  # in the file's unit too, not only the radians it is held in
