"""Board calibration on synthetic data: the unified model, its Jacobians, the initialisation, the
GTSAM fit and its standard deviations, view rejection, the correspondence files and the command.

(These need no real data; they sit beside the real-data tests of the same feature.)
"""

from __future__ import annotations

import math

import cv2
import gtsam
import numpy as np
import pytest

from probdet.calibration.board import BoardModel, BoardOptions, BoardView, calibrate_board
from probdet.calibration.board_camera import mirror_from_board
from probdet.calibration.board_init import gamma_from_lines, pose_from_bearings, refine_pose
from probdet.calibration.corners import BoardPattern, board_points
from probdet.calibration.omni import OmniIntrinsics, lift_to_sphere, project_omni, project_with_jacobians
from probdet.cli import main
from probdet.errors import InputError
from probdet.io.board_points import read_board_points, save_board_unified, write_board_csv
from probdet.io.camera_file import load_camera, load_unified

TRUE = OmniIntrinsics(
    xi=0.93, gamma_x=262.0, gamma_y=259.5, cx=515.2, cy=381.7, k1=-0.04, k2=0.01, p1=0.0008, p2=-0.0005
)


def _rot(axis: np.ndarray, angle: float) -> np.ndarray:
    axis = axis / np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + math.sin(angle) * K + (1 - math.cos(angle)) * K @ K


def _views(rng: np.random.Generator, k: OmniIntrinsics, n_views: int, noise_px: float) -> list[BoardView]:
    """7 x 6 boards all around a downward-looking catadioptric camera, some beyond its horizon (s_z < 0)."""
    P = board_points(BoardPattern(7, 6, 0.03))
    centre = P.mean(axis=0)
    views = []
    for i in range(n_views):
        az = 2 * math.pi * i / n_views + rng.uniform(-0.2, 0.2)
        elev = rng.uniform(-0.25, 0.9)  # angle below the camera's xy plane [rad]; < 0: behind
        dist = rng.uniform(0.35, 0.6)
        pos = dist * np.array([math.cos(az) * math.cos(elev), math.sin(az) * math.cos(elev), math.sin(elev)])
        # board facing the camera, with a random tilt and spin
        n = -pos / np.linalg.norm(pos)
        z = np.array([0.0, 0.0, 1.0])
        x = np.cross(z, n)
        x /= np.linalg.norm(x)
        R = np.column_stack([x, np.cross(n, x), n]) @ _rot(rng.normal(size=3), rng.uniform(0.1, 0.5))
        t = pos - R @ centre
        uv = project_omni(k, P @ R.T + t)
        assert np.all(np.isfinite(uv))
        views.append(BoardView(f"v{i}", P, uv + rng.normal(0.0, noise_px, uv.shape)))
    return views


# ------------------------------------------------------------------ the model
def test_projection_matches_gtsam_cal3unified_in_front_of_the_camera():
    rng = np.random.default_rng(11)
    p = rng.uniform([-1, -1, 0.2], [1, 1, 2], (50, 3))
    uv = project_omni(TRUE, p)
    k = TRUE
    cal = gtsam.Cal3Unified(k.gamma_x, k.gamma_y, 0.0, k.cx, k.cy, k.k1, k.k2, k.p1, k.p2, k.xi)
    ref = np.array([cal.uncalibrate(q[:2] / q[2]) for q in p])  # GTSAM's chain: pinhole, then sphere
    np.testing.assert_allclose(uv, ref, atol=1e-9)


def test_xi_one_is_the_stereographic_projection():
    """Parabolic mirror, no distortion: u = cx + gamma x / (z + |p|), i.e. stereographic."""
    rng = np.random.default_rng(12)
    p = rng.normal(size=(40, 3))
    p = p[p[:, 2] + np.linalg.norm(p, axis=1) > 1e-3]
    k = OmniIntrinsics(xi=1.0, gamma_x=300.0, gamma_y=300.0, cx=10.0, cy=-5.0)
    s = p / np.linalg.norm(p, axis=1, keepdims=True)
    theta = np.arccos(s[:, 2])
    r = 300.0 * np.tan(theta / 2.0)  # stereographic radius
    phi = np.arctan2(s[:, 1], s[:, 0])
    np.testing.assert_allclose(
        project_omni(k, p), np.column_stack([10 + r * np.cos(phi), -5 + r * np.sin(phi)]), atol=1e-8
    )


