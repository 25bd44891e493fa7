"""The output guard's harder cases: symlinks before ``..``, look-alike files, half-committed folders,
clashes found before work, library directory writers, adopted workspaces, the GIF writer."""

from __future__ import annotations

import json
import os
import shutil
import signal
import tempfile

import cv2
import numpy as np
import pytest

from probdet.errors import InputError
from probdet.io import interrupt
from probdet.io.outputs import MARKER, commit_dir, staged_dir

from .conftest import ROOT, TINY_EXPERIMENT, refused, run_cli, tree_digest

_DET_HEADER = "frame,t,bearing_deg,range_m,x,y,score\n"


def test_a_symlink_is_followed_before_dotdot(box, capsys, monkeypatch):
    """``L -> ../seq/frames``: ``L/../odometry.csv`` is seq/odometry.csv, the input, whatever is in cwd."""
    b = box("seq")
    work = b / "work"
    work.mkdir()
    os.symlink("../seq/frames", work / "L")
    (work / "odometry.csv").write_text(_DET_HEADER)  # a previous result where abspath() would look
    monkeypatch.chdir(work)
    before = tree_digest(b)
    refused(capsys, ["detect", "../seq", "--output", "L/../odometry.csv", "--progress", "off"], "lies inside the input")
    refused(
        capsys, ["detect", "../seq", "--output", "L/../d.csv", "--overlay", "L/../frames", "--progress", "off"], "input"
    )
    assert tree_digest(b) == before


def test_commands_write_where_the_guard_looked(box, capsys, monkeypatch):
    b = box("seq")
    (b / "out").mkdir()
    (b / "out" / "deep").mkdir()
    os.symlink("out/deep", b / "L")
    monkeypatch.chdir(b)
    assert run_cli(capsys, ["detect", "seq", "--output", "L/../det.csv", "--progress", "off"])[0] == 0
    assert (b / "out" / "det.csv").read_text().startswith(_DET_HEADER) and not (b / "det.csv").exists()


def _photo(path, ext):
    img = np.random.default_rng(0).integers(0, 255, (16, 16, 3), dtype=np.uint8)
    assert cv2.imwrite(str(path.with_suffix(ext)), img)
    return path.with_suffix(ext)


@pytest.mark.parametrize("ext", [".png", ".jpg"])
def test_a_users_picture_is_never_taken_for_a_result(box, capsys, ext):
    b = box("calib")
    photo = _photo(b / "photo", ext)
    before = tree_digest(b)
    refused(
        capsys,
        [
            "birdseye",
            b / "calib" / "image.png",
            "--camera",
            b / "calib" / "camera.yaml",
            "--scale",
            "0.1",
            "--output",
            photo,
        ],
        "is not a image written by probdet",
    )
    refused(
        capsys,
        ["simulate", "p2", "--preview", photo, "--frames", "1", "--scale", "0.2"],
        "is not a PNG image written by probdet",
    )
    assert tree_digest(b) == before
    out = b / f"bird{ext}"
    argv = [
        "birdseye",
        b / "calib" / "image.png",
        "--camera",
        b / "calib" / "camera.yaml",
        "--scale",
        "0.1",
        "--output",
        out,
    ]
    assert run_cli(capsys, argv)[0] == 0
    assert cv2.imread(str(out)) is not None  # still a valid picture with the mark in it
    assert run_cli(capsys, argv)[0] == 0  # probdet's own picture is a previous result


