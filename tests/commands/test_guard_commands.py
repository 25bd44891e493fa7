"""The output guard, command by command: the cases of the issue that lost or endangered data."""

from __future__ import annotations

import json

import pytest
import yaml

from probdet.io.outputs import MARKER

from .conftest import TINY_EXPERIMENT, refused, run_cli, tree_digest


def test_simulate_never_empties_a_folder_and_replaces_only_its_own_files(box, capsys):
    b = box()
    (b / "keep.txt").write_text("mine")
    (b / "sub").mkdir()
    (b / "sub" / "data.csv").write_text("1,2\n")
    before = tree_digest(b)
    refused(capsys, ["simulate", "p2", "--duration", "0.1", "--output", b / "sub" / ".."], "not written by probdet")
    assert tree_digest(b) == before
    seq = b / "seq"
    assert run_cli(capsys, ["simulate", "p2", "--duration", "0.3", "--output", seq])[0] == 0
    assert len(list((seq / "frames").glob("*.png"))) == 9
    (seq / "notes.txt").write_text("added by the user")
    assert run_cli(capsys, ["simulate", "p2", "--duration", "0.1", "--output", seq])[0] == 0  # its own: replaced
    assert sorted(p.name for p in (seq / "frames").iterdir()) == ["000000.png", "000001.png", "000002.png"]
    assert (seq / "notes.txt").read_text() == "added by the user"
    assert json.loads((seq / MARKER).read_text())["command"] == "simulate"
    # --force writes beside foreign files, and refuses to replace one of the same name
    assert run_cli(capsys, ["simulate", "p2", "--duration", "0.1", "--output", b / "sub", "--force"])[0] == 0
    assert (b / "sub" / "data.csv").read_text() == "1,2\n" and (b / "sub" / "sequence.yaml").is_file()
    (b / "other").mkdir()
    (b / "other" / "odometry.csv").write_text("theirs")
    refused(
        capsys,
        ["simulate", "p2", "--duration", "0.1", "--output", b / "other", "--force"],
        "holds odometry.csv, which probdet simulate did not write",
    )
    assert sorted(p.name for p in (b / "other").iterdir()) == ["odometry.csv"]
    assert not [p for p in b.iterdir() if ".partial" in p.name]


@pytest.mark.parametrize("target", ["odometry.csv", "sequence.yaml", "groundtruth.csv", "frames/000003.png"])
def test_detect_never_writes_over_its_sequence(box, capsys, target):
    b = box("seq")
    before = tree_digest(b)
    refused(capsys, ["detect", b / "seq", "--output", b / "seq" / target], "lies inside the input")
    refused(
        capsys,
        ["detect", b / "seq", "--output", b / "d.csv", "--overlay", b / "seq" / "frames"],
        "lies inside the input",
    )
    assert tree_digest(b) == before


def test_detect_overlay_on_a_file_a_directory_and_an_earlier_overlay(box, capsys):
    b = box("seq")
    (b / "f.png").write_text("not an overlay directory")
    refused(
        capsys,
        ["detect", b / "seq", "--output", b / "d.csv", "--overlay", b / "f.png"],
        "exists and is not a directory",
    )
    assert sorted(p.name for p in b.iterdir()) == ["f.png", "seq"]  # no FILE.partial, no d.csv
    (b / "dir").mkdir()
    refused(capsys, ["detect", b / "seq", "--output", b / "dir"], "is a directory")
    argv = ["detect", b / "seq", "--output", b / "d.csv", "--overlay", b / "ov", "--progress", "off"]
    assert run_cli(capsys, argv)[0] == 0
    first = tree_digest(b / "ov")
    assert len([p for p in first if p.endswith(".png")]) == 9
    assert run_cli(capsys, argv)[0] == 0  # an earlier overlay and detections.csv are replaced
    assert tree_digest(b / "ov") == first
    (b / "d.csv").write_text("some,other,table\n1,2,3\n")
    refused(capsys, argv, "is not a detections CSV written by probdet")


def test_partner_outputs(box, capsys):
    b = box("run")
    before = tree_digest(b / "run")
    refused(capsys, ["partner", b / "run", "--output", b / "run" / "events.csv"], "lies inside the input")
    (b / "dir").mkdir()
    refused(capsys, ["partner", b / "run", "--output", b / "dir"], "is a directory")
    (b / "a.gif").write_text("a text file")
    refused(
        capsys,
        ["partner", b / "run", "--output", b / "p.csv", "--animate", b / "a.gif"],
        "is not a GIF animation written by probdet",
    )
    assert tree_digest(b / "run") == before and not (b / "p.csv").exists()
    for _ in range(2):  # the second run replaces the first's partners.csv
        assert run_cli(capsys, ["partner", b / "run", "--method", "paper", "--output", b / "p.csv"])[0] == 0
    assert (b / "p.csv").read_text().startswith("t,band,")


def _config(folder, name, **extra):
    path = folder / name
    path.write_text(yaml.safe_dump({**TINY_EXPERIMENT, **extra}, sort_keys=False))
    return path