def test_jacobians_against_central_differences_also_behind_the_camera():
    rng = np.random.default_rng(13)
    p = np.column_stack([rng.uniform(-1, 1, (30, 2)), rng.uniform(-0.3, 1.0, 30)])  # some z < 0
    theta = TRUE.to_array()
    uv, d_dp, J = project_with_jacobians(theta, p)
    assert np.all(np.isfinite(uv))
    eps = 1e-6
    for i in range(3):
        dp = np.zeros(3)
        dp[i] = eps
        num = (project_with_jacobians(theta, p + dp)[0] - project_with_jacobians(theta, p - dp)[0]) / (2 * eps)
        np.testing.assert_allclose(d_dp[:, :, i], num, rtol=1e-6, atol=1e-4)
    for j in range(9):
        dt = np.zeros(9)
        dt[j] = eps * max(1.0, abs(theta[j]))
        num = (project_with_jacobians(theta + dt, p)[0] - project_with_jacobians(theta - dt, p)[0]) / (2 * dt[j])
        np.testing.assert_allclose(J[:, :, j], num, rtol=1e-6, atol=1e-4)


def test_points_the_model_cannot_image_are_nan():
    k = OmniIntrinsics(xi=0.8, gamma_x=300.0, gamma_y=300.0, cx=0.0, cy=0.0)
    uv = project_omni(k, np.array([[0.0, 0.0, -1.0], [0.3, 0.0, -1.0], [1.0, 0.0, 0.0]]))
    assert np.isnan(uv[0]).all() and np.isnan(uv[1]).all()  # s_z + xi <= 0
    assert np.isfinite(uv[2]).all()


def test_lift_inverts_the_projection_with_distortion():
    rng = np.random.default_rng(14)
    p = np.column_stack([rng.uniform(-1, 1, (100, 2)), rng.uniform(-0.2, 1.0, 100)])
    s = lift_to_sphere(TRUE, project_omni(TRUE, p))
    np.testing.assert_allclose(s, p / np.linalg.norm(p, axis=1, keepdims=True), atol=1e-8)


def test_pose_jacobian_follows_gtsam_retract():
    """The factor's d p_camera / d (omega, v) is first-order exact for gtsam.Pose3.retract."""
    from probdet.calibration.board_lm import _pose_jacobian

    rng = np.random.default_rng(15)
    pose = gtsam.Pose3(gtsam.Rot3(_rot(rng.normal(size=3), 0.7)), rng.normal(size=3))
    P = rng.normal(size=(5, 3))
    H = _pose_jacobian(pose.rotation().matrix(), P)
    for i in range(6):
        d = np.zeros(6)
        d[i] = 1e-6
        plus, minus = pose.retract(d), pose.retract(-d)
        num = (
            (P @ plus.rotation().matrix().T + plus.translation())
            - (P @ minus.rotation().matrix().T + minus.translation())
        ) / 2e-6
        np.testing.assert_allclose(H[:, :, i], num, atol=1e-6)


# ------------------------------------------------------------------ initialisation
def test_mei_line_estimate_is_exact_for_a_parabolic_mirror():
    k = OmniIntrinsics(xi=1.0, gamma_x=280.0, gamma_y=280.0, cx=600.0, cy=500.0)
    rng = np.random.default_rng(16)
    lines = []
    for _ in range(5):
        a, d = rng.normal(size=3), rng.normal(size=3)
        pts = a[None] + np.linspace(-0.5, 0.5, 8)[:, None] * d[None]
        lines.append(project_omni(k, pts))
    radial = project_omni(k, np.column_stack([np.linspace(0.1, 1, 6), np.zeros(6), np.ones(6)]))
    est = gamma_from_lines(lines + [radial], (600.0, 500.0))
    assert est.size == 5  # the radial line says nothing and is skipped
    np.testing.assert_allclose(est, 280.0, rtol=1e-8)


