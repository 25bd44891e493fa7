"""Board calibration on real catadioptric data (data/real, outside the repository; skipped without it).

Targets (issue 9): the VMR correspondences to an RMS of at most 0.40 px with xi in [0.9, 1.05];
OpenCV omnidir's tutorial correspondences (omni_calib_data.xml) to at most 0.15 px; Mei's parabolic
images (xi = 1) to at most 0.45 px after automatic corner detection; each run twice gives the same
numbers. The reference values below come from OpenCV omnidir's own calibrate (opencv-contrib 5.1,
run on the same correspondences in a separate environment; docs/real-cameras.md says how).
"""

from __future__ import annotations

import numpy as np
import pytest

from probdet.calibration.board import BoardModel, BoardView, calibrate_board
from probdet.calibration.corners import BoardPattern, detect_corners
from probdet.cli import main
from probdet.io.board_points import read_board_points
from probdet.io.camera_file import load_camera
from probdet.io.images import read_image

# cv2.omnidir.calibrate, CALIB_FIX_SKEW and the distortion terms fixed to 0:
# (rms per point [px], xi, fx, fy, cx, cy)
OPENCV_VMR = (0.3573, 0.975103, 260.082, 259.463, 514.310, 382.789)
OPENCV_XML = (0.1184, 0.966595, 386.719, 385.746, 640.543, 480.517)


def _same(a, b) -> None:
    """Two calibrations of the same data agree bit for bit."""
    np.testing.assert_array_equal(a.intrinsics.to_array(), b.intrinsics.to_array())
    np.testing.assert_array_equal(a.std.to_array(), b.std.to_array())
    assert a.rms_px == b.rms_px
    assert [v.rms_px for v in a.views] == [v.rms_px for v in b.views]


def _check_against(res, ref) -> None:
    k = res.intrinsics
    np.testing.assert_allclose([res.rms_px, k.xi, k.gamma_x, k.gamma_y, k.cx, k.cy], ref, rtol=2e-4)


@pytest.fixture(scope="module")
def vmr(real):
    return read_board_points(real / "ocamcalib-samples" / "vmr" / "VMRImagePts_corners.csv", square_m=0.03)


def test_vmr_correspondences(vmr):
    first = calibrate_board(list(vmr.views), image_size=(1024, 768))
    again = calibrate_board(list(vmr.views), image_size=(1024, 768))
    _same(first, again)
    assert len(first.views) == 10 and not first.rejected
    assert first.rms_px <= 0.40
    assert 0.9 <= first.intrinsics.xi <= 1.05
    _check_against(first, OPENCV_VMR)
    # standard deviations: small against the values, and consistent with the per-view scatter
    assert first.std.xi < 0.002 and first.std.gamma_x < 1.0 and first.std.cx < 1.0
    # started from the corners' bounding box instead of the image centre: the same optimum
    blind = calibrate_board(list(vmr.views))
    np.testing.assert_allclose(blind.intrinsics.to_array(), first.intrinsics.to_array(), rtol=1e-6, atol=1e-6)


def test_omnidir_tutorial_correspondences(real):
    pts = read_board_points(real / "opencv-omnidir-gsoc" / "omni_calib_data.xml")
    assert pts.image_size == (1280, 960) and len(pts.views) == 21
    first = calibrate_board(list(pts.views), image_size=pts.image_size)
    again = calibrate_board(list(pts.views), image_size=pts.image_size)
    _same(first, again)
    assert first.rms_px <= 0.15
    _check_against(first, OPENCV_XML)


def test_bad_views_are_rejected_not_fatal(vmr):
    """A view with shuffled corners and one shifted by 80 px: set aside with reasons, the rest
    calibrates exactly as without them (OpenCV omnidir drops the first silently and keeps the second)."""
    rng = np.random.default_rng(7)
    v3 = vmr.views[3]
    shuffled = BoardView("shuffled", v3.points_board, v3.pixels_uv[rng.permutation(42)])
    shifted = BoardView("shifted", v3.points_board, v3.pixels_uv + 80.0)
    res = calibrate_board(list(vmr.views) + [shuffled, shifted], image_size=(1024, 768))
    reasons = {r.name: r.reason for r in res.rejected}
    assert set(reasons) == {"shuffled", "shifted"}
    assert reasons["shuffled"].startswith("initialisation failed")
    assert reasons["shifted"].startswith("reprojection RMS")
    clean = calibrate_board(list(vmr.views), image_size=(1024, 768))
    np.testing.assert_allclose(res.intrinsics.to_array(), clean.intrinsics.to_array(), rtol=1e-7, atol=1e-9)


@pytest.fixture(scope="module")
def mei_views(real):
    folder = real / "ocamcalib-samples" / "mei_parabolic"
    pattern = BoardPattern(8, 6, 0.042)
    found = [
        detect_corners(read_image(p, mode="gray"), pattern, name=p.name) for p in sorted(folder.glob("imgMei_*.jpg"))
    ]
    return found


def test_parabolic_images_after_automatic_detection(mei_views):
    assert len(mei_views) == 10
    assert all(r.view is not None for r in mei_views), [r.reason for r in mei_views if r.view is None]
    views = [r.view for r in mei_views]
    model = BoardModel(xi=1.0, distortion="radial")
    first = calibrate_board(views, model=model, image_size=(1280, 1024))
    again = calibrate_board(views, model=model, image_size=(1280, 1024))
    _same(first, again)
    assert first.rms_px <= 0.45
    assert first.intrinsics.xi == 1.0 and first.std.xi == 0.0
    # the data's reference fit (xi = 1, two radial terms): gamma about 298, centre about (642.9, 522.7)
    k = first.intrinsics
    assert abs(k.gamma_x - 298.0) < 3.0 and abs(k.gamma_y - 298.0) < 3.0
    assert abs(k.cx - 642.9) < 2.0 and abs(k.cy - 522.7) < 2.0
    # without distortion terms the lens is not modelled: the same corners fit several times worse
    plain = calibrate_board(views, model=BoardModel(xi=1.0), image_size=(1280, 1024))
    assert plain.rms_px > 2.0 * first.rms_px


def test_command_writes_the_detectors_camera(real, tmp_path, capsys):
    out, cam = tmp_path / "vmr_unified.yaml", tmp_path / "vmr_camera.yaml"
    rc = main(
        [
            "calibrate-board",
            "--points",
            str(real / "ocamcalib-samples" / "vmr" / "VMRImagePts_corners.csv"),
            "--square",
            "0.03",
            "--image-size",
            "1024x768",
            "--output",
            str(out),
            "--floor-height",
            "0.8",
            "--mirror-c",
            "0.0365",
            "--annulus",
            "60",
            "250",
            "--camera-output",
            str(cam),
        ]
    )
    assert rc == 0
    text = capsys.readouterr().out
    assert "RMS 0.357" in text
    camera = load_camera(cam)
    assert camera.h == pytest.approx(0.8) and (camera.width, camera.height) == (1024, 768)
    assert 0.9 < camera.unified().xi < 1.0
