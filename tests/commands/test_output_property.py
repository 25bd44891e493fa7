"""Property: for every output of every writing command, a generated path of any class gives exit
status 0 or 2 (one line on stderr, never a traceback) and leaves every file that was there unchanged.

The commands and their outputs come from the registry (each command module's ``OUTPUTS``); a
command that declares an output without a case here, or writes without declaring it, fails
:func:`test_every_declared_output_has_a_case`.
"""

from __future__ import annotations

import importlib
import os
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from probdet.cli import COMMANDS, build_parser

from .conftest import run_cli, sandbox_copy, tree_digest

OUT = "<OUT>"
CLASSES = ("input", "inside", "parent", "foreign_dir", "file", "unwritable", "fresh")
_EXPERIMENT = ["--jobs", "1", "--progress", "off"]
_BOARD = ["calibrate-board", "--points", "board.csv", "--image-size", "1024x768", "--floor-height", "0.9",
          "--mirror-c", "0.0365", "--annulus", "40", "250"]

# (command, output dest) -> (argv with OUT where the generated path goes (relative input names are
# in the sandbox), the inputs to copy, the inputs the command reads, the suffix of a fresh name)
CASES: dict[tuple[str, str], tuple[list[str], tuple[str, ...], tuple[str, ...], str]] = {
    ("simulate", "output"): (["simulate", "p2", "--duration", "0.1", "--output", OUT], (), (), ""),
    ("simulate", "preview"): (["simulate", "p2", "--preview", OUT, "--frames", "2", "--scale", "0.3"], (), (),
                              ".png"),
    ("detect", "output"): (["detect", "seq", "--output", OUT, "--progress", "off"], ("seq",), ("seq",), ".csv"),
    ("detect", "overlay"): (["detect", "seq", "--output", "det.csv", "--overlay", OUT, "--progress", "off"],
                            ("seq",), ("seq",), ""),
    ("partner", "output"): (["partner", "run", "--method", "paper", "--output", OUT], ("run",), ("run",), ".csv"),
    ("partner", "animate"): (["partner", "run", "--method", "paper", "--output", "p.csv", "--animate", OUT],
                             ("run",), ("run",), ".gif"),
    ("run", "results"): (["run", "exp.yaml", "--results", OUT, *_EXPERIMENT], ("exp.yaml",), ("exp.yaml",), ""),
    ("compare", "results"): (["compare", "exp.yaml", "--results", OUT, "--no-plots", *_EXPERIMENT],
                             ("exp.yaml",), ("exp.yaml",), ""),
    ("compare", "markdown"): (["compare", "exp.yaml", "--results", "res", "--markdown", OUT, "--no-plots",
                               *_EXPERIMENT], ("exp.yaml",), ("exp.yaml",), ".md"),
    ("convert", "output"): (["convert", "video.mkv", "--odometry", "odom.csv", "--camera", "cam.yaml", "--output",
                             OUT], ("video.mkv", "odom.csv", "cam.yaml"), ("video.mkv", "odom.csv", "cam.yaml"), ""),
    ("calibrate", "output"): (["calibrate", "calib/points.csv", "--initial", "calib/camera.yaml", "--fix", "beta",
                               "--output", OUT], ("calib",), ("calib/points.csv", "calib/camera.yaml"), ".yaml"),
    ("calibrate-board", "output"): ([*_BOARD, "--output", OUT], ("board.csv",), ("board.csv",), ".yaml"),
    ("calibrate-board", "camera_output"): ([*_BOARD, "--output", "u.yaml", "--camera-output", OUT],
                                           ("board.csv",), ("board.csv",), ".yaml"),
    ("calibrate-board", "save_points"): ([*_BOARD, "--output", "u.yaml", "--save-points", OUT],
                                         ("board.csv",), ("board.csv",), ".csv"),
    ("birdseye", "output"): (["birdseye", "calib/image.png", "--camera", "calib/camera.yaml", "--scale", "0.1",
                              "--output", OUT], ("calib",), ("calib/image.png", "calib/camera.yaml"), ".png"),
    ("camera", "output"): (["camera", "cam.yaml", "--output", OUT], ("cam.yaml",), ("cam.yaml",), ".yaml"),
    ("camera", "export_unified"): (["camera", "cam.yaml", "--export-unified", OUT], ("cam.yaml",), ("cam.yaml",),
                                   ".yaml"),
}


def _modules():
    return [importlib.import_module(f"probdet.commands.{m}") for m in COMMANDS]


