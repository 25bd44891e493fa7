"""Tests of probdet.camera.HyperbolicMirror (paper eq. 10) and its camera file."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose
from scipy.optimize import brentq

from probdet.camera import HyperbolicMirror, UnifiedCamera
from probdet.errors import InputError
from probdet.io.camera_file import load_camera, load_unified, save_camera, save_unified

REPO = Path(__file__).resolve().parents[1]
DEFAULT = REPO / "models" / "cameras" / "default.yaml"


@pytest.fixture(scope="module")
def cam() -> HyperbolicMirror:
    return load_camera(DEFAULT)


def _ring_points(cam: HyperbolicMirror, rng: np.random.Generator, n: int) -> np.ndarray:
    lo, hi = cam.floor_ring_m()
    R = rng.uniform(lo, hi, n)
    th = rng.uniform(-math.pi, math.pi, n)
    return np.stack([R * np.cos(th), R * np.sin(th)], axis=1) + cam.mount


# ------------------------------------------------------------------ independent reflection trace
def _trace_pixel(cam: HyperbolicMirror, point_mirror_m: np.ndarray) -> np.ndarray:
    """Pixel of one point by tracing the reflection off the mirror, independently of eq. 10.

    The mirror is the upper sheet of the hyperboloid Z^2 / b^2 - (X^2 + Y^2) / a^2 = 1 with
    a^2 = c^2 - b^2 (vertex at Z = b, foci at Z = +-c), the pinhole at (0, 0, -c) looks up with
    focal length f. By symmetry the mirror point lies in the vertical plane through the axis and
    the point; it is found as the root, over its radius s, of the cross product between the ray
    from the pinhole reflected about the surface normal and the direction to the point. The
    focus is never used, so this checks eq. 10's focal construction rather than repeating it.
    (With the semi-axes swapped, Z^2 / a^2 - R^2 / b^2 = 1, the same foci give pixels tens of px
    away from eq. 10: b is the semi-axis along the mirror axis.)
    """
    b, c, f = cam.b, cam.c, cam.f
    a = math.sqrt(c * c - b * b)
    X, Y, Zp = point_mirror_m
    rho, phi = math.hypot(X, Y), math.atan2(Y, X)

    def mirror(s: float) -> tuple[float, float]:
        return s, b * math.sqrt(1.0 + s * s / (a * a))

    def rays(s: float) -> tuple[np.ndarray, np.ndarray]:
        """Reflected ray and direction to the point at mirror radius s, in the (rho, Z) plane."""
        r, z = mirror(s)
        d = np.array([r, z + c]) / math.hypot(r, z + c)  # pinhole -> mirror
        n = np.array([-r / (a * a), z / (b * b)])  # gradient of the hyperboloid
        n /= np.linalg.norm(n)
        return d - 2.0 * (d @ n) * n, np.array([rho - r, Zp - z])

    def miss(s: float) -> float:
        o, to_point = rays(s)
        return float(o[0] * to_point[1] - o[1] * to_point[0])

    grid = np.geomspace(1e-7, 2.0, 400)
    vals = np.array([miss(s) for s in grid])
    flips = np.flatnonzero(np.sign(vals[:-1]) != np.sign(vals[1:]))
    assert len(flips) == 1, "the reflected ray must meet the point exactly once"
    i = int(flips[0])
    s = brentq(miss, grid[i], grid[i + 1], xtol=1e-16, rtol=1e-15, maxiter=200)
    o, to_point = rays(s)
    assert o @ to_point > 0.0, "the reflected ray must head toward the point, not away from it"
    r, z = mirror(s)
    x = f * r / (z + c)
    return np.array([cam.cx + x * math.cos(phi), cam.cy + x * math.sin(phi)])


def test_project_matches_reflection_trace_on_the_floor(cam: HyperbolicMirror) -> None:
    rng = np.random.default_rng(3125)
    pts = _ring_points(cam, rng, 40)
    uv = cam.project(pts)
    ref = np.array([_trace_pixel(cam, np.array([x, y, cam.Z])) for x, y in pts - cam.mount])
    assert_allclose(uv, ref, rtol=0, atol=1e-6)


def test_project_matches_reflection_trace_off_the_floor() -> None:
    cam = HyperbolicMirror(
        b=0.028, c=0.04, f=410.0, Z=-0.8, cx=300.5, cy=241.0, r_min_px=30.0, r_max_px=230.0, mount_x=0.1, mount_y=-0.05
    )
    rng = np.random.default_rng(77)
    n = 30
    elev = rng.uniform(math.radians(-80), math.radians(20), n)  # seen from the mirror focus
    dist = rng.uniform(0.3, 6.0, n)
    az = rng.uniform(-math.pi, math.pi, n)
    rel = np.stack(
        [dist * np.cos(elev) * np.cos(az), dist * np.cos(elev) * np.sin(az), cam.c + dist * np.sin(elev)], axis=1
    )
    pts = np.column_stack([rel[:, :2] + cam.mount, rel[:, 2]])
    ref = np.array([_trace_pixel(cam, p) for p in rel])
    assert_allclose(cam.project(pts), ref, rtol=0, atol=1e-6)


def test_axis_and_orientation(cam: HyperbolicMirror) -> None:
    uv = cam.project(np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]]) + cam.mount)
    assert_allclose(uv[0], [cam.cx, cam.cy], atol=1e-12)
    assert uv[1, 0] > cam.cx and abs(uv[1, 1] - cam.cy) < 1e-12  # forward: right
    assert uv[2, 1] > cam.cy and abs(uv[2, 0] - cam.cx) < 1e-12  # left: down


def test_points_beyond_the_asymptote_are_nan(cam: HyperbolicMirror) -> None:
    # straight above the mirror: no reflection reaches the camera
    uv = cam.project(np.array([[0.01, 0.0, 5.0], [2.0, 0.0, cam.Z]]))
    assert np.all(np.isnan(uv[0])) and np.all(np.isfinite(uv[1]))


# ------------------------------------------------------------------ inverse
@settings(max_examples=60, deadline=None)
@given(
    b=st.floats(0.01, 0.05),
    ratio=st.floats(1.1, 3.0),
    f=st.floats(150.0, 900.0),
    height=st.floats(0.3, 2.5),
    cx=st.floats(100.0, 400.0),
    cy=st.floats(100.0, 400.0),
    mx=st.floats(-0.3, 0.3),
    my=st.floats(-0.3, 0.3),
    u_r=st.floats(1e-9, 1.0 - 1e-9),
    u_t=st.floats(-math.pi, math.pi),
)
def test_floor_point_inverts_project(
    b: float, ratio: float, f: float, height: float, cx: float, cy: float, mx: float, my: float, u_r: float, u_t: float
) -> None:
    c = b * ratio
    probe = HyperbolicMirror(b=b, c=c, f=f, Z=-c - height, cx=cx, cy=cy, r_min_px=1.0, r_max_px=2.0)
    horizon = probe.unified().gamma / probe.unified().xi
    cam = probe.with_params(r_min_px=0.05 * horizon, r_max_px=0.95 * horizon, mount_x=mx, mount_y=my)
    lo, hi = cam.floor_ring_m()
    R = lo + u_r * (hi - lo)
    p = np.array([[R * math.cos(u_t) + mx, R * math.sin(u_t) + my]])
    back = cam.floor_point(cam.project(p))
    assert back.valid.all()
    assert_allclose(back.points_robot_m, p, rtol=0, atol=1e-9)


def test_floor_point_inverts_project_default_ring(cam: HyperbolicMirror) -> None:
    pts = _ring_points(cam, np.random.default_rng(11), 2000)
    back = cam.floor_point(cam.project(pts), strict=True)
    assert back.valid.all()
    assert_allclose(back.points_robot_m, pts, rtol=0, atol=1e-9)


def test_floor_point_reports_pixels_outside_the_annulus(cam: HyperbolicMirror) -> None:
    uv = np.array(
        [
            [cam.cx + 0.5 * cam.r_min_px, cam.cy],  # the robot's body
            [cam.cx, cam.cy + 0.5 * (cam.r_min_px + cam.r_max_px)],  # usable
            [cam.cx + cam.r_max_px + 1.0, cam.cy],  # the rim
            [np.nan, 3.0],
        ]
    )
    out = cam.floor_point(uv)
    assert out.valid.tolist() == [False, True, False, False]
    assert np.isnan(out.points_robot_m[~out.valid]).all()
    assert np.isfinite(out.points_robot_m[out.valid]).all()
    with pytest.raises(InputError, match="pixel 0 .* outside the usable annulus"):
        cam.floor_point(uv, strict=True)


# ------------------------------------------------------------------ Jacobian and resolution
def test_jacobian_matches_central_differences(cam: HyperbolicMirror) -> None:
    moved = cam.with_params(mount_x=0.05, mount_y=-0.02)
    for camera in (cam, moved):
        pts = _ring_points(camera, np.random.default_rng(5), 200)
        J = camera.jacobian(pts)
        eps = 1e-6
        Jfd = np.empty_like(J)
        for j in range(2):
            d = np.zeros(2)
            d[j] = eps
            Jfd[:, :, j] = (camera.project(pts + d) - camera.project(pts - d)) / (2 * eps)
        rel = np.linalg.norm(J - Jfd, axis=(1, 2)) / np.linalg.norm(J, axis=(1, 2))
        assert rel.max() < 1e-6


def test_metres_per_pixel_matches_differences_of_radius(cam: HyperbolicMirror) -> None:
    R = np.linspace(0.3, 4.5, 50)
    radial, tangential = cam.metres_per_pixel(R)
    eps = 1e-6
    dr_dR = (cam.radius_px(R + eps) - cam.radius_px(R - eps)) / (2 * eps)
    assert_allclose(radial, 1.0 / dr_dR, rtol=1e-7)
    assert_allclose(tangential, R / cam.radius_px(R), rtol=1e-12)
    # radius_px is the radius of the projected pixel, along any bearing
    uv = cam.project(np.stack([R * math.cos(0.7), R * math.sin(0.7)], 1) + cam.mount)
    assert_allclose(np.hypot(uv[:, 0] - cam.cx, uv[:, 1] - cam.cy), cam.radius_px(R), rtol=1e-12)
    # the paper's Section 4.3.2 problem: far points are coarse
    assert radial[-1] > 8 * radial[0]


def test_range_m_inverts_radius_px(cam: HyperbolicMirror) -> None:
    R = np.linspace(0.0, 20.0, 101)
    assert_allclose(cam.range_m(cam.radius_px(R)), R, rtol=1e-12, atol=1e-12)
    horizon = cam.unified().gamma / cam.unified().xi
    assert np.isnan(cam.range_m(np.array([horizon, horizon + 5.0]))).all()


# ------------------------------------------------------------------ shapes
@pytest.mark.parametrize("n", [0, 1, 17])
def test_shapes(cam: HyperbolicMirror, n: int) -> None:
    pts = _ring_points(cam, np.random.default_rng(n), n)
    uv = cam.project(pts)
    assert uv.shape == (n, 2)
    assert cam.project(np.column_stack([pts, np.full(n, -0.2)])).shape == (n, 2)
    fp = cam.floor_point(uv)
    assert fp.points_robot_m.shape == (n, 2) and fp.valid.shape == (n,)
    assert fp.valid.dtype == bool
    assert cam.jacobian(pts).shape == (n, 2, 2)
    radial, tangential = cam.metres_per_pixel(np.ones((n, 3)))
    assert radial.shape == tangential.shape == (n, 3)


@pytest.mark.parametrize(
    "call, arg",
    [
        ("project", np.zeros((3, 4))),
        ("project", np.zeros(2)),
        ("floor_point", np.zeros((3, 3))),
        ("jacobian", np.zeros((2, 3))),
    ],
)
def test_wrong_shapes_are_refused(cam: HyperbolicMirror, call: str, arg: np.ndarray) -> None:
    with pytest.raises(InputError, match="shape"):
        getattr(cam, call)(arg)


# ------------------------------------------------------------------ camera file validation
def _write(tmp_path: Path, **changes: object) -> Path:
    data = yaml.safe_load(DEFAULT.read_text())
    for k, v in changes.items():
        if v is None:
            data.pop(k, None)
        else:
            data[k] = v
    path = tmp_path / "cam.yaml"
    path.write_text(yaml.safe_dump(data))
    return path


@pytest.mark.parametrize(
    "changes, field",
    [
        ({"c": 0.0234}, "c"),  # c == b
        ({"c": 0.02}, "c"),  # c < b
        ({"b": -0.01}, "b"),
        ({"f": 0.0}, "f"),
        ({"f": -320.0}, "f"),
        ({"Z": 0.5}, "Z"),  # floor above the mirror
        ({"Z": -0.02}, "Z"),  # floor between the mirror and the camera
        ({"r_min_px": 125.0, "r_max_px": 200.0}, "r_min_px"),  # annulus outside the 320x240 image
        ({"cx": 400.0}, "cx"),  # mirror axis outside the image
        ({"r_max_px": 10.0}, "r_max_px"),  # r_max <= r_min
        ({"f": "wide"}, "f"),
        ({"lens": "fisheye"}, "lens"),  # unknown field
        ({"format": "probdet-camera/2"}, "format"),  # unknown major version
        ({"format": None}, "format"),
        ({"model": "parabolic"}, "model"),
        ({"r_max_px": None}, "r_max_px"),  # missing
    ],
)
def test_impossible_cameras_are_refused(tmp_path: Path, changes: dict, field: str) -> None:
    path = _write(tmp_path, **changes)
    with pytest.raises(InputError) as info:
        load_camera(path)
    msg = str(info.value)
    assert str(path) in msg and f"field '{field}'" in msg
    assert "\n" not in msg


def test_camera_file_round_trip(tmp_path: Path, cam: HyperbolicMirror) -> None:
    other = cam.with_params(b=0.0251, Z=-1.0432, f=317.25, cx=161.5, mount_x=0.02, pixel_sigma=0.4)
    save_camera(other, tmp_path / "out.yaml", comment="fitted")
    assert load_camera(tmp_path / "out.yaml") == other
    assert (tmp_path / "out.yaml").read_text().startswith("# fitted\n")


# ------------------------------------------------------------------ unified model
def test_unified_model_equals_eq10_for_every_point(cam: HyperbolicMirror) -> None:
    """The unit-sphere model written out here (not camera.unified's code) gives eq. 10's pixels."""
    uc = cam.unified()
    b, c = cam.b, cam.c
    assert uc.xi == pytest.approx(2 * b * c / (b * b + c * c), rel=1e-15)
    assert uc.gamma == pytest.approx(cam.f * (c * c - b * b) / (b * b + c * c), rel=1e-15)
    rng = np.random.default_rng(8)
    pts = np.column_stack([rng.uniform(-5, 5, (200, 2)), rng.uniform(-1.5, 0.0, 200)])
    rel = np.column_stack([pts[:, :2] - cam.mount, cam.c - pts[:, 2]])  # unified frame, z down
    s = rel / np.linalg.norm(rel, axis=1, keepdims=True)
    uv = np.column_stack(
        [uc.cx + uc.gamma * s[:, 0] / (s[:, 2] + uc.xi), uc.cy + uc.gamma * s[:, 1] / (s[:, 2] + uc.xi)]
    )
    assert_allclose(cam.project(pts), uv, rtol=0, atol=1e-9)


def test_unified_model_matches_gtsam_cal3unified(cam: HyperbolicMirror) -> None:
    gtsam = pytest.importorskip("gtsam")
    uc = cam.unified()
    K = gtsam.Cal3Unified(uc.gamma, uc.gamma, 0.0, uc.cx, uc.cy, 0.0, 0.0, 0.0, 0.0, uc.xi)
    pts = _ring_points(cam, np.random.default_rng(9), 25)
    rel = pts - cam.mount
    ref = np.array([K.uncalibrate(np.array([x / cam.h, y / cam.h])) for x, y in rel])
    assert_allclose(cam.project(pts), ref, rtol=0, atol=1e-9)


def test_from_unified_round_trip(cam: HyperbolicMirror) -> None:
    back = HyperbolicMirror.from_unified(
        cam.unified(),
        c=cam.c,
        Z=cam.Z,
        r_min_px=cam.r_min_px,
        r_max_px=cam.r_max_px,
        width=cam.width,
        height=cam.height,
    )
    for name in ("b", "c", "f", "Z", "cx", "cy"):
        assert getattr(back, name) == pytest.approx(getattr(cam, name), rel=1e-13)
    with pytest.raises(InputError, match="xi"):
        HyperbolicMirror.from_unified(
            UnifiedCamera(xi=1.2, gamma=100.0, cx=1.0, cy=1.0), c=0.03, Z=-1.0, r_min_px=1.0, r_max_px=50.0
        )


def test_unified_file_round_trip(tmp_path: Path, cam: HyperbolicMirror) -> None:
    other = cam.with_params(b=0.0251, Z=-1.0432, f=317.25, cx=161.5, mount_y=0.03)
    path = tmp_path / "unified.yaml"
    save_unified(other, path)
    text = yaml.safe_load(path.read_text())
    uc = other.unified()
    assert text["xi"] == pytest.approx(uc.xi, rel=1e-12)
    assert text["fx"] == text["fy"] == pytest.approx(uc.gamma, rel=1e-12)
    back = load_unified(path)
    pts = _ring_points(other, np.random.default_rng(2), 50)
    assert_allclose(back.project(pts), other.project(pts), rtol=0, atol=1e-9)
    for name in ("b", "c", "f", "Z", "cx", "cy", "r_min_px", "r_max_px", "mount_y"):
        assert getattr(back, name) == pytest.approx(getattr(other, name), rel=1e-9)
    # load_camera reads either file when asked to
    assert load_camera(path, allow_unified=True) == back


@pytest.mark.parametrize(
    "changes, field",
    [
        ({"fy": 100.0}, "fy"),  # fx != fy: not one focal length
        ({"xi": 1.0}, "xi"),  # parabolic, not hyperbolic
        ({"skew": 0.5}, "skew"),
        ({"distortion": [0.1, 0.0, 0.0, 0.0]}, "distortion"),
        ({"format": "probdet-unified/3"}, "format"),
        ({"colour": "red"}, "colour"),
        ({"c": None}, "c"),
    ],
)
def test_bad_unified_files_are_refused(tmp_path: Path, cam: HyperbolicMirror, changes: dict, field: str) -> None:
    path = tmp_path / "unified.yaml"
    save_unified(cam, path)
    data = yaml.safe_load(path.read_text())
    for k, v in changes.items():
        if v is None:
            data.pop(k)
        else:
            data[k] = v
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(InputError) as info:
        load_unified(path)
    assert str(path) in str(info.value) and f"field '{field}'" in str(info.value)


# ------------------------------------------------------------------ command line
def test_camera_command_converts_both_ways(
    tmp_path: Path, cam: HyperbolicMirror, capsys: pytest.CaptureFixture[str]
) -> None:
    from probdet.cli import main

    other = cam.with_params(b=0.0251, Z=-1.0432, f=317.25)
    save_camera(other, tmp_path / "cam.yaml")
    assert main(["camera", str(tmp_path / "cam.yaml"), "--export-unified", str(tmp_path / "u.yaml")]) == 0
    assert main(["camera", str(tmp_path / "u.yaml"), "--output", str(tmp_path / "back.yaml"), "--markdown"]) == 0
    out = capsys.readouterr().out
    assert f"xi = {other.unified().xi:.6f}" in out and "| range_m |" in out
    back = load_camera(tmp_path / "back.yaml")
    for name in ("b", "c", "f", "Z", "cx", "cy"):
        assert getattr(back, name) == pytest.approx(getattr(other, name), rel=1e-12)
    # a plain load_camera refuses the unified file, naming it
    with pytest.raises(InputError, match="u.yaml.*format"):
        load_camera(tmp_path / "u.yaml")


@pytest.mark.parametrize("bad", ["-1", "nan", "0", "inf"])
def test_camera_command_refuses_an_impossible_range(bad: str, capsys: pytest.CaptureFixture[str]) -> None:
    from probdet.cli import main

    assert main(["camera", str(DEFAULT), "--ranges", "1", bad]) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.count("\n") == 1
    assert f"option '--ranges': floor ranges must be finite and > 0 m, got {bad}" in captured.err


@pytest.mark.parametrize("command", ["camera", "calibrate", "birdseye"])
def test_help(command: str, capsys: pytest.CaptureFixture[str]) -> None:
    from probdet.cli import main

    with pytest.raises(SystemExit) as info:
        main([command, "--help"])
    assert info.value.code == 0
    assert "example" in capsys.readouterr().out


def test_mount_world_turns_the_mount_with_the_robot(cam: HyperbolicMirror) -> None:
    cam = dataclasses.replace(cam, mount_x=0.1, mount_y=-0.05)
    pose = np.array([2.0, -1.0, 0.7])
    # the mount, rotated by the heading as a floor point of the robot frame is, then moved to the robot
    R = np.array([[np.cos(0.7), -np.sin(0.7)], [np.sin(0.7), np.cos(0.7)]])
    assert np.allclose(cam.mount_world(pose), pose[:2] + R @ np.array([0.1, -0.05]), atol=1e-15)
    assert np.allclose(cam.mount_world(np.array([2.0, -1.0, 0.7 + np.pi])), pose[:2] - R @ np.array([0.1, -0.05]))