def test_a_hand_made_camera_file_is_never_replaced(box, capsys):
    b = box("calib", "cam.yaml")
    mine = b / "robot2.yaml"
    shutil.copyfile(b / "cam.yaml", mine)  # a camera file the user wrote (format: probdet-camera/1)
    before = tree_digest(b)
    refused(
        capsys,
        [
            "calibrate",
            b / "calib" / "points.csv",
            "--initial",
            b / "calib" / "camera.yaml",
            "--fix",
            "beta",
            "--output",
            mine,
        ],
        "is not a camera file written by probdet",
    )
    refused(capsys, ["camera", b / "cam.yaml", "--output", mine], "is not a camera file written by probdet")
    refused(capsys, ["camera", b / "cam.yaml", "--export-unified", mine], "written by probdet")
    assert tree_digest(b) == before
    for argv in (
        ["camera", b / "cam.yaml", "--output", b / "again.yaml"],
        ["camera", b / "cam.yaml", "--export-unified", b / "uni.yaml"],
    ):
        assert run_cli(capsys, argv)[0] == 0
        assert run_cli(capsys, argv)[0] == 0  # written by probdet: replaced
    assert run_cli(capsys, ["camera", b / "uni.yaml"])[0] == 0  # and the marked files still read


def test_a_user_gif_is_never_replaced(box, capsys):
    b = box("run")
    from PIL import Image

    Image.new("RGB", (4, 4)).save(b / "mine.gif")
    before = tree_digest(b)
    refused(
        capsys,
        ["partner", b / "run", "--method", "paper", "--output", b / "p.csv", "--animate", b / "mine.gif"],
        "is not a GIF animation written by probdet",
    )
    assert tree_digest(b) == before


def _set_complete(folder, value):
    marker = json.loads((folder / MARKER).read_text())
    (folder / MARKER).write_text(json.dumps({**marker, "complete": value}))


def test_a_half_committed_folder_is_refused_as_input_and_recommitted(box, capsys):
    b = box("seq")
    _set_complete(b / "seq", False)  # as a crash in the middle of a commit leaves it
    refused(capsys, ["detect", b / "seq", "--output", b / "d.csv", "--progress", "off"], "half-written")
    refused(capsys, ["detect", b / "seq" / "frames", "--output", b / "d.csv", "--progress", "off"], "half-written")
    assert not (b / "d.csv").exists()
    assert run_cli(capsys, ["simulate", "p2", "--duration", "0.1", "--output", b / "seq"])[0] == 0
    assert json.loads((b / "seq" / MARKER).read_text())["complete"] is True
    assert sorted(p.name for p in (b / "seq" / "frames").iterdir()) == ["000000.png", "000001.png", "000002.png"]
    assert run_cli(capsys, ["detect", b / "seq", "--output", b / "d.csv", "--progress", "off"])[0] == 0


def test_a_marker_naming_a_directory_never_breaks_a_commit(tmp_path):
    out = tmp_path / "out"
    with staged_dir(out, owner="t") as work:
        (work / "sub").mkdir(parents=True)
        (work / "sub" / "a.txt").write_text("1")
    marker = json.loads((out / MARKER).read_text())
    (out / MARKER).write_text(json.dumps({**marker, "files": ["sub", "sub/a.txt"]}))
    (out / "sub" / "user.txt").write_text("the user's")
    with staged_dir(out, owner="t") as work:
        work.mkdir()
        (work / "b.txt").write_text("2")
    assert (out / "sub" / "user.txt").read_text() == "the user's" and (out / "b.txt").read_text() == "2"
    assert json.loads((out / MARKER).read_text()) == {
        "format": "probdet-output/1",
        "command": "t",
        "complete": True,
        "files": ["b.txt"],
    }


def test_a_commit_that_cannot_finish_moves_nothing(tmp_path):
    out = tmp_path / "out"
    out.mkdir()
    (out / "b.txt").write_text("the user's")
    work = tmp_path / "work"
    work.mkdir()
    (work / "a.txt").write_text("1")
    (work / "b.txt").write_text("2")
    with pytest.raises(InputError, match="holds b.txt"):
        commit_dir(work, out, owner="t", force=True)
    assert sorted(p.name for p in out.iterdir()) == ["b.txt"]