def test_every_declared_output_has_a_case():
    declared = {(m.NAME, o.dest) for m in _modules() for o in m.OUTPUTS}
    assert declared == set(CASES)


def test_every_path_option_is_declared():
    """Every option that takes a path (type Path, or a file-like metavar) is an input or an output."""
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    for mod in _modules():
        parser = sub.choices[mod.NAME]
        known = set(mod.INPUTS) | {o.dest for o in mod.OUTPUTS}
        for a in parser._actions:
            metavar = a.metavar if isinstance(a.metavar, str) else ""
            pathlike = a.type is Path or metavar.upper() in {"DIR", "FILE", "SEQ", "CONFIG", "IMAGE"} or \
                any(metavar.lower().endswith(ext) for ext in (".csv", ".yaml", ".png", ".gif", ".md", ".mp4"))
            if pathlike or not a.option_strings and a.dest != "help" and a.dest in ("sequence", "run", "input"):
                assert a.dest in known, f"{mod.NAME}: {a.dest!r} takes a path but is in neither INPUTS nor OUTPUTS"
        for dest in known:
            assert any(a.dest == dest for a in parser._actions), f"{mod.NAME}: declared {dest!r} is not an option"


def _unwritable(box: Path, choice: int) -> Path:
    probe = Path("/sys/probdet-output-test")
    try:
        fd, name = tempfile.mkstemp(dir="/sys")
        os.close(fd)
        os.unlink(name)
        sys_writable = True
    except OSError:
        sys_writable = False
    if choice == 0 or sys_writable:
        return box / "notes.txt" / "sub" / "out"  # a file where a folder should be
    return probe / "out"  # a folder nobody may write in (even root)


def _output_path(cls: str, box: Path, inputs: list[Path], pick: int, suffix: str) -> Path:
    inp = inputs[pick % len(inputs)] if inputs else None
    if cls == "parent" and inp is None:
        return box
    if cls == "input":
        return inp
    if cls == "inside":
        if inp.is_dir():
            children = sorted(p for p in inp.rglob("*") if p.is_file())
            return children[pick % len(children)] if pick % 2 else inp / f"new{suffix}"
        return inp / f"new{suffix}"
    if cls == "parent":
        return inp.parent
    if cls == "foreign_dir":
        return box / "foreign"
    if cls == "file":
        return box / "notes.txt"
    if cls == "unwritable":
        return _unwritable(box, pick % 2)
    return box / "new" / f"out{suffix}"


def _has_force(command: str) -> bool:
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    return any(a.dest == "force" for a in sub.choices[command]._actions)


@pytest.mark.parametrize("case", sorted(CASES), ids=lambda c: f"{c[0]}-{c[1]}")
@settings(max_examples=4, deadline=None, database=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow])
@given(cls=st.sampled_from(CLASSES), pick=st.integers(0, 7), force=st.booleans())
def test_output_paths_never_change_what_was_there(case, cls, pick, force, pristine, capsys):
    argv_t, copy, reads, suffix = CASES[case]
    with tempfile.TemporaryDirectory() as tmp:
        box = sandbox_copy(pristine, Path(tmp) / "box", *copy)
        (box / "notes.txt").write_text("my notes, not a probdet result\n")
        (box / "foreign").mkdir()
        (box / "foreign" / "notes.txt").write_text("more notes\n")
        if not reads and cls in ("input", "inside"):
            cls = "parent"  # a command without inputs: the folder it would write into is the box
        out = _output_path(cls, box, [box / r for r in reads], pick, suffix)
        argv = [str(out) if a == OUT else (str(box / a) if (box / a.split("/")[0]).exists() and a in
                                           {*copy, *reads} else a) for a in argv_t]
        argv = [str(box / a) if a in ("det.csv", "p.csv", "u.yaml", "res") else a for a in argv]
        if force and _has_force(case[0]):
            argv.append("--force")
        before = tree_digest(box)
        code, err = run_cli(capsys, argv)
        assert code in (0, 2), err
        assert "Traceback" not in err
        if code == 2:
            assert len(err.splitlines()) == 1, err
        if cls in ("input", "inside", "file", "unwritable"):
            assert code == 2, f"{cls}: {out} was accepted"
        if cls == "fresh":
            assert code == 0, err
        after = tree_digest(box)
        changed = [p for p, h in before.items() if after.get(p) != h]
        assert not changed, f"{cls} {out}: changed {changed}"
        assert not [p for p in after if ".partial" in p or ".probdet-probe" in p]
