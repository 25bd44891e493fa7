"""The paper and probabilistic classifiers on real texture: a robot turning in place.

Rotating a real omnidirectional picture about its mirror centre is exactly what the camera sees
when the robot turns in place, for any mirror: rotation about the axis commutes with every
radially symmetric projection, so the odometry (x, y fixed, theta = the turn) explains every
static point, and the camera model (nubot.plausible_camera) need not be the true mirror.
Then a patch of real texture is pasted and moved on its own: the positive case.
"""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from probdet.detectors.base import make_detector
from probdet.odometry import apply_eq12, relative_motion

FPS = 10.0
RATE_DEG_S = 20.0  # the robot turns counter-clockwise at 20 deg/s: 2 deg per frame


@pytest.fixture(scope="module")
def scenes(nubot):
    """Each picture with its mirror centre and camera: ROI.xml's for pic_save0, the disc's for pic_save1."""
    out = {}
    r = nubot.roi()
    for name in ("pic_save0", "pic_save1"):
        img = cv2.imread(str(nubot.NUBOT / f"{name}.bmp"))
        centre = (r.cx, r.cy) if name == "pic_save0" else nubot.disc_centre(img)[:2]
        out[name] = (img, centre, nubot.plausible_camera(*centre)[0])
    return out


def test_the_rotated_picture_is_eq12_of_a_counter_clockwise_turn(nubot, scenes):
    """cv2.getRotationMatrix2D(c, a) moves every floor pixel exactly where eq. 12 puts a static
    point after the robot turned counter-clockwise by a (odometry theta 0 -> a)."""
    _, centre, cam = scenes["pic_save0"]
    a = np.radians(7.0)
    M = cv2.getRotationMatrix2D(centre, np.degrees(a), 1.0)
    rng = np.random.default_rng(9)
    ang, rad = rng.uniform(-np.pi, np.pi, 50), rng.uniform(cam.r_min_px + 1, 200.0, 50)
    uv = np.column_stack([centre[0] + rad * np.cos(ang), centre[1] + rad * np.sin(ang)])
    uv_rot = uv @ M[:, :2].T + M[:, 2]
    bearing = np.arctan2(uv[:, 1] - centre[1], uv[:, 0] - centre[0])
    bearing_rot = np.arctan2(uv_rot[:, 1] - centre[1], uv_rot[:, 0] - centre[0])
    np.testing.assert_allclose(np.angle(np.exp(1j * (bearing_rot - bearing))), -a, atol=1e-9)
    motion = relative_motion(np.zeros(3), np.array([0.0, 0.0, a]))
    pred = apply_eq12(cam.floor_point(uv).points_robot_m, motion)
    np.testing.assert_allclose(cam.floor_point(uv_rot).points_robot_m, pred, atol=1e-9)


def _static_fraction(nubot, scene, method: str, *, sign: float = 1.0) -> tuple[float, int]:
    img, centre, cam = scene
    setup = nubot.ScanSetup()
    frames, _ = nubot.rotation_sequence(img, centre, rate_deg_s=RATE_DEG_S, fps=FPS, n_frames=20, setup=setup)
    det = make_detector(method, cam, setup.detector_config(), free_space=setup.free_space)
    static = moving = 0
    for f in frames:
        det.step(type(f)(index=f.index, t=f.t, image=f.image, pose=f.pose * sign))
        static += int(np.sum(det.last.label == 0))
        moving += int(np.sum(det.last.label == 1))
    return static / max(static + moving, 1), static + moving


@pytest.mark.parametrize("picture", ["pic_save0", "pic_save1"])
@pytest.mark.parametrize("method", ["paper", "probabilistic"])
def test_turning_in_place_everything_is_static(nubot, scenes, picture, method):
    frac, n = _static_fraction(nubot, scenes[picture], method)
    assert n >= 1500  # thousands of classified boundary points over the 20 frames
    assert frac >= 0.99


def test_the_wrong_odometry_sign_is_caught(nubot, scenes):
    """Odometry telling a clockwise turn: the same pictures are then far from static."""
    frac, n = _static_fraction(nubot, scenes["pic_save1"], "paper", sign=-1.0)
    assert n >= 300 and frac < 0.5


@pytest.mark.parametrize(
    "path", [((380.0, 150.0), (-4.0, 0.0)), ((360.0, 330.0), (-3.0, -3.0))], ids=["across", "towards"]
)
@pytest.mark.parametrize("method", ["paper", "probabilistic"])
def test_a_pasted_moving_patch_is_found(nubot, scenes, method, path):
    """A 32 px patch of real texture (lab furniture from pic_save0's rim) moves across pic_save1's
    field at 4 px per frame (about 0.6-0.8 m/s on the floor) while the robot turns. It is found
    (a detection within 10 deg of its bearing) in at least 90% of the frames in which it lies in
    the usable annulus, from the fourth on (the paper compares frames 0.2 s apart)."""
    img, centre, cam = scenes["pic_save1"]
    src = scenes["pic_save0"][0]
    texture = src[420:452, 300:332].copy()
    setup = nubot.ScanSetup()
    frames, blob_uv = nubot.rotation_sequence(
        img, centre, rate_deg_s=RATE_DEG_S, fps=FPS, n_frames=24, setup=setup, blob=(texture, path[0], path[1])
    )
    det = make_detector(method, cam, setup.detector_config(), free_space=setup.free_space)
    counted = found = 0
    for f in frames:
        dets = det.step(f)
        r = np.hypot(*(blob_uv[f.index] - np.asarray(centre)))
        inside = cam.r_min_px + 8.0 <= r - 16.0 and r + 16.0 <= cam.r_max_px - 8.0
        if f.index < 4 or not inside:
            continue
        bearing = np.arctan2(blob_uv[f.index, 1] - centre[1], blob_uv[f.index, 0] - centre[0])
        counted += 1
        found += any(abs(np.angle(np.exp(1j * (d.bearing_rad - bearing)))) < np.radians(10.0) for d in dets)
    assert counted >= 14
    assert found / counted >= 0.9