@pytest.mark.parametrize("force", [False, True])
def test_an_overlay_clash_is_found_before_any_work(box, capsys, monkeypatch, force):
    import probdet.commands.detect as detect

    b = box("seq")
    (b / "d.csv").write_text(_DET_HEADER)
    argv = ["detect", b / "seq", "--output", b / "d.csv", "--overlay", b / "ov", "--progress", "off"]
    if force:
        (b / "ov").mkdir()
        (b / "ov" / "000004.png").write_text("the user's")
        argv.append("--force")
    else:  # an earlier overlay, and the user dropped a file of an overlay's name into it
        assert run_cli(capsys, argv)[0] == 0
        (b / "d.csv").write_text(_DET_HEADER)
        (b / "ov" / "000100.png").write_text("the user's")
    before = tree_digest(b)
    monkeypatch.setattr(detect, "run_sequence", lambda *a, **k: pytest.fail("ran before the clash was found"))
    refused(capsys, argv, "did not write but would write")
    assert tree_digest(b) == before


def test_the_csv_is_not_replaced_when_the_overlay_commit_fails(box, capsys, monkeypatch):
    import probdet.io.output_dirs as output_dirs

    b = box("seq")
    (b / "d.csv").write_text(_DET_HEADER)

    def refusing(work, target, **kw):
        raise InputError("refused at commit", source=target)

    monkeypatch.setattr(output_dirs, "commit_dir", refusing)
    refused(
        capsys,
        ["detect", b / "seq", "--output", b / "d.csv", "--overlay", b / "ov", "--progress", "off"],
        "refused at commit",
    )
    assert (b / "d.csv").read_text() == _DET_HEADER and not (b / "ov").exists()


def _sequence(root, n=2):
    from probdet.floor import FreeSpace
    from probdet.io.camera_file import load_camera
    from probdet.io.sequence import write_sequence_frames

    from .conftest import ROOT

    cam = load_camera(ROOT / "models" / "cameras" / "default.yaml")
    img = np.zeros((cam.height, cam.width, 3), np.uint8)
    frames = ((0.1 * i, img, np.zeros(3)) for i in range(n))
    return write_sequence_frames(
        root, name="s", fps=10.0, camera=cam, free_space=FreeSpace((0.0, 1.0), (-1.0, 1.0)), frames=frames
    )


def test_the_sequence_writer_never_touches_what_it_did_not_write(tmp_path):
    (tmp_path / "seq.partial").mkdir()
    (tmp_path / "seq.partial" / "mine.txt").write_text("the user's")  # a sibling of the old staging name
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "mine.txt").write_text("the user's")
    before = tree_digest(tmp_path)
    with pytest.raises(InputError, match="holds no sequence.yaml"):
        _sequence(tmp_path / "other")
    assert tree_digest(tmp_path) == before
    assert _sequence(tmp_path / "seq", 3)[1] == 3
    assert _sequence(tmp_path / "seq", 2)[1] == 2  # its own earlier result: swapped
    assert sorted(p.name for p in (tmp_path / "seq" / "frames").iterdir()) == ["000000.png", "000001.png"]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["other", "seq", "seq.partial"]
    assert tree_digest(tmp_path / "seq.partial") == {"mine.txt": before["seq.partial/mine.txt"]}


def test_a_ctrl_c_during_the_swap_keeps_a_whole_sequence(tmp_path, monkeypatch):
    _sequence(tmp_path / "seq", 3)
    before = tree_digest(tmp_path)
    real = os.rename
    for k in range(2):  # at each rename of the swap
        calls = []

        def rename(a, b, _k=k, _calls=calls):
            _calls.append(1)
            if len(_calls) == _k + 1:
                os.kill(os.getpid(), signal.SIGINT)
            return real(a, b)

        monkeypatch.setattr(os, "rename", rename)
        with interrupt.handling(), pytest.raises(KeyboardInterrupt):
            _sequence(tmp_path / "seq", 2)
        monkeypatch.setattr(os, "rename", real)
        frames = sorted(p.name for p in (tmp_path / "seq" / "frames").iterdir())
        assert frames == ["000000.png", "000001.png"]  # the commit finished before the interrupt was raised
        assert sorted(p.name for p in tmp_path.iterdir()) == ["seq"]
        _sequence(tmp_path / "seq", 3)
        assert tree_digest(tmp_path) == before


