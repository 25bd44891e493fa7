"""Small inputs for the output-guard tests, made once per session, and helpers to run a command.

Each test copies what it needs into its own folder (:func:`sandbox_copy`), so a command that
wrongly wrote into an input could not hide it from the next test.
"""

from __future__ import annotations

import hashlib
import math
import os
import shutil
from pathlib import Path

import cv2
import numpy as np
import pytest
import yaml

from probdet.cli import main

ROOT = Path(__file__).resolve().parents[2]
TINY_EXPERIMENT = {
    "format": "probdet-experiment/1",
    "name": "tiny",
    "scenarios": ["p2"],
    "methods": ["paper"],
    "seeds": [0],
    "duration_s": 0.2,
}


def run_cli(capsys, argv: list[str]) -> tuple[int, str]:
    """Run ``probdet ARGV`` in this process: (exit status, stderr stripped)."""
    code = main([str(a) for a in argv])
    return code, capsys.readouterr().err.strip()


def refused(capsys, argv: list[str], expect: str) -> str:
    """Assert ``probdet ARGV`` exits 2 with one line containing ``expect``; return that line."""
    code, err = run_cli(capsys, argv)
    assert code == 2, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err, err
    assert expect in err, err
    return err


def tree_digest(root: Path) -> dict[str, str]:
    """relative path -> sha1 of every file under ``root`` (symlinks by their target text)."""
    out = {}
    for dirpath, _, files in os.walk(root):
        for f in files:
            p = Path(dirpath) / f
            rel = str(p.relative_to(root))
            out[rel] = "link:" + os.readlink(p) if p.is_symlink() else hashlib.sha1(p.read_bytes()).hexdigest()
    return out


def _board_csv(path: Path) -> None:
    """A correspondence CSV of 8 synthetic 7x6 board views around a catadioptric camera."""
    from probdet.calibration.board import BoardView
    from probdet.calibration.corners import BoardPattern, board_points
    from probdet.calibration.omni import OmniIntrinsics, project_omni
    from probdet.io.board_points import write_board_csv

    rng = np.random.default_rng(20)
    k = OmniIntrinsics(xi=0.92, gamma_x=255.0, gamma_y=255.0, cx=512.0, cy=384.0)
    P = board_points(BoardPattern(7, 6, 0.03))
    views = []
    for i in range(8):
        az = 2 * math.pi * i / 8 + rng.uniform(-0.2, 0.2)
        elev, dist = rng.uniform(0.1, 0.9), rng.uniform(0.35, 0.6)
        pos = dist * np.array([math.cos(az) * math.cos(elev), math.sin(az) * math.cos(elev), math.sin(elev)])
        n = -pos / np.linalg.norm(pos)
        x = np.cross([0.0, 0.0, 1.0], n)
        x /= np.linalg.norm(x)
        R = np.column_stack([x, np.cross(n, x), n])
        uv = project_omni(k, (P - P.mean(axis=0)) @ R.T + pos)
        views.append(BoardView(f"v{i}", P, uv + rng.normal(0.0, 0.2, uv.shape)))
    write_board_csv(path, views)


def _shorten_interaction(run: Path, duration_s: float) -> None:
    """Keep the first ``duration_s`` of an interaction log (an animation of it renders quickly)."""
    meta = yaml.safe_load((run / "interaction.yaml").read_text())
    (run / "interaction.yaml").write_text(yaml.safe_dump({**meta, "duration_s": duration_s}, sort_keys=False))
    for name in ("events.csv", "people.csv", "labels.csv"):
        head, *rows = (run / name).read_text().splitlines()
        (run / name).write_text("\n".join([head, *(r for r in rows if float(r.split(",")[0]) <= duration_s)]) + "\n")


@pytest.fixture(scope="session")
def pristine(tmp_path_factory) -> Path:
    """Every input kind, made once: seq/ (9 frames), run/ (6 s of interaction), video.mkv + odom.csv,
    cam.yaml, calib/ (image.png, points.csv, camera.yaml), board.csv, exp.yaml."""
    base = tmp_path_factory.mktemp("pristine")
    assert main(["simulate", "p2", "--duration", "0.3", "--output", str(base / "seq")]) == 0
    assert main(["simulate", "interaction_default", "--output", str(base / "run")]) == 0
    _shorten_interaction(base / "run", 6.0)
    assert main(["simulate", "calibration", "--output", str(base / "calib")]) == 0
    shutil.copyfile(ROOT / "models" / "cameras" / "default.yaml", base / "cam.yaml")
    from probdet.io.sequence import read_sequence

    seq = read_sequence(base / "seq")
    images = [cv2.imread(str(p)) for p in seq.frame_paths]
    h, w = images[0].shape[:2]
    vw = cv2.VideoWriter(str(base / "video.mkv"), cv2.VideoWriter_fourcc(*"FFV1"), seq.fps, (w, h))
    for img in images:
        vw.write(img)
    vw.release()
    t = np.arange(-1, len(images) + 1) / seq.fps
    rows = "\n".join(f"{ti:.4f},{0.3 * ti:.5f},0.0,0.0" for ti in t)
    (base / "odom.csv").write_text("t,x,y,theta\n" + rows + "\n")
    _board_csv(base / "board.csv")
    (base / "exp.yaml").write_text(yaml.safe_dump(TINY_EXPERIMENT, sort_keys=False))
    return base


def sandbox_copy(pristine: Path, dest: Path, *names: str) -> Path:
    """Copy the named inputs of ``pristine`` into ``dest`` (a folder); return ``dest``."""
    dest.mkdir(parents=True, exist_ok=True)
    for n in names:
        src = pristine / n
        if src.is_dir():
            shutil.copytree(src, dest / n)
        else:
            shutil.copyfile(src, dest / n)
    return dest


@pytest.fixture
def box(pristine, tmp_path):
    """A function copying the named inputs into this test's folder; returns the folder."""
    return lambda *names: sandbox_copy(pristine, tmp_path, *names)
