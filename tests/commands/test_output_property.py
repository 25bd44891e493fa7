"""Property: for every output of every writing command, a path of every class gives exit status 0
or 2 (one line on stderr, never a traceback) and leaves every file that was there unchanged.

Every (command, output) case is run against every class of path, with and without ``--force``
where the command has it: an explicit, deterministic grid (no sampling), so a class cannot be
missed on one run and covered on the next.

The commands and their outputs come from the registry (each command module's ``OUTPUTS``); a
command that declares an output without a case here, or writes without declaring it, fails
:func:`test_every_declared_output_has_a_case`.
"""

from __future__ import annotations

import importlib
import os
import tempfile
from pathlib import Path

import cv2
import numpy as np
import pytest

from probdet.cli import COMMANDS, build_parser

from .conftest import run_cli, sandbox_copy, tree_digest

OUT = "<OUT>"
CLASSES = (
    "input",
    "inside_new",
    "inside_existing",
    "link",
    "lookalike",
    "parent",
    "foreign_dir",
    "file",
    "unwritable",
    "fresh",
)
REFUSED = {"input", "inside_new", "inside_existing", "lookalike", "file", "unwritable"}
_EXPERIMENT = ["--jobs", "1", "--progress", "off"]
_BOARD_UNIFIED = ["calibrate-board", "--points", "board.csv", "--image-size", "1024x768"]
_BOARD = [*_BOARD_UNIFIED, "--floor-height", "0.9", "--mirror-c", "0.0365", "--annulus", "40", "250"]

