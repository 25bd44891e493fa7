"""``probdet simulate`` from the command line."""

from __future__ import annotations

import cv2
import pytest

from probdet.cli import main
from probdet.io.sequence import read_sequence


def test_list_names_every_scenario(capsys):
    assert main(["simulate", "--list"]) == 0
    out = capsys.readouterr().out
    for name in ("table2_pass_robot", "p1", "p5", "static_drive", "calibration"):
        assert f"\n{name} " in f"\n{out}"


def test_short_sequence_preview_and_calibration(tmp_path, capsys):
    assert main(["simulate", "p2", "--seed", "3", "--duration", "0.2", "--output", str(tmp_path / "p2")]) == 0
    seq = read_sequence(tmp_path / "p2")
    assert len(seq) == 6 and seq.name == "p2"
    assert main(["simulate", "static_drive", "--preview", str(tmp_path / "sheet.png"), "--frames", "4"]) == 0
    sheet = cv2.imread(str(tmp_path / "sheet.png"))
    assert sheet.shape == (234, 4 * 234, 3)  # tiles cropped to the annulus (r_max 115 px + 2)
    assert main(["simulate", "calibration", "--output", str(tmp_path / "cal")]) == 0
    assert (tmp_path / "cal" / "points.csv").exists()


def test_bad_input_exits_with_status_2(tmp_path, capsys):
    assert main(["simulate", "no_such_scenario", "--output", str(tmp_path / "x")]) == 2
    err = capsys.readouterr().err
    assert "unknown scenario 'no_such_scenario'" in err and "table2_pass_robot" in err
    assert main(["simulate", "p1"]) == 2
    assert "--output" in capsys.readouterr().err
    assert main(["simulate", "p1", "--seed", "-1", "--output", str(tmp_path / "y")]) == 2
    assert not (tmp_path / "y").exists()


@pytest.mark.parametrize(
    "extra, expect",
    [
        (["--duration", "inf"], "option '--duration': must be a finite time > 0 s"),
        (["--duration", "-1"], "option '--duration': must be a finite time > 0 s"),
        (["--preview", "P", "--frames", "100000000000000000000"], "option '--frames': must be in 1 .. 64"),
        (["--preview", "P", "--scale", "9"], "option '--scale': must be in [0.1, 4]"),
        (["--preview", "P", "--scale", "nan"], "option '--scale': must be in [0.1, 4]"),
    ],
)
def test_impossible_options_are_refused_before_any_work(tmp_path, capsys, extra, expect):
    extra = [str(tmp_path / "p.png") if a == "P" else a for a in extra]
    assert main(["simulate", "p2", "--seed", "0", "--output", str(tmp_path / "x"), *extra]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and expect in err, err
    assert list(tmp_path.iterdir()) == []