def test_the_interaction_writer_never_touches_what_it_did_not_write(box, tmp_path):
    from probdet.io.interaction import read_interaction, write_interaction

    b = box("run")
    it = read_interaction(b / "run")
    tmp_path = tmp_path / "out"
    tmp_path.mkdir()
    (tmp_path / "log.partial").mkdir()
    (tmp_path / "log.partial" / "mine.txt").write_text("the user's")
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "mine.txt").write_text("the user's")
    before = tree_digest(tmp_path)
    with pytest.raises(InputError, match="holds no interaction.yaml"):
        write_interaction(tmp_path / "other", it.meta, it.events)
    assert tree_digest(tmp_path) == before
    write_interaction(tmp_path / "log", it.meta, it.events, people=it.people)
    write_interaction(tmp_path / "log", it.meta, it.events)
    assert not (tmp_path / "log" / "people.csv").exists() and (tmp_path / "log" / "events.csv").is_file()
    assert sorted(p.name for p in tmp_path.iterdir()) == ["log", "log.partial", "other"]


def test_a_folder_holding_a_summary_json_is_not_a_workspace(box, capsys):
    b = box("exp.yaml")
    ws = b / "res" / TINY_EXPERIMENT["name"]
    (ws / "cells").mkdir(parents=True)
    (ws / "summary.json").write_text('{"my": "summary"}')
    (ws / "cells" / "mine.txt").write_text("the user's")
    (ws / "sequences").mkdir()
    (ws / "sequences" / "mine.txt").write_text("the user's")
    before = tree_digest(b)
    for extra in ([], ["--fresh"], ["--resimulate"]):
        refused(
            capsys,
            ["run", b / "exp.yaml", "--results", b / "res", "--jobs", "1", "--progress", "off", *extra],
            "was not written by probdet run",
        )
    assert tree_digest(b) == before


def test_an_unmarked_workspace_of_an_earlier_version_is_still_resumed(box, capsys):
    b = box("exp.yaml")
    argv = ["run", b / "exp.yaml", "--results", b / "res", "--jobs", "1", "--progress", "off"]
    assert run_cli(capsys, argv)[0] == 0
    ws = b / "res" / TINY_EXPERIMENT["name"]
    (ws / MARKER).unlink()  # as earlier versions left it
    (ws / "cells" / "notes.txt").write_text("the user's")
    assert run_cli(capsys, [*argv, "--resimulate"])[0] == 0
    assert (ws / "cells" / "notes.txt").read_text() == "the user's"
    assert (ws / MARKER).is_file()


def test_fresh_and_resimulate_remove_only_what_the_runner_wrote(box, capsys):
    b = box("exp.yaml")
    argv = ["run", b / "exp.yaml", "--results", b / "res", "--jobs", "1", "--progress", "off"]
    assert run_cli(capsys, argv)[0] == 0
    ws = b / "res" / TINY_EXPERIMENT["name"]
    (cell,) = [p for p in (ws / "cells").iterdir() if p.is_dir()]
    (seq,) = [p for p in (ws / "sequences").iterdir() if p.is_dir()]
    (cell / "notes.txt").write_text("the user's")
    (ws / "cells" / "notes.txt").write_text("the user's")
    (ws / "sequences" / "mine").mkdir()
    (ws / "sequences" / "mine" / "notes.txt").write_text("the user's")
    for extra in ("--fresh", "--resimulate"):
        code, err = run_cli(capsys, [*argv, extra])
        assert code == 0, err
        for p in (cell / "notes.txt", ws / "cells" / "notes.txt", ws / "sequences" / "mine" / "notes.txt"):
            assert p.read_text() == "the user's"
        assert (cell / "result.json").is_file() and (seq / "sequence.yaml").is_file()
    assert not [p for p in (ws / "sequences").iterdir() if p.name.startswith(".")]