def test_planar_dlt_on_the_sphere_recovers_the_pose_beyond_the_horizon():
    rng = np.random.default_rng(17)
    P = board_points(BoardPattern(7, 6, 0.03))
    R = _rot(rng.normal(size=3), 1.1)
    t = np.array([0.3, -0.1, -0.15])  # board above the camera's xy plane: s_z < 0 for its points
    pc = P @ R.T + t
    assert np.all(pc[:, 2] < 0)
    g = pose_from_bearings(P, pc / np.linalg.norm(pc, axis=1, keepdims=True))
    assert g.ok
    np.testing.assert_allclose(g.R, R, atol=1e-9)
    np.testing.assert_allclose(g.t, t, atol=1e-9)
    bad = pose_from_bearings(P[:3], pc[:3])
    assert not bad.ok
    refined, rms = refine_pose(g, TRUE, P, project_omni(TRUE, pc))
    assert rms < 1e-6


# ------------------------------------------------------------------ the fit
@pytest.fixture(scope="module")
def synthetic():
    rng = np.random.default_rng(2024)
    return _views(rng, TRUE, 12, 0.3)


def test_fit_recovers_the_camera_within_its_standard_deviations(synthetic):
    res = calibrate_board(synthetic, model=BoardModel(distortion="full"), image_size=(1024, 768))
    assert not res.rejected
    z = (res.intrinsics.to_array() - TRUE.to_array()) / res.std.to_array()
    assert np.all(np.abs(z) < 4.0), dict(zip(("xi", "gx", "gy", "cx", "cy", "k1", "k2", "p1", "p2"), z, strict=True))
    # 0.3 px per axis: per-point RMS about 0.3 sqrt(2); the noise estimate finds 0.3
    assert res.rms_px == pytest.approx(0.3 * math.sqrt(2.0), rel=0.1)
    assert res.sigma_px == pytest.approx(0.3, rel=0.1)


def test_standard_deviations_are_honest():
    """Over 8 seeded problems, the five intrinsics' errors have mean z^2 near 1, and 3 sigma holds."""
    z = []
    for seed in range(8):
        rng = np.random.default_rng(500 + seed)
        k = OmniIntrinsics(xi=0.95, gamma_x=260.0, gamma_y=260.0, cx=512.0, cy=384.0)
        res = calibrate_board(_views(rng, k, 6, 0.5), model=BoardModel(), image_size=(1024, 768))
        z.append((res.intrinsics.to_array()[:5] - k.to_array()[:5]) / res.std.to_array()[:5])
    z = np.array(z)
    assert np.mean(z * z) == pytest.approx(1.0, abs=0.45)
    assert np.mean(np.abs(z) < 3.0) >= 0.95


def test_fixed_xi_and_single_focal_are_held(synthetic):
    res = calibrate_board(synthetic, model=BoardModel(xi=1.0, focal="single", distortion="radial"))
    k = res.intrinsics
    assert k.xi == 1.0 and k.gamma_x == k.gamma_y and k.p1 == 0.0 and k.p2 == 0.0
    assert res.std.xi == 0.0 and res.std.p1 == 0.0 and res.std.gamma_x == res.std.gamma_y > 0.0


def test_a_bad_view_is_rejected_with_its_reason_and_the_rest_refitted(synthetic):
    rng = np.random.default_rng(18)
    clean = calibrate_board(synthetic, model=BoardModel(distortion="full"), image_size=(1024, 768))
    shuffled = BoardView("shuffled", synthetic[0].points_board, synthetic[0].pixels_uv[rng.permutation(42)])
    noisy = BoardView("noisy", synthetic[1].points_board, synthetic[1].pixels_uv + rng.normal(0.0, 2.5, (42, 2)))
    res = calibrate_board(synthetic + [shuffled, noisy], model=BoardModel(distortion="full"), image_size=(1024, 768))
    reasons = {r.name: r.reason for r in res.rejected}
    assert set(reasons) == {"shuffled", "noisy"}
    assert "initialisation" in reasons["shuffled"]
    assert "reprojection RMS" in reasons["noisy"]
    np.testing.assert_allclose(res.intrinsics.to_array(), clean.intrinsics.to_array(), rtol=1e-6, atol=1e-8)


