"""The "previous" method of paper Table 2: panorama map, background motion, blobs, config."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from probdet.camera import HyperbolicMirror
from probdet.detectors.base import Frame, make_detector
from probdet.detectors.previous import PanoramaMap, PreviousDetector, PreviousParams, make_previous, panorama_map
from probdet.errors import InputError
from probdet.geometry import wrap_angle_rad
from probdet.sim.texture import grey_texture

CAM = HyperbolicMirror(
    b=0.0234, c=0.0365, f=320.0, Z=-1.0, cx=160.0, cy=120.0, r_min_px=20.0, r_max_px=115.0, width=320, height=240
)
PATCH_PX = 24


def _rotate(img: np.ndarray, deg: float) -> np.ndarray:
    """The whole picture rotated about the mirror axis (cv2.remap through warpAffine)."""
    rot = cv2.getRotationMatrix2D((CAM.cx, CAM.cy), deg, 1.0)
    return cv2.warpAffine(img, rot, (320, 240), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)


def _paste(img: np.ndarray, patch: np.ndarray, u: float, v: float) -> np.ndarray:
    out = img.copy()
    h, w = patch.shape
    u0, v0 = int(round(u - w / 2)), int(round(v - h / 2))
    out[v0 : v0 + h, u0 : u0 + w] = patch
    return out


def _bgr(grey: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(grey, cv2.COLOR_GRAY2BGR)


def _run(images: list[np.ndarray], params: PreviousParams | None = None) -> tuple[PreviousDetector, list]:
    """Frames at 30 fps; by default each is compared with the one before (interval_s = 0)."""
    det = PreviousDetector(CAM, params or PreviousParams(interval_s=0.0))
    out = [det.step(Frame(index=k, t=k / 30.0, image=_bgr(img), pose=np.zeros(3))) for k, img in enumerate(images)]
    return det, out


@pytest.fixture(scope="module")
def background() -> np.ndarray:
    return grey_texture(np.random.default_rng(3125), 240, 320, 4.0)


@pytest.fixture(scope="module")
def patch() -> np.ndarray:
    return grey_texture(np.random.default_rng(7), PATCH_PX, PATCH_PX, 3.0)


# ---------------------------------------------------------------- panorama map
def test_panorama_map_shape_and_axes() -> None:
    pm = panorama_map(CAM, PreviousParams())
    assert isinstance(pm, PanoramaMap)
    assert (pm.rows, pm.width, pm.pad) == (95, 720, 32)
    assert pm.map_u.shape == pm.map_v.shape == (95, 720 + 64)
    np.testing.assert_allclose(np.diff(pm.bearing_rad), 2 * np.pi / 720, atol=1e-12)
    assert pm.bearing_rad[0] == pytest.approx(-np.pi + np.pi / 720)
    # row 0 is the outer rim (upright panorama), the last row the inner edge of the annulus
    assert pm.radius_px[0] == pytest.approx(115.0 - 0.5) and pm.radius_px[-1] == pytest.approx(20.5)
    # the padded columns continue the bearing across the seam: the map repeats itself
    np.testing.assert_allclose(pm.map_u[:, :32], pm.map_u[:, 720:752], atol=1e-3)
    np.testing.assert_allclose(pm.map_v[:, -32:], pm.map_v[:, 32:64], atol=1e-3)


@pytest.mark.parametrize(
    "bearing_deg, radius_px", [(0.0, 50.0), (90.0, 30.0), (-90.0, 100.0), (135.0, 70.0), (-179.0, 112.0)]
)
def test_pixel_at_known_bearing_and_radius_lands_on_its_column_and_row(bearing_deg: float, radius_px: float) -> None:
    pm = panorama_map(CAM, PreviousParams())
    th = math.radians(bearing_deg)
    uv = np.array([[CAM.cx + radius_px * math.cos(th), CAM.cy + radius_px * math.sin(th)]])
    col, row = pm.to_panorama(uv)[0]
    assert col == pytest.approx((bearing_deg + 180.0) / 0.5 - 0.5, abs=1e-9)  # 0.5 deg per column
    assert row == pytest.approx((115.0 - radius_px) * 95 / 95.0 - 0.5, abs=1e-9)
    np.testing.assert_allclose(pm.to_image(np.array([[col, row]])), uv, atol=1e-9)
    # the grid itself samples that pixel at that column and row (padded columns shift by pad)
    j, i = int(round(col)), int(round(row))
    np.testing.assert_allclose(
        [pm.map_u[i, j + pm.pad], pm.map_v[i, j + pm.pad]], pm.to_image(np.array([[j, i]]))[0], atol=1e-3
    )


def test_panorama_of_a_bright_spot_follows_formats_bearing_convention() -> None:
    # a spot below the centre in the picture is at bearing +90 deg (left, +Y) by FORMATS.md
    img = np.zeros((240, 320), np.uint8)
    cv2.circle(img, (160, 120 + 60), 3, 255, -1)
    det = PreviousDetector(CAM, PreviousParams())
    pano = det.panorama(_bgr(img))[:, 32 : 32 + 720]
    i, j = np.unravel_index(np.argmax(cv2.GaussianBlur(pano.astype(np.float32), (0, 0), 2.0)), pano.shape)
    assert float(det.pmap.bearing_rad[j]) == pytest.approx(math.pi / 2, abs=math.radians(1.5))
    assert float(det.pmap.radius_px[i]) == pytest.approx(60.0, abs=1.5)


def test_panorama_rows_follow_the_parameter_and_the_annulus() -> None:
    pm = panorama_map(CAM, PreviousParams(panorama_rows=40, panorama_width=360, seam_pad_cols=0))
    assert pm.map_u.shape == (40, 360)
    r = np.hypot(pm.map_u - CAM.cx, pm.map_v - CAM.cy)
    assert r.min() > CAM.r_min_px and r.max() < CAM.r_max_px


# ---------------------------------------------------------------- detection
@pytest.mark.parametrize("interval_s", [0.0, 0.1])
def test_first_frame_and_identical_frames_give_no_detections(background: np.ndarray, interval_s: float) -> None:
    det, out = _run([background] * 5, PreviousParams(interval_s=interval_s))
    assert out == [[]] * 5
    assert det.last_mask is not None and not det.last_mask.any()


def test_uniformly_rotating_background_gives_no_detections(background: np.ndarray) -> None:
    # 0.5 deg (one column) to 4 deg per frame, both ways: the background's motion is the same everywhere
    images = [_rotate(background, a) for a in (0.0, 0.5, 1.5, 3.5, 7.5, 3.5)]
    det, out = _run(images)
    assert all(d == [] for d in out)
    assert det.last_mask is not None and det.last_mask.sum() == 0
    # with no relative tolerance either: the flow's residual stays far below 1 px
    _, out = _run(images, PreviousParams(interval_s=0.0, residual_rel=0.0))
    assert all(d == [] for d in out)


@pytest.mark.parametrize("rot_deg", [0.5, 2.0, -3.0])
def test_background_of_a_rotation_is_the_rotation_in_columns(background: np.ndarray, rot_deg: float) -> None:
    # cv2 turns the picture counter-clockwise on screen for rot_deg > 0: content moves to bearing
    # - rot_deg (FORMATS.md: bearings run clockwise in the picture), so the flow from the current
    # panorama back to the earlier one is + rot_deg / 0.5 deg columns, and nothing moves in rows
    det = PreviousDetector(CAM, PreviousParams())
    earlier, pano = det.panorama(_bgr(background)), det.panorama(_bgr(_rotate(background, rot_deg)))
    flow = det.flow(pano, earlier)
    textured = det.texture(pano) > det.params.min_texture
    bg = det.background(flow, textured)
    np.testing.assert_allclose(bg[..., 0], rot_deg / 0.5, atol=0.1)  # 0.05 deg
    np.testing.assert_allclose(bg[..., 1], 0.0, atol=0.1)


@pytest.mark.parametrize("bearing_deg, rot_deg", [(60.0, 0.0), (60.0, 2.0), (-120.0, -3.0), (179.0, 1.0)])
def test_patch_moving_against_the_background_gives_one_detection_at_its_bearing(
    background: np.ndarray, patch: np.ndarray, bearing_deg: float, rot_deg: float
) -> None:
    th = math.radians(bearing_deg)
    r0, step_px = 70.0, 3.0  # the patch moves 3 px outward while the background rotates
    u0, v0 = CAM.cx + r0 * math.cos(th), CAM.cy + r0 * math.sin(th)
    frames = [
        _paste(background, patch, u0, v0),
        _paste(_rotate(background, rot_deg), patch, u0 + step_px * math.cos(th), v0 + step_px * math.sin(th)),
    ]
    _, out = _run(frames)
    assert out[0] == []
    assert len(out[1]) == 1  # the patch may straddle the +-180 deg seam: still one detection
    d = out[1][0]
    assert abs(float(wrap_angle_rad(d.bearing_rad - th))) < math.radians(10.0)
    assert d.score == 1.0
    assert math.hypot(d.x_m, d.y_m) == pytest.approx(d.range_m, rel=1e-9)
    # the foot point is the blob's row nearest the centre: about the patch's point nearest the
    # centre in the second frame, mapped to the floor
    centre = np.array([u0 + step_px * math.cos(th) - CAM.cx, v0 + step_px * math.sin(th) - CAM.cy])
    nearest = np.clip(0.0, centre - PATCH_PX / 2, centre + PATCH_PX / 2)
    r_inner = float(np.hypot(*nearest))
    lo, hi = CAM.range_m(np.array([r_inner - 3.0, r_inner + 3.0]))
    assert lo <= d.range_m <= hi


def test_farneback_flow_finds_the_same_patch(background: np.ndarray, patch: np.ndarray) -> None:
    th = math.radians(-45.0)
    u0, v0 = CAM.cx + 70.0 * math.cos(th), CAM.cy + 70.0 * math.sin(th)
    frames = [
        _paste(background, patch, u0, v0),
        _paste(_rotate(background, 1.0), patch, u0 + 3.0 * math.cos(th), v0 + 3.0 * math.sin(th)),
    ]
    _, out = _run(frames, PreviousParams(interval_s=0.0, flow_method="farneback"))
    assert len(out[1]) == 1
    assert abs(float(wrap_angle_rad(out[1][0].bearing_rad - th))) < math.radians(10.0)


def test_interval_compares_with_the_newest_frame_old_enough(background: np.ndarray, patch: np.ndarray) -> None:
    # the patch moves 1 px per frame at 30 fps: under a 1.5 px threshold frame to frame, but
    # 3 px against the frame 0.1 s earlier (three frames back)
    u0, v0 = 160.0 + 70.0, 120.0
    frames = [_paste(background, patch, u0 + k, v0) for k in range(6)]
    _, out0 = _run(frames, PreviousParams(interval_s=0.0, residual_px=1.5))
    _, out1 = _run(frames, PreviousParams(interval_s=0.1, residual_px=1.5))
    assert all(d == [] for d in out0)
    assert out1[:3] == [[], [], []]
    assert [len(d) for d in out1[3:]] == [1, 1, 1]
    assert abs(out1[5][0].bearing_rad) < math.radians(10.0)


def test_time_going_backwards_is_refused(background: np.ndarray) -> None:
    det = PreviousDetector(CAM, PreviousParams())
    det.step(Frame(index=0, t=1.0, image=_bgr(background), pose=np.zeros(3)))
    with pytest.raises(InputError, match="frame 1: time stamp 0.5"):
        det.step(Frame(index=1, t=0.5, image=_bgr(background), pose=np.zeros(3)))


def test_textureless_images_give_no_detections() -> None:
    flat = np.full((240, 320), 128, np.uint8)
    shifted = flat.copy()
    shifted[100:140, 200:240] = 130  # a faint, texture-free change
    _, out = _run([flat, shifted, flat])
    assert all(d == [] for d in out)


def test_image_size_change_is_refused(background: np.ndarray) -> None:
    det = PreviousDetector(CAM, PreviousParams())
    det.step(Frame(index=0, t=0.0, image=_bgr(background), pose=np.zeros(3)))
    with pytest.raises(InputError, match="frame 1: image shape"):
        det.step(Frame(index=1, t=0.03, image=_bgr(background[:200]), pose=np.zeros(3)))


def _flow_field(det: PreviousDetector, u_of_row_bearing, v: float) -> np.ndarray:
    pm = det.pmap
    shape = (pm.rows, pm.width + 2 * pm.pad)
    t = 2.0 * np.arange(pm.rows) / (pm.rows - 1) - 1.0  # the row normalised to [-1, 1]
    cols = np.arange(-pm.pad, pm.width + pm.pad)
    bearing = -np.pi + (cols + 0.5) * 2.0 * np.pi / pm.width
    flow = np.empty(shape + (2,), np.float32)
    flow[..., 0] = u_of_row_bearing(t[:, None], bearing[None, :])
    flow[..., 1] = v
    return flow


def test_background_follows_a_flow_growing_toward_the_robot_and_varying_with_bearing() -> None:
    # the near floor moves faster than the far floor (quadratic in the row here), and the
    # motion changes smoothly with bearing (a translation): the band model must follow both
    det = PreviousDetector(CAM, PreviousParams())
    flow = _flow_field(det, lambda t, b: (1.0 + 2.0 * t + 1.5 * t * t) * (0.5 + np.sin(b)), 0.25)
    bg = det.background(flow, np.ones(flow.shape[:2], bool))
    # a pure sinusoid in bearing is reproduced to (20 deg)^2 / 8 + (20 deg)^2 / 24 = 2 % of its
    # amplitude (band means, linear between band centres); the robust weights, which see the
    # change across a band as residual, may double that: within 6 % of each row's amplitude
    t = (2.0 * np.arange(det.pmap.rows) / (det.pmap.rows - 1) - 1.0)[:, None]
    amplitude = 1.5 * (1.0 + 2.0 * t + 1.5 * t * t)
    assert np.max(np.abs(bg[..., 0] - flow[..., 0]) / amplitude) < 0.06
    np.testing.assert_allclose(bg[..., 1], 0.25, atol=1e-3)
    # a constant per-row profile (a rotation seen over a floor) is exact
    flow = _flow_field(det, lambda t, b: 1.0 + 2.0 * t + 1.5 * t * t + 0.0 * b, 0.0)
    bg = det.background(flow, np.ones(flow.shape[:2], bool))
    np.testing.assert_allclose(bg[..., 0], flow[..., 0], atol=2e-3)


def test_background_ignores_a_minority_of_outliers() -> None:
    det = PreviousDetector(CAM, PreviousParams())
    rng = np.random.default_rng(11)
    flow = _flow_field(det, lambda t, b: 2.0 + 0.5 * t + 0.0 * b, -0.5)
    flow[..., 0] += rng.normal(0.0, 0.05, flow.shape[:2]).astype(np.float32)
    flow[10:60, 100:130] = (9.0, 4.0)  # a moving object covering most of the rows of its band
    bg = det.background(flow, np.ones(flow.shape[:2], bool))
    t = (2.0 * np.arange(det.pmap.rows) / (det.pmap.rows - 1) - 1.0)[:, None]
    np.testing.assert_allclose(bg[..., 0], np.broadcast_to(2.0 + 0.5 * t, bg.shape[:2]), atol=0.05)
    np.testing.assert_allclose(bg[..., 1], -0.5, atol=0.02)


def test_background_fills_bands_without_texture_from_their_neighbours() -> None:
    det = PreviousDetector(CAM, PreviousParams())
    flow = _flow_field(det, lambda t, b: 1.5 + 0.0 * t * b, 0.0)
    textured = np.ones(flow.shape[:2], bool)
    textured[:, 32 + 200 : 32 + 320] = False  # three bands (60 deg) without texture
    flow[:, 32 + 200 : 32 + 320] = 7.0  # their (unreliable) flow must not matter
    bg = det.background(flow, textured)
    np.testing.assert_allclose(bg[..., 0], 1.5, atol=1e-3)
    bg0 = det.background(flow, np.zeros(flow.shape[:2], bool))  # no texture anywhere: zero motion
    np.testing.assert_allclose(bg0, 0.0, atol=0.0)


def test_rows_next_to_the_robot_body_are_not_tested(background: np.ndarray, patch: np.ndarray) -> None:
    # a patch moving at the inner edge of the annulus: its motion reaches the untested rows
    u0, v0 = CAM.cx + 24.0, CAM.cy
    frames = [_paste(background, patch[:12, :10], u0, v0), _paste(background, patch[:12, :10], u0, v0 - 3.0)]
    det = PreviousDetector(CAM, PreviousParams(interval_s=0.0, inner_margin_px=0.0))
    for k, img in enumerate(frames):
        det.step(Frame(index=k, t=k / 30.0, image=_bgr(img), pose=np.zeros(3)))
    inner = det.pmap.radius_px < CAM.r_min_px + 4.0
    assert det.last_mask is not None and det.last_mask[inner].any()
    det = PreviousDetector(CAM, PreviousParams(interval_s=0.0))  # inner_margin_px = 4 by default
    for k, img in enumerate(frames):
        det.step(Frame(index=k, t=k / 30.0, image=_bgr(img), pose=np.zeros(3)))
    assert det.last_mask is not None and det.last_mask.any() and not det.last_mask[inner].any()


# ---------------------------------------------------------------- configuration
def test_registry_builds_the_detector_with_overrides() -> None:
    det = make_detector("previous", CAM, {"residual_px": 2, "flow_method": "farneback"}, free_space=None)
    assert isinstance(det, PreviousDetector)
    assert det.params.residual_px == 2.0 and isinstance(det.params.residual_px, float)
    assert det.params.flow_method == "farneback"


def test_unknown_parameter_lists_the_valid_ones() -> None:
    with pytest.raises(InputError, match=r"unknown parameter 'residual'; valid: .*group_deg.*residual_px"):
        make_previous(CAM, {"residual": 1.0}, free_space=None)


@pytest.mark.parametrize(
    "override, match",
    [
        ({"residual_px": "one"}, "residual_px"),
        ({"residual_px": 0.0}, "residual_px"),
        ({"group_deg": -1.0}, "group_deg"),
        ({"texture_block": 4}, "texture_block"),
        ({"flow_method": "lk"}, "flow_method"),
        ({"dis_preset": "slow"}, "dis_preset"),
        ({"panorama_width": 20}, "panorama_width"),
        ({"panorama_rows": 3}, "panorama_rows"),
        ({"interval_s": -0.1}, "interval_s"),
        ({"interval_s": "0.1"}, "interval_s"),
        ({"seam_pad_cols": 400}, "seam_pad_cols"),
        ({"background_bands": 2}, "background_bands"),
        ({"background_degree": 5}, "background_degree"),
        ({"background_tukey": 0}, "background_tukey"),
        ({"inner_margin_px": -1}, "inner_margin_px"),
        ({"min_blob_px": True}, "min_blob_px"),
    ],
)
def test_invalid_values_are_refused_naming_the_field(override: dict, match: str) -> None:
    with pytest.raises(InputError, match=match):
        make_previous(CAM, override, free_space=None)


def test_params_validate_on_direct_construction() -> None:
    with pytest.raises(InputError, match="field 'residual_rel'"):
        PreviousParams(residual_rel=-0.1)
    with pytest.raises(InputError, match="field 'min_texture'"):
        PreviousParams(min_texture=float("nan"))