@pytest.mark.parametrize(
    ("where", "named"), [("notes.txt", "notes.txt"), ("frames/notes.txt", "frames/notes.txt"), ("mine/a.txt", "mine")]
)
def test_resimulate_refuses_a_cached_sequence_holding_a_users_file(box, capsys, where, named):
    b = box("exp.yaml")
    argv = ["run", b / "exp.yaml", "--results", b / "res", "--jobs", "1", "--progress", "off"]
    assert run_cli(capsys, argv)[0] == 0
    ws = b / "res" / TINY_EXPERIMENT["name"]
    (seq,) = [p for p in (ws / "sequences").iterdir() if p.is_dir()]
    (seq / where).parent.mkdir(parents=True, exist_ok=True)
    (seq / where).write_text("the user's")
    before = tree_digest(b)
    line = refused(capsys, [*argv, "--resimulate"], f"holds {named}, which probdet did not write")
    assert seq.name in line
    assert tree_digest(b) == before


def test_resimulate_checks_every_experiment_before_removing_any(box, capsys):
    import yaml

    b = box("exp.yaml")
    (b / "second.yaml").write_text(yaml.safe_dump({**TINY_EXPERIMENT, "name": "second", "seeds": [1]}))
    argv = ["run", b / "exp.yaml", b / "second.yaml", "--results", b / "res", "--jobs", "1", "--progress", "off"]
    assert run_cli(capsys, argv)[0] == 0
    (seq,) = [p for p in (b / "res" / "second" / "sequences").iterdir() if p.is_dir()]
    (seq / "notes.txt").write_text("the user's")
    before = tree_digest(b)
    refused(capsys, [*argv, "--resimulate"], "holds notes.txt, which probdet did not write")
    assert tree_digest(b) == before  # the first experiment's sequence and cells too


def test_a_crash_leftover_of_probdets_own_is_not_a_users_file(tmp_path):
    _sequence(tmp_path / "seq", 2)
    (tmp_path / "seq" / ".scenario.yaml.k2j3h4.part").write_text("half a file")
    (tmp_path / "seq" / "frames" / ".000001.png.x1y2.part").write_bytes(b"half")
    _sequence(tmp_path / "seq", 3)  # replaced: the leftovers are probdet's, and go with the old folder
    assert sorted(p.name for p in (tmp_path / "seq").iterdir() if p.name.startswith(".")) == []


@pytest.mark.parametrize("where", ["notes.txt", "frames/notes.txt", "frames/000000.png.bak"])
def test_the_sequence_writer_refuses_a_sequence_holding_a_users_file(tmp_path, where):
    _sequence(tmp_path / "seq", 2)
    _sequence(tmp_path / "seq", 3)  # its own output is replaced
    (tmp_path / "seq" / where).write_text("the user's")
    before = tree_digest(tmp_path)
    with pytest.raises(InputError, match=f"holds {where}, which probdet did not write"):
        _sequence(tmp_path / "seq", 2)
    assert tree_digest(tmp_path) == before and sorted(p.name for p in tmp_path.iterdir()) == ["seq"]


def test_ctrl_c_while_the_gif_file_is_made_leaves_no_partial_file(box, capsys, monkeypatch):
    b = box("run")
    argv = ["partner", b / "run", "--method", "paper", "--output", b / "p.csv", "--animate", b / "a.gif"]
    assert run_cli(capsys, argv)[0] == 0
    before = tree_digest(b)
    real = tempfile.mkstemp

    def mkstemp(*a, **k):  # Ctrl-C the moment the temporary file exists
        out = real(*a, **k)
        if str(k.get("suffix", "")).endswith(".gif"):
            os.kill(os.getpid(), signal.SIGINT)
        return out

    monkeypatch.setattr(tempfile, "mkstemp", mkstemp)
    code, err = run_cli(capsys, argv)
    assert code == 130, err
    assert tree_digest(b) == before and sorted(p.name for p in b.iterdir()) == ["a.gif", "p.csv", "run"]