# (command, output dest) -> (argv with OUT where the generated path goes (relative input names are
# in the sandbox), the inputs to copy, the inputs the command reads, the suffix of a fresh name)
CASES: dict[tuple[str, str], tuple[list[str], tuple[str, ...], tuple[str, ...], str]] = {
    ("simulate", "output"): (["simulate", "p2", "--duration", "0.1", "--output", OUT], (), (), ""),
    ("simulate", "preview"): (["simulate", "p2", "--preview", OUT, "--frames", "2", "--scale", "0.3"], (), (), ".png"),
    ("detect", "output"): (["detect", "seq", "--output", OUT, "--progress", "off"], ("seq",), ("seq",), ".csv"),
    ("detect", "overlay"): (
        ["detect", "seq", "--output", "det.csv", "--overlay", OUT, "--progress", "off"],
        ("seq",),
        ("seq",),
        "",
    ),
    ("partner", "output"): (["partner", "run", "--method", "paper", "--output", OUT], ("run",), ("run",), ".csv"),
    ("partner", "animate"): (
        ["partner", "run", "--method", "paper", "--output", "p.csv", "--animate", OUT],
        ("run",),
        ("run",),
        ".gif",
    ),
    ("run", "results"): (["run", "exp.yaml", "--results", OUT, *_EXPERIMENT], ("exp.yaml",), ("exp.yaml",), ""),
    ("compare", "results"): (
        ["compare", "exp.yaml", "--results", OUT, "--no-plots", *_EXPERIMENT],
        ("exp.yaml",),
        ("exp.yaml",),
        "",
    ),
    ("compare", "markdown"): (
        ["compare", "exp.yaml", "--results", "res", "--markdown", OUT, "--no-plots", *_EXPERIMENT],
        ("exp.yaml",),
        ("exp.yaml",),
        ".md",
    ),
    ("convert", "output"): (
        ["convert", "video.mkv", "--odometry", "odom.csv", "--camera", "cam.yaml", "--output", OUT],
        ("video.mkv", "odom.csv", "cam.yaml"),
        ("video.mkv", "odom.csv", "cam.yaml"),
        "",
    ),
    ("calibrate", "output"): (
        ["calibrate", "calib/points.csv", "--initial", "calib/camera.yaml", "--fix", "beta", "--output", OUT],
        ("calib",),
        ("calib/points.csv", "calib/camera.yaml"),
        ".yaml",
    ),
    ("calibrate-board", "output"): ([*_BOARD_UNIFIED, "--output", OUT], ("board.csv",), ("board.csv",), ".yaml"),
    ("calibrate-board", "camera_output"): (
        [*_BOARD, "--output", "u.yaml", "--camera-output", OUT],
        ("board.csv",),
        ("board.csv",),
        ".yaml",
    ),
    ("calibrate-board", "save_points"): (
        [*_BOARD_UNIFIED, "--output", "u.yaml", "--save-points", OUT],
        ("board.csv",),
        ("board.csv",),
        ".csv",
    ),
    ("birdseye", "output"): (
        ["birdseye", "calib/image.png", "--camera", "calib/camera.yaml", "--scale", "0.1", "--output", OUT],
        ("calib",),
        ("calib/image.png", "calib/camera.yaml"),
        ".png",
    ),
    ("camera", "output"): (["camera", "cam.yaml", "--output", OUT], ("cam.yaml",), ("cam.yaml",), ".yaml"),
    ("camera", "export_unified"): (
        ["camera", "cam.yaml", "--export-unified", OUT],
        ("cam.yaml",),
        ("cam.yaml",),
        ".yaml",
    ),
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
            pathlike = (
                a.type is Path
                or metavar.upper() in {"DIR", "FILE", "SEQ", "CONFIG", "IMAGE"}
                or any(metavar.lower().endswith(ext) for ext in (".csv", ".yaml", ".png", ".gif", ".md", ".mp4"))
            )
            if pathlike or not a.option_strings and a.dest != "help" and a.dest in ("sequence", "run", "input"):
                assert a.dest in known, f"{mod.NAME}: {a.dest!r} takes a path but is in neither INPUTS nor OUTPUTS"
        for dest in known:
            assert any(a.dest == dest for a in parser._actions), f"{mod.NAME}: declared {dest!r} is not an option"


def _unwritable(box: Path) -> Path:
    return box / "notes.txt" / "sub" / "out"  # a file where a folder should be


def _lookalike(box: Path, kind: str, suffix: str) -> Path:
    """A user's file or folder of the output's own kind that probdet did not write."""
    if kind == "root":  # a results folder whose experiment folder holds the user's summary.json
        (box / "look" / "tiny").mkdir(parents=True)
        (box / "look" / "tiny" / "summary.json").write_text('{"mine": true}')
        return box / "look"
    if kind == "dir":  # files of the names the command writes
        (box / "look").mkdir()
        for name in ("odometry.csv", "sequence.yaml", "000000.png", "image.png"):
            (box / "look" / name).write_text("the user's\n")
        return box / "look"
    out = box / f"look{suffix}"
    if suffix in (".png", ".jpg"):
        assert cv2.imwrite(str(out), np.full((8, 8, 3), 90, np.uint8))  # a photo
    elif suffix == ".gif":
        from PIL import Image

        Image.new("RGB", (4, 4)).save(out)
    elif suffix == ".yaml":  # a hand-made camera / unified-model file
        out.write_text("# my robot's camera\nformat: probdet-camera/1\nformat: probdet-unified/1\n")
    elif suffix == ".csv":
        out.write_text("frame,t,note\n0,0.0,mine\n")
    else:
        out.write_text("# my notes\n")
    return out


def _link(box: Path, inputs: list[Path], suffix: str) -> Path:
    """``L/../name`` where ``L`` is a symlink into an input: the OS resolves the symlink before ``..``."""
    (box / "work").mkdir()
    if not inputs:  # nothing read: the symlink leads into the user's folder instead
        (box / "foreign" / "sub").mkdir()
        os.symlink(box / "foreign" / "sub", box / "work" / "L")
        return box / "work" / "L" / ".." / f"new{suffix}"
    inp = inputs[0]
    if inp.is_dir():
        (inp / "sub").mkdir(exist_ok=True)
        os.symlink(inp / "sub", box / "work" / "L")
        return box / "work" / "L" / ".." / f"new{suffix}"  # inside the input directory
    (inp.parent / "sub").mkdir(exist_ok=True)
    os.symlink(inp.parent / "sub", box / "work" / "L")
    return box / "work" / "L" / ".." / inp.name  # the input file itself


def _output_path(cls: str, box: Path, inputs: list[Path], kind: str, suffix: str) -> Path:
    inp = inputs[0] if inputs else None
    if cls == "input":
        return inp
    if cls == "inside_new":
        return inp / f"new{suffix}"
    if cls == "inside_existing":
        if inp.is_dir():
            return sorted(p for p in inp.rglob("*") if p.is_file())[-1]
        return inp / f"new{suffix}"  # below a file: inside the input all the same
    if cls == "link":
        return _link(box, inputs, suffix)
    if cls == "lookalike":
        return _lookalike(box, kind, suffix)
    if cls == "parent":
        return inp.parent if inp is not None else box
    if cls == "foreign_dir":
        return box / "foreign"
    if cls == "file":
        return box / "notes.txt"
    if cls == "unwritable":
        return _unwritable(box)
    return box / "new" / f"out{suffix}"


def _has_force(command: str) -> bool:
    sub = next(a for a in build_parser()._actions if a.dest == "command")
    return any(a.dest == "force" for a in sub.choices[command]._actions)


def _kind(case: tuple[str, str]) -> str:
    mod = next(m for m in _modules() if m.NAME == case[0])
    return next(o.kind for o in mod.OUTPUTS if o.dest == case[1])


# --force changes what a directory (or root) output accepts, and only for paths that exist and are not inputs
_FORCED = ("link", "lookalike", "parent", "foreign_dir")
GRID = [
    (case, cls, force)
    for case in sorted(CASES)
    for cls in CLASSES
    for force in ((False, True) if _has_force(case[0]) and _kind(case) != "file" and cls in _FORCED else (False,))
]


@pytest.mark.parametrize(
    ("case", "cls", "force"),
    GRID,
    ids=lambda v: f"{v[0]}-{v[1]}" if isinstance(v, tuple) else ("force" if v is True else "" if v is False else v),
)
def test_output_paths_never_change_what_was_there(case, cls, force, pristine, capsys):
    argv_t, copy, reads, suffix = CASES[case]
    with tempfile.TemporaryDirectory() as tmp:
        box = sandbox_copy(pristine, Path(tmp) / "box", *copy)
        (box / "notes.txt").write_text("my notes, not a probdet result\n")
        (box / "foreign").mkdir()
        (box / "foreign" / "notes.txt").write_text("more notes\n")
        if not reads and cls in ("input", "inside_new", "inside_existing"):
            cls = "parent"  # a command without inputs: the folder it would write into is the box
        out = _output_path(cls, box, [box / r for r in reads], _kind(case), suffix)
        argv = [
            str(out) if a == OUT else (str(box / a) if (box / a.split("/")[0]).exists() and a in {*copy, *reads} else a)
            for a in argv_t
        ]
        argv = [str(box / a) if a in ("det.csv", "p.csv", "u.yaml", "res") else a for a in argv]
        if force:
            argv.append("--force")
        before = tree_digest(box)
        code, err = run_cli(capsys, argv)
        assert code in (0, 2), err
        assert "Traceback" not in err
        if code == 2:
            assert len(err.splitlines()) == 1, err
        if cls in REFUSED or (cls == "link" and reads):
            assert code == 2, f"{cls}: {out} was accepted"
        if cls == "fresh":
            assert code == 0, err
        after = tree_digest(box)
        changed = [p for p, h in before.items() if after.get(p) != h]
        assert not changed, f"{cls} {out}: changed {changed}"
        assert not [p for p in after if ".partial" in p or ".probdet-probe" in p]