def test_run_experiment_names_are_unique(box, capsys, tmp_path):
    a = _config(tmp_path, "a.yaml")
    b = _config(tmp_path, "b.yaml", seeds=[1])
    res = tmp_path / "res"
    err = refused(capsys, ["run", a, b, "--results", res], "experiment name 'tiny'")
    assert "a.yaml" in err and "b.yaml" in err and not res.exists()
    exe = ["--results", res, "--jobs", "1", "--progress", "off"]
    assert run_cli(capsys, ["run", a, a, *exe])[0] == 0  # the same file twice is one experiment
    before = tree_digest(res)
    err = refused(capsys, ["run", b, *exe], "holds the results of")
    assert "a.yaml" in err and "b.yaml" in err and tree_digest(res) == before
    refused(capsys, ["compare", b, "--no-plots", *exe], "holds the results of")
    copy = tmp_path / "copy.yaml"
    copy.write_bytes(a.read_bytes())  # the same config under another name is the same experiment
    assert run_cli(capsys, ["run", copy, *exe])[0] == 0 and tree_digest(res / "tiny" / "cells") == {
        k[len("tiny/cells/") :]: v for k, v in before.items() if k.startswith("tiny/cells/")
    }
    assert run_cli(capsys, ["run", b, *exe, "--force"])[0] == 0
    assert json.loads((res / "tiny" / MARKER).read_text())["source"] == str(b.resolve())
    (tmp_path / "afile").write_text("x")
    refused(capsys, ["run", a, "--results", tmp_path / "afile"], "exists and is not a directory")


def test_compare_markdown(box, capsys, tmp_path):
    a = _config(tmp_path, "a.yaml")
    exe = ["--results", tmp_path / "res", "--jobs", "1", "--progress", "off", "--no-overlay"]
    before = a.read_bytes()
    refused(capsys, ["compare", a, "--markdown", a, *exe], "is an input")
    assert a.read_bytes() == before and not (tmp_path / "res").exists()
    # a page without the .md suffix: its figures' folder would be the page's own path
    refused(capsys, ["compare", a, "--markdown", tmp_path / "md" / "page", *exe], "must be a .md file")
    assert not (tmp_path / "res").exists() and not (tmp_path / "md").exists()
    page = tmp_path / "docs" / "page.md"
    (tmp_path / "docs" / "page").mkdir(parents=True)
    (tmp_path / "docs" / "page" / "mine.txt").write_text("foreign")
    refused(capsys, ["compare", a, "--markdown", page, *exe], "not written by probdet compare")
    assert run_cli(capsys, ["compare", a, "--markdown", page, *exe, "--force"])[0] == 0
    figs = sorted(p.name for p in (tmp_path / "docs" / "page" / "tiny").iterdir())
    assert figs and all(f.endswith(".png") for f in figs)
    assert run_cli(capsys, ["compare", a, "--markdown", page, *exe, "--no-run"])[0] == 0  # its own page again
    assert (tmp_path / "docs" / "page" / "mine.txt").read_text() == "foreign"
    assert "Regenerate with `probdet compare" in page.read_text()


def test_convert_guard(box, capsys):
    b = box("video.mkv", "odom.csv", "cam.yaml")
    base = ["convert", b / "video.mkv", "--odometry", b / "odom.csv", "--camera", b / "cam.yaml", "--output"]
    before = tree_digest(b)
    refused(capsys, [*base, b / "video.mkv"], "is an input")
    refused(capsys, [*base, b], "contains the input")
    assert tree_digest(b) == before
    assert run_cli(capsys, [*base, b / "seq"])[0] == 0
    assert run_cli(capsys, [*base, b / "seq"])[0] == 0  # its own sequence: replaced
    refused(capsys, ["simulate", "p2", "--duration", "0.1", "--output", b / "seq"], "written by probdet convert")


def test_calibration_and_camera_outputs(box, capsys):
    b = box("calib", "board.csv", "cam.yaml")
    before = tree_digest(b)
    c = b / "calib"
    refused(
        capsys,
        ["calibrate", c / "points.csv", "--initial", c / "camera.yaml", "--output", c / "camera.yaml"],
        "is an input",
    )
    refused(
        capsys,
        ["calibrate", c / "points.csv", "--initial", c / "camera.yaml", "--output", c / "points.csv"],
        "is an input",
    )
    refused(capsys, ["calibrate-board", "--points", b / "board.csv", "--output", b / "board.csv"], "is an input")
    refused(capsys, ["camera", b / "cam.yaml", "--output", b / "cam.yaml"], "is an input")
    refused(
        capsys, ["birdseye", c / "image.png", "--camera", c / "camera.yaml", "--output", c / "image.png"], "is an input"
    )
    refused(
        capsys,
        ["camera", b / "cam.yaml", "--export-unified", b / "u.yaml", "--output", b / "u.yaml"],
        "is given for both",
    )
    assert tree_digest(b) == before
    for _ in range(2):  # a camera file written before is a previous result: replaced
        assert (
            run_cli(
                capsys,
                [
                    "calibrate",
                    c / "points.csv",
                    "--initial",
                    c / "camera.yaml",
                    "--fix",
                    "beta",
                    "--output",
                    b / "fitted.yaml",
                ],
            )[0]
            == 0
        )
        assert (
            run_cli(
                capsys,
                [
                    "birdseye",
                    c / "image.png",
                    "--camera",
                    c / "camera.yaml",
                    "--scale",
                    "0.1",
                    "--output",
                    b / "top.png",
                ],
            )[0]
            == 0
        )
    (b / "text.yaml").write_text("just: notes\n")
    refused(capsys, ["camera", b / "cam.yaml", "--output", b / "text.yaml"], "is not a camera file written by probdet")
    refused(
        capsys,
        ["calibrate-board", "--points", b / "board.csv", "--output", b / "u.yaml", "--camera-output", b / "text.yaml"],
        "is not a camera file",
    )