@pytest.mark.parametrize("ros", [1, 2])
def test_the_bag_writer_replaces_only_a_bag(tmp_path, ros):
    pytest.importorskip("rosbags")
    from probdet.io.rosbag import write_bag

    img = np.zeros((8, 8, 3), np.uint8)
    data = {"images": [(10**9, img), (2 * 10**9, img)], "odometry": [(10**9, np.zeros(3)), (2 * 10**9, np.zeros(3))]}
    name = "run.bag" if ros == 1 else "run"
    (tmp_path / f"{name}.partial").mkdir()  # a sibling of the old staging name, the user's
    (tmp_path / f"{name}.partial" / "mine.txt").write_text("the user's")
    if ros == 1:
        (tmp_path / "mine.bag").write_text("not a bag")
    else:
        (tmp_path / "mine.bag").mkdir()
        (tmp_path / "mine.bag" / "notes.txt").write_text("the user's")
    before = tree_digest(tmp_path)
    with pytest.raises(InputError, match="refusing to replace it"):
        write_bag(tmp_path / "mine.bag", ros=ros, **data)
    assert tree_digest(tmp_path) == before
    first = write_bag(tmp_path / name, ros=ros, **data)
    assert write_bag(tmp_path / name, ros=ros, **data) == first  # its own earlier bag: replaced
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(["mine.bag", name, f"{name}.partial"])
    assert tree_digest(tmp_path / f"{name}.partial") == {"mine.txt": before[f"{name}.partial/mine.txt"]}


def test_one_output_inside_another_is_refused_before_any_work(box, capsys):
    b = box("seq")
    before = tree_digest(b)
    refused(
        capsys,
        ["simulate", "p2", "--seed", "0", "--output", b / "so", "--preview", b / "so" / "frames" / "000000.png"],
        "the output of --preview lies inside that of --output",
    )
    refused(
        capsys,
        ["detect", b / "seq", "--method", "paper", "--output", b / "ov" / "000005.png", "--overlay", b / "ov"],
        "the output of --output lies inside that of --overlay",
    )
    assert tree_digest(b) == before and sorted(p.name for p in b.iterdir()) == ["seq"]


@pytest.mark.parametrize(
    "extra, expect",
    [
        (["--pattern", "3x2", "--square", "0.03"], "a board has 3 .. 100 inner corners a side, got 3x2"),
        (["--pattern", "7x6", "--square", "1e300"], "the square size must be in (0, 10] m"),
        (["--pattern", "7x6", "--square", "-1e300"], "the square size must be in (0, 10] m"),  # a value, not an option
        (["--pattern", "7x6", "--square", "-inf"], "the square size must be in (0, 10] m"),
        (["--pattern", "7x6", "--square", "0.03", "--floor-height", "1e300"], "option '--floor-height'"),
        (["--pattern", "7x6", "--square", "0.03", "--camera-output", "C"], "--camera-output needs --floor-height"),
        (
            ["--pattern", "7x6", "--square", "0.03", "--camera-output", "C", "--floor-height", "0.8"]
            + ["--mirror-c", "0.04"],
            "--camera-output needs the usable annulus",
        ),
        *(
            (
                ["--pattern", "7x6", "--square", "0.03", "--camera-output", "C", "--floor-height", "0.8"]
                + ["--annulus", "40", "200", "--mirror-c", c],
                expect_c,
            )
            for c, expect_c in [
                ("-0.01", "option '--mirror-c': the mirror's c"),
                ("nan", "option '--mirror-c': the mirror's c"),
                ("0.5", "option '--mirror-c': the camera's pinhole, 2 c = 1 m below"),
            ]
        ),
        (
            ["--pattern", "7x6", "--square", "0.03", "--camera-output", "C", "--floor-height", "0.05"]
            + ["--mirror", str(ROOT / "models" / "cameras" / "default.yaml")],
            "option '--mirror': the camera's pinhole, 2 c = 0.073 m below",
        ),
    ],
)
def test_calibrate_board_checks_its_options_before_it_writes(box, capsys, extra, expect):
    b = box("board.csv")
    (b / "view.png").write_bytes(cv2.imencode(".png", np.full((60, 80, 3), 128, np.uint8))[1].tobytes())
    extra = [str(b / "c.yaml") if a == "C" else a for a in extra]
    before = tree_digest(b)
    argv = ["calibrate-board", b / "view.png", *extra, "--output", b / "u.yaml", "--save-points", b / "sp.csv"]
    refused(capsys, argv, expect)
    assert tree_digest(b) == before