def test_too_few_views_refuse_naming_the_rejections(synthetic):
    rng = np.random.default_rng(21)
    junk = [
        BoardView(f"junk{i}", synthetic[i].points_board, synthetic[i].pixels_uv[rng.permutation(42)]) for i in range(3)
    ]
    with pytest.raises(InputError, match="usable view"):
        calibrate_board(synthetic[:2] + junk, options=BoardOptions(min_views=3))


def test_views_are_validated():
    with pytest.raises(InputError, match="planar"):
        BoardView("x", np.ones((4, 3)), np.zeros((4, 2)))
    with pytest.raises(InputError, match="shape"):
        BoardView("x", np.zeros((4, 3)), np.zeros((5, 2)))
    with pytest.raises(InputError, match="distortion"):
        BoardModel(distortion="strong")


# ------------------------------------------------------------------ files and the command
def test_csv_and_filestorage_readers(tmp_path, synthetic):
    write_board_csv(tmp_path / "pts.csv", synthetic[:3])
    back = read_board_points(tmp_path / "pts.csv")
    assert [v.name for v in back.views] == ["v0", "v1", "v2"] and back.image_size is None
    np.testing.assert_allclose(back.views[1].pixels_uv, synthetic[1].pixels_uv, atol=1e-4)
    # Mei's toolbox layout: comment line, 1-based and 0-based pixels, board in millimetres
    lines = ["# exported", "image,corner,u_col_1based,v_row_1based,u_col_0based,v_row_0based,X_board,Y_board,Z_board"]
    for v in synthetic[:2]:
        for k, (uv, P) in enumerate(zip(v.pixels_uv, v.points_board, strict=True)):
            lines.append(f"{v.name},{k},{uv[0] + 1},{uv[1] + 1},{uv[0]},{uv[1]},{P[0] * 1000},{P[1] * 1000},0")
    (tmp_path / "mei.csv").write_text("\n".join(lines) + "\n")
    mei = read_board_points(tmp_path / "mei.csv", square_m=0.03)
    np.testing.assert_allclose(mei.views[0].points_board, synthetic[0].points_board, atol=1e-9)
    np.testing.assert_allclose(mei.views[0].pixels_uv, synthetic[0].pixels_uv, atol=1e-6)
    (tmp_path / "bad.csv").write_text(lines[1] + "\nv0,0,1,1,0,0,0,0,5\n")
    with pytest.raises(InputError, match=r"bad.csv: row 2, column 'Z_board': board points must be planar"):
        read_board_points(tmp_path / "bad.csv")
    (tmp_path / "cols.csv").write_text("view,x,y\na,1,2\n")
    with pytest.raises(InputError, match="the header needs"):
        read_board_points(tmp_path / "cols.csv")
    fs = cv2.FileStorage(str(tmp_path / "pts.xml"), cv2.FILE_STORAGE_WRITE)
    fs.startWriteStruct("imagePoints", cv2.FileNode_SEQ)
    for v in synthetic[:3]:
        fs.write("", v.pixels_uv.reshape(-1, 1, 2))
    fs.endWriteStruct()
    fs.startWriteStruct("objectPoints", cv2.FileNode_SEQ)
    for v in synthetic[:3]:
        fs.write("", v.points_board.reshape(-1, 1, 3))
    fs.endWriteStruct()
    fs.startWriteStruct("imageSize", cv2.FileNode_SEQ)
    fs.write("", 1024)
    fs.write("", 768)
    fs.endWriteStruct()
    fs.release()
    xml = read_board_points(tmp_path / "pts.xml")
    assert xml.image_size == (1024, 768) and len(xml.views) == 3
    np.testing.assert_allclose(xml.views[2].pixels_uv, synthetic[2].pixels_uv, atol=1e-12)
    (tmp_path / "empty.xml").write_text('<?xml version="1.0"?>\n<opencv_storage>\n<a>1</a>\n</opencv_storage>\n')
    with pytest.raises(InputError, match="missing node 'imagePoints'"):
        read_board_points(tmp_path / "empty.xml")


