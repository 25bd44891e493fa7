"""Calibration refuses degenerate input and reports the condition number of its normal equations."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from probdet.calibration import calibrate, floor_grid_points
from probdet.calibration.board import BoardModel, BoardView, calibrate_board
from probdet.calibration.corners import BoardPattern, board_points
from probdet.calibration.omni import OmniIntrinsics, project_omni
from probdet.calibration.result import normal_condition
from probdet.cli import main
from probdet.errors import InputError
from probdet.io.board_points import write_board_csv
from probdet.io.camera_file import load_camera

REPO = Path(__file__).resolve().parents[1]
DEFAULT = REPO / "models" / "cameras" / "default.yaml"
SAMPLE = REPO / "models" / "calibration" / "sample_points.csv"
TRUE = OmniIntrinsics(xi=0.9, gamma_x=300.0, gamma_y=300.0, cx=512.0, cy=384.0)


@pytest.fixture(scope="module")
def initial():
    return load_camera(DEFAULT)


# ---------------------------------------------------------------- floor points
def test_one_point_repeated_144_times_is_refused(tmp_path, capsys):
    lines = SAMPLE.read_text().splitlines()
    pts = tmp_path / "rep.csv"
    pts.write_text("\n".join([lines[0]] + [lines[1]] * 144) + "\n")
    assert main(["calibrate", str(pts), "--initial", str(DEFAULT)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(pts) in err and "4 distinct floor points, got 1 among 144" in err


@pytest.mark.parametrize("u, v", [(-3.0, 50.0), (50.0, 240.0), (319.6, 10.0), (1e6, 1e6)])
def test_a_pixel_outside_the_image_is_refused(tmp_path, capsys, initial, u, v):
    lines = SAMPLE.read_text().splitlines()
    x, y, _, _ = lines[5].split(",")
    lines[5] = f"{x},{y},{u},{v}"
    pts = tmp_path / "out.csv"
    pts.write_text("\n".join(lines) + "\n")
    assert (initial.width, initial.height) == (320, 240)
    assert main(["calibrate", str(pts), "--initial", str(DEFAULT)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and f"{pts}: row 6: pixel ({u:g}, {v:g}) is outside the image" in err, err


def test_three_distinct_points_among_many_and_collinear_points_are_refused(initial):
    grid = floor_grid_points(initial)
    three = np.repeat(grid[[0, 10, 20]], 10, axis=0)
    with pytest.raises(InputError, match="got 3 among 30"):
        calibrate(three, initial.project(three), initial)
    line = np.column_stack([np.linspace(0.5, 4.0, 30), 0.3 + 0.5 * np.linspace(0.5, 4.0, 30)])
    with pytest.raises(InputError, match="lie on one line"):
        calibrate(line, initial.project(line), initial)


@pytest.mark.parametrize("method", ["gtsam", "nelder-mead"])
def test_every_fit_reports_the_condition_number_of_its_normal_equations(initial, tmp_path, capsys, method):
    out = tmp_path / "cam.yaml"
    assert (
        main(
            [
                "calibrate",
                str(SAMPLE),
                "--initial",
                str(DEFAULT),
                "--method",
                method,
                "--fix",
                "beta",
                "--output",
                str(out),
            ]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert "condition number of J^T J" in text and "condition number of J^T J" in out.read_text()
    cols = np.loadtxt(SAMPLE, delimiter=",", skiprows=1)
    res = calibrate(cols[:, :2], cols[:, 2:], initial, method=method, fixed=("beta",))
    # independent: finite-difference Jacobian of the fitted camera's pixels over (h, f, cx, cy)
    from probdet.calibration.floor_model import FloorParameters

    theta = res.params.to_array()
    cols_j = []
    for k in range(1, 5):
        step = 1e-6 * max(1.0, abs(theta[k]))
        hi, lo = theta.copy(), theta.copy()
        hi[k] += step
        lo[k] -= step
        d = (
            FloorParameters.from_array(hi).camera(initial).project(cols[:, :2])
            - FloorParameters.from_array(lo).camera(initial).project(cols[:, :2])
        ) / (2 * step)
        cols_j.append(d.reshape(-1))
    J = np.column_stack(cols_j)
    Js = J / np.linalg.norm(J, axis=0)
    ref = np.linalg.cond(Js.T @ Js)
    assert res.condition == pytest.approx(ref, rel=1e-3)
    # with beta free the points barely separate it from h and f: far worse conditioned
    free = calibrate(cols[:, :2], cols[:, 2:], initial, method="gtsam")
    assert free.condition > 1000 * res.condition


def test_normal_condition_is_unit_free():
    rng = np.random.default_rng(4)
    J = rng.normal(size=(50, 3))
    assert normal_condition(J * [1.0, 1e3, 1e-4]) == pytest.approx(normal_condition(J), rel=1e-9)
    assert normal_condition(np.column_stack([J, np.zeros(50)])) == math.inf


# ---------------------------------------------------------------- board views
def _rot(axis: np.ndarray, angle: float) -> np.ndarray:
    axis = axis / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def _views(rng: np.random.Generator, n: int, noise_px: float = 0.2) -> list[BoardView]:
    """7 x 6 boards around a downward-looking catadioptric camera, facing it with a random tilt."""
    P = board_points(BoardPattern(7, 6, 0.03))
    centre = P.mean(axis=0)
    views = []
    for i in range(n):
        az = 2 * math.pi * i / n + rng.uniform(-0.2, 0.2)
        elev = rng.uniform(0.0, 0.9)
        pos = rng.uniform(0.35, 0.6) * np.array(
            [math.cos(az) * math.cos(elev), math.sin(az) * math.cos(elev), math.sin(elev)]
        )
        nrm = -pos / np.linalg.norm(pos)
        x = np.cross([0.0, 0.0, 1.0], nrm)
        x /= np.linalg.norm(x)
        R = np.column_stack([x, np.cross(nrm, x), nrm]) @ _rot(rng.normal(size=3), rng.uniform(0.1, 0.5))
        uv = project_omni(TRUE, P @ R.T + (pos - R @ centre))
        views.append(BoardView(f"v{i}", P, uv + rng.normal(0.0, noise_px, uv.shape)))
    return views


def test_six_copies_of_one_view_are_refused_naming_them(tmp_path, capsys):
    view = _views(np.random.default_rng(1), 1)[0]
    copies = [BoardView(f"img{i}.png", view.points_board, view.pixels_uv.copy()) for i in range(6)]
    with pytest.raises(InputError, match="view img1.png repeats view img0.png"):
        calibrate_board(copies)
    # near-identical (the same picture saved twice, 0.05 px apart) is a repeat too; order does not matter
    rng = np.random.default_rng(2)
    views = _views(rng, 6)
    twin = BoardView("twin", views[3].points_board[::-1], views[3].pixels_uv[::-1] + rng.normal(0, 0.02, (42, 2)))
    with pytest.raises(InputError, match="view twin repeats view v3"):
        calibrate_board(views + [twin])
    pts = tmp_path / "pts.csv"
    write_board_csv(pts, copies)
    assert main(["calibrate-board", "--points", str(pts), "--output", str(tmp_path / "u.yaml")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(pts) in err and "repeats view" in err
    assert not (tmp_path / "u.yaml").exists()


def test_views_that_cannot_fix_a_pose_are_refused():
    views = _views(np.random.default_rng(3), 5)
    row = BoardView("row", views[0].points_board[:7], views[0].pixels_uv[:7])  # one board row: collinear
    with pytest.raises(InputError, match="view row: its 7 corners lie on one board line"):
        calibrate_board(views + [row])
    few = BoardView(
        "few", np.repeat(views[1].points_board[:3], 4, axis=0), np.repeat(views[1].pixels_uv[:3], 4, axis=0)
    )
    with pytest.raises(InputError, match="view few: 3 distinct corners"):
        calibrate_board(views + [few])


def test_a_board_fit_reports_its_condition_number():
    views = _views(np.random.default_rng(5), 8)
    res = calibrate_board(views, model=BoardModel(focal="single"), image_size=(1024, 768))
    assert 1.0 < res.condition < 1e12 and "condition number of J^T J" in res.summary()
    assert res.intrinsics.xi == pytest.approx(TRUE.xi, abs=0.05)


def test_copies_of_enough_distinct_points_are_refused_and_repeated_observations_are_not(initial):
    # four points each copied 36 times pass the distinct-points check, but the copies are not
    # observations: they would shrink the standard deviations six times
    grid = floor_grid_points(initial)
    pts = grid[np.linspace(0, len(grid) - 1, 12).astype(int)]
    uv = initial.project(pts)
    copies = np.repeat(pts, 36, axis=0), np.repeat(uv, 36, axis=0)
    with pytest.raises(InputError, match="repeat another exactly"):
        calibrate(*copies, initial)
    # the same floor points observed twice, with different pixel noise, are two observations
    rng = np.random.default_rng(8)
    twice = np.vstack([pts, pts]), np.vstack([uv, uv]) + rng.normal(0.0, 0.5, (2 * len(pts), 2))
    assert calibrate(*twice, initial, fixed=("beta",)).rms_px < 1.0