def test_save_points_writes_the_corners_read_with_points(box, capsys):
    """--save-points with --points writes the views it calibrated from, which read back the same."""
    from probdet.io.board_points import read_board_points

    b = box("board.csv")
    argv = ["calibrate-board", "--points", b / "board.csv", "--image-size", "1024x768", "--output", b / "u.yaml"]
    assert run_cli(capsys, [*argv, "--save-points", b / "again.csv"])[0] == 0
    first, again = read_board_points(b / "board.csv"), read_board_points(b / "again.csv")
    assert len(again.views) == len(first.views) > 2
    for v, w in zip(first.views, again.views, strict=True):
        np.testing.assert_allclose(w.points_board, v.points_board, atol=1e-6)
        np.testing.assert_allclose(w.pixels_uv, v.pixels_uv, atol=1e-4)


def test_a_truncated_filestorage_file_is_refused_in_one_line(tmp_path, capsys):
    xml = tmp_path / "trunc.xml"
    xml.write_text('<?xml version="1.0"?>\n<opencv_storage>\n<imagePoints>\n  <_ type_id="opencv-matrix">\n    <rows>4')
    refused(capsys, ["calibrate-board", "--points", xml, "--output", tmp_path / "u.yaml"], "truncated or malformed")
    assert sorted(p.name for p in tmp_path.iterdir()) == ["trunc.xml"]


@pytest.mark.parametrize(
    "argv, expect",
    [
        (["detect", "SEQ", "--method", "paper", "--output", "OUT/d.csv", "--mp4"], "'--mp4': writes the overlay"),
        (["simulate", "calibration", "--output", "OUT/cal", "--preview", "OUT/p.png"], "it takes no --preview"),
        (["calibrate-board", "--points", "BOARD", "--output", "OUT/u.yaml", "--mirror-c", "0.03"], "--camera-output"),
    ],
)
def test_an_option_that_would_do_nothing_is_refused(box, capsys, argv, expect):
    b = box("seq", "board.csv")
    (b / "out").mkdir()
    argv = [str(b / "seq") if a == "SEQ" else str(b / "board.csv") if a == "BOARD" else a for a in argv]
    argv = [a.replace("OUT", str(b / "out")) for a in argv]
    refused(capsys, argv, expect)
    assert list((b / "out").iterdir()) == []


@pytest.mark.parametrize("flag", ["--fresh", "--resimulate"])
def test_compare_no_run_refuses_to_recompute(box, capsys, flag):
    """--no-run runs nothing; with --fresh it tabulated every finished cell as pending. The pair is refused
    before anything is written."""
    b = box("exp.yaml")
    before = tree_digest(b)
    refused(capsys, ["compare", b / "exp.yaml", "--no-run", flag, "--results", b / "r"], f"cannot go with {flag}")
    assert tree_digest(b) == before and not (b / "r").exists()