def test_unified_file_round_trip_and_camera_file(tmp_path):
    rng = np.random.default_rng(19)
    k = OmniIntrinsics(xi=0.9, gamma_x=250.0, gamma_y=250.0, cx=512.0, cy=384.0)
    views = _views(rng, k, 8, 0.2)
    res = calibrate_board(views, model=BoardModel(focal="single"), image_size=(1024, 768))
    cam, fit = mirror_from_board(
        res, views, c=0.0365, floor_height_m=1.0, r_min_px=40.0, r_max_px=260.0, image_size=(1024, 768)
    )
    assert fit is res
    uc = cam.unified()
    assert uc.xi == pytest.approx(res.intrinsics.xi, rel=1e-12) and uc.gamma == pytest.approx(res.intrinsics.gamma_x)
    assert cam.h == pytest.approx(1.0)
    save_board_unified(res, tmp_path / "u.yaml", image_size=(1024, 768), floor=cam)
    back = load_unified(tmp_path / "u.yaml")
    assert back.unified().xi == pytest.approx(uc.xi, rel=1e-12) and back.f == pytest.approx(cam.f, rel=1e-12)
    # without the floor the file holds the intrinsics and says how to complete it
    save_board_unified(res, tmp_path / "bare.yaml")
    assert "c, Z, r_min_px, r_max_px are absent" in (tmp_path / "bare.yaml").read_text()
    with pytest.raises(InputError, match="missing required field"):
        load_unified(tmp_path / "bare.yaml")
    # a richer fit is refitted as the mirror model for the camera file
    rich = calibrate_board(views, model=BoardModel(distortion="radial"), image_size=(1024, 768))
    cam2, fit2 = mirror_from_board(rich, views, c=0.0365, floor_height_m=1.0, r_min_px=40.0, r_max_px=260.0)
    assert fit2.model.focal == "single" and fit2.model.distortion == "none"
    assert cam2.unified().xi == pytest.approx(fit2.intrinsics.xi)
    with pytest.raises(InputError, match="no hyperbolic mirror"):
        mirror_from_board(
            calibrate_board(views, model=BoardModel(xi=1.0)),
            views,
            c=0.0365,
            floor_height_m=1.0,
            r_min_px=40.0,
            r_max_px=260.0,
        )


def test_command_from_points(tmp_path, capsys):
    rng = np.random.default_rng(20)
    k = OmniIntrinsics(xi=0.92, gamma_x=255.0, gamma_y=255.0, cx=512.0, cy=384.0)
    views = _views(rng, k, 8, 0.2)
    write_board_csv(tmp_path / "pts.csv", views)
    out, cam = tmp_path / "u.yaml", tmp_path / "cam.yaml"
    rc = main(
        [
            "calibrate-board",
            "--points",
            str(tmp_path / "pts.csv"),
            "--image-size",
            "1024x768",
            "--output",
            str(out),
            "--floor-height",
            "0.9",
            "--mirror-c",
            "0.0365",
            "--annulus",
            "40",
            "260",
            "--camera-output",
            str(cam),
        ]
    )
    assert rc == 0
    text = capsys.readouterr().out
    assert "RMS" in text and "per view RMS" in text and "refitted with one focal length" in text
    camera = load_camera(cam)
    assert camera.h == pytest.approx(0.9) and camera.width == 1024
    assert camera.unified().xi == pytest.approx(0.92, abs=0.01)
    # the unified file holds the two-focal fit, so no floor fields: the camera file has them
    assert "fy:" in out.read_text() and "\nZ:" not in out.read_text()
    rc = main(
        ["calibrate-board", "--points", str(tmp_path / "pts.csv"), "--output", str(out), "--camera-output", str(cam)]
    )
    assert rc == 2
    assert "--camera-output needs --floor-height" in capsys.readouterr().err
    rc = main(["calibrate-board", "--output", str(out)])
    assert rc == 2
