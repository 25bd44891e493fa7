import dataclasses

import numpy as np
import pytest

import probdet.detectors.probabilistic.detector as detector_mod
from probdet.detectors import Frame, make_detector
from probdet.detectors.gain import gain_matched, gain_sample
from probdet.detectors.probabilistic import ProbParams, floor_covariance
from probdet.detectors.probabilistic.noise import odometry_covariance, process_noise
from probdet.detectors.probabilistic.params import FLAT_KEYS, EgoScale
from probdet.detectors.probabilistic.tracks import at_rim, rim_tracker
from probdet.errors import InputError
from probdet.floor import FloorLight, FloorParams, FreeSpace
from probdet.odometry import apply_eq12
from probdet.params_from_mapping import params_to_mapping


def test_floor_covariance_matches_monte_carlo_through_the_mirror(camera):
    rng = np.random.default_rng(2024)
    for R_m in (0.6, 1.5, 3.0, 4.0):
        p = np.array([[R_m * np.cos(0.7), R_m * np.sin(0.7)]])
        uv = camera.project(p)
        cov = floor_covariance(camera, p, uv, pixel_sigma=0.3, radial_sigma_px=0.5)[0]
        rad = (uv[0] - [camera.cx, camera.cy]) / np.linalg.norm(uv[0] - [camera.cx, camera.cy])
        noise = rng.normal(0, 0.3, (40000, 2)) + rng.normal(0, 0.5, (40000, 1)) * rad
        samples = camera.floor_point(uv + noise).points_robot_m
        emp = np.cov(samples, rowvar=False)
        np.testing.assert_allclose(cov, emp, rtol=0.08, atol=1e-7)
    # far points are much less certain than near ones (the paper's Section 4.3.2)
    near, far = (
        floor_covariance(
            camera, np.array([[r, 0.0]]), camera.project(np.array([[r, 0.0]])), pixel_sigma=0.5, radial_sigma_px=0.0
        )[0]
        for r in (0.6, 4.0)
    )
    assert far[0, 0] > 30 * near[0, 0]


def _textured_scene(camera, rng):
    """A floor texture with a dark disc of obstacles around the robot, and an equivalent free-space."""
    h, w = 240, 320
    v, u = np.mgrid[0:h, 0:w]
    base = np.array([120, 130, 140], dtype=float)
    tex = rng.normal(0, 6, (h // 4 + 1, w // 4 + 1))
    tex = np.kron(tex, np.ones((4, 4)))[:h, :w]
    img = np.clip(base[None, None, :] + tex[..., None], 0, 255)
    r = np.hypot(u - camera.cx, v - camera.cy)
    ang = np.arctan2(v - camera.cy, u - camera.cx)
    wall = r > 85 + 10 * np.cos(4 * ang)
    img[wall] = np.array([40.0, 60.0, 160.0]) + tex[wall][:, None] * 2
    return img.astype(np.uint8)


def test_identical_frames_give_no_moving_points(camera):
    img = _textured_scene(camera, np.random.default_rng(5))
    det = make_detector("probabilistic", camera, {}, free_space=FreeSpace((-0.5, 0.5), (-0.5, 0.5)))
    for i in range(40):
        dets = det.step(Frame(i, i / 30.0, img, np.zeros(3)))
        assert dets == []
    assert (det.last.label == 1).sum() == 0
    assert (det.last.label == 0).sum() > 200  # the boundary is tracked and static


def test_time_must_increase_and_pose_be_finite(camera):
    img = _textured_scene(camera, np.random.default_rng(5))
    det = make_detector("probabilistic", camera, {}, free_space=FreeSpace((-0.5, 0.5), (-0.5, 0.5)))
    det.step(Frame(0, 0.0, img, np.zeros(3)))
    with pytest.raises(InputError, match="does not increase"):
        det.step(Frame(1, 0.0, img, np.zeros(3)))
    with pytest.raises(InputError, match="not finite"):
        det.step(Frame(1, 0.1, img, np.array([0.0, np.nan, 0.0])))


def test_parameters_are_validated():
    with pytest.raises(InputError, match="confidence"):
        ProbParams.from_mapping({"confidence": 1.5})
    with pytest.raises(InputError, match="unknown parameter 'odometry.trans'"):
        ProbParams.from_mapping({"odometry": {"trans": 0.1}})
    assert ProbParams.from_mapping({"lk": {"levels": 2}}).lk.levels == 2


def test_static_process_noise_is_drift_in_time_plus_a_fraction_of_the_image_motion(camera):
    """Q's position block for a static point: (static_jitter^2 dt + motion_jitter^2 |du|^2) J^-1 J^-T,
    with du the point's image motion under the odometry step, here taken by projecting the point
    before and after the step (a finite difference, not the Jacobian the detector uses)."""
    cfg = {"odometry_noise": False, "edge_slide": 0.0, "static_jitter_px": 0.2, "motion_jitter": 0.1}
    det = make_detector("probabilistic", camera, cfg, free_space=FreeSpace((-0.5, 0.5), (-0.5, 0.5)))
    pts = np.array([[0.8, 0.3], [2.0, -1.0], [-3.0, 0.5], [0.2, 3.5]])
    tensor = np.tile([1.0, 0.0, 1.0], (len(pts), 1))
    dt = 1 / 30
    J = camera.jacobian(pts)
    JJ = np.linalg.inv(J) @ np.linalg.inv(J).transpose(0, 2, 1)
    # small steps, so that the finite difference equals the linearisation to well under 1 %
    for motion in (np.zeros(3), np.array([0.003, 0.001, 0.0]), np.array([0.0, 0.0, 0.003])):
        Q = process_noise(camera, det.params, motion, dt, pts, tensor, S_odo=odometry_covariance(motion, det.params))
        du = camera.project(apply_eq12(pts, motion)) - camera.project(pts)
        want = (0.2**2 * dt + 0.1**2 * (du**2).sum(1))[:, None, None] * JJ
        for model in (0, 1):
            extra = 0.0 if model == 0 else 1.0**2 * dt**3 / 3.0 * np.eye(2)  # the walker's own noise
            np.testing.assert_allclose(Q[:, model, :2, :2], want + extra, rtol=2e-3)
    # a turn moves far points more in the image than the drift does: the motion term dominates
    turn, still = np.array([0.0, 0.0, 0.02]), np.zeros(3)
    Q_turn = process_noise(camera, det.params, turn, dt, pts, tensor, S_odo=odometry_covariance(turn, det.params))
    Q_still = process_noise(camera, det.params, still, dt, pts, tensor, S_odo=odometry_covariance(still, det.params))
    assert np.all(Q_turn[:, 0, 0, 0] + Q_turn[:, 0, 1, 1] > 2 * (Q_still[:, 0, 0, 0] + Q_still[:, 0, 1, 1]))


def test_motion_jitter_is_validated():
    with pytest.raises(InputError, match="motion_jitter"):
        ProbParams.from_mapping({"motion_jitter": -0.1})


def test_global_gain_is_estimated_robustly_and_matched(camera):
    """The previous tracking image is scaled by the median brightness ratio: a 15 % light change
    is recovered to 1 % while a tenth of the image also changes for other reasons."""
    rng = np.random.default_rng(11)
    det = make_detector("probabilistic", camera, {}, free_space=FreeSpace((-0.5, 0.5), (-0.5, 0.5)))
    g0 = det.front.tracking_image(_textured_scene(camera, rng))
    g1 = np.clip(np.rint(0.85 * g0.astype(float)), 0, 255).astype(np.uint8)
    g1[:24] = rng.integers(0, 255, (24, g1.shape[1]))  # something else changes too
    sample = gain_sample(camera, g0.shape)
    matched = gain_matched(g0, g1, sample)
    ratio = matched.reshape(-1)[sample].astype(float).sum() / g0.reshape(-1)[sample].astype(float).sum()
    assert abs(ratio - 0.85) < 0.01
    # no change: the previous image itself
    assert gain_matched(g0, g0.copy(), sample) is g0


def test_a_light_change_at_standstill_gives_no_moving_points(camera):
    img = _textured_scene(camera, np.random.default_rng(5)).astype(float)
    det = make_detector("probabilistic", camera, {}, free_space=FreeSpace((-0.5, 0.5), (-0.5, 0.5)))
    for i in range(30):
        gain = 1.0 - 0.3 * min(i / 15.0, 1.0)  # 2 % darker per frame for half a second
        frame = np.clip(np.rint(gain * img), 0, 255).astype(np.uint8)
        assert det.step(Frame(i, i / 30.0, frame, np.zeros(3))) == []
    assert (det.last.label == 1).sum() == 0


def test_rim_window_must_be_odd_and_smaller_than_the_main_window():
    for bad in (2, 8, 15, 17):
        with pytest.raises(InputError, match="rim_window_px"):
            ProbParams.from_mapping({"rim_window_px": bad})
    assert ProbParams.from_mapping({"rim_window_px": 0}).tracks.rim_window_px == 0


def test_rim_points_are_those_whose_main_window_would_cross_the_rim(camera):
    free = FreeSpace((-1.0, 1.0), (-1.0, 1.0))
    det = make_detector("probabilistic", camera, {}, free_space=free)
    half = (det.params.lk.window_px + 1) / 2
    ring = np.array([camera.r_max_px - half - 0.5, camera.r_max_px - half + 0.5])
    uv = np.stack([camera.cx + ring, np.full(2, camera.cy)], axis=1)
    assert at_rim(camera, uv, det.params).tolist() == [False, True]  # the main window would reach past the rim
    # the scan stops where the rim window, not the main one, would reach the rim
    assert det.front.rim_margin_px == (det.params.tracks.rim_window_px + 1) / 2
    # the rim window tracks without a pyramid, from the static prediction: a point there is far away
    rim_lk = rim_tracker(det.params)
    assert rim_lk.window_px == det.params.tracks.rim_window_px and rim_lk.levels == 0
    off = make_detector("probabilistic", camera, {"rim_window_px": 0}, free_space=free)
    assert not at_rim(camera, uv, off.params).any() and off.front.rim_margin_px == half


def test_redetect_rule_is_validated():
    with pytest.raises(InputError, match="redetect"):
        ProbParams.from_mapping({"redetect": "sometimes"})


def test_only_points_seeded_in_the_previous_frame_are_re_detected(tmp_path, monkeypatch):
    """With ``redetect: new`` the dynamic threshold acts on points whose position the boundary scan
    gave one frame ago; with ``all`` also on tracked ones (the check is not vacuous); ``off`` never."""
    from probdet.io.sequence import read_sequence
    from probdet.sim.scenarios import SCENARIOS

    # a walker met head-on: new points fail the gate there within the first 3 s
    seq = read_sequence(SCENARIOS["p1"](0, tmp_path / "s", duration_s=3.0))
    frames = [
        Frame(int(seq.odometry.frame[i]), float(seq.odometry.t[i]), seq.image(i), seq.odometry.pose[i])
        for i in range(len(seq))
    ]
    ages = {}
    original = detector_mod.redetect
    for rule in ("new", "all", "off"):
        det = make_detector("probabilistic", seq.camera, {"redetect": rule}, free_space=seq.free_space)
        seen = ages.setdefault(rule, [])

        def record(slots, *args, _seen=seen, _orig=original, _det=det, **kwargs):
            _seen.extend(_det.bank.state.age_s[slots])  # the bank as the frame found it
            return _orig(slots, *args, **kwargs)

        monkeypatch.setattr(detector_mod, "redetect", record)
        for f in frames:
            det.step(f)
    dt = float(np.median(np.diff(seq.odometry.t)))
    assert len(ages["new"]) > 0 and np.all(np.asarray(ages["new"]) == 0.0)  # seeded at the end of the last frame
    assert np.max(ages["all"]) > 3 * dt
    assert ages["off"] == []


def test_flat_keys_go_to_their_groups_and_come_back():
    params = ProbParams.from_mapping(
        {
            "confidence": 0.99,
            "max_age_s": 5.0,
            "redetect": "all",
            "group_m": 0.5,
            "pixel_sigma": 0.4,
            "edge_slide": 0.0,
            "odometry": {"trans_frac": 0.05},
        }
    )
    assert params.evidence.confidence == 0.99 and params.tracks.max_age_s == 5.0
    assert params.threshold.redetect == "all" and params.grouping.group_m == 0.5
    assert params.measurement.pixel_sigma == 0.4 and params.process.edge_slide == 0.0
    assert params.odometry.trans_frac == 0.05
    flat = params_to_mapping(params)  # what a resolved config records: the keys a config takes
    assert set(flat) == set(FLAT_KEYS) and flat["confidence"] == 0.99 and flat["odometry"]["trans_frac"] == 0.05
    assert ProbParams.from_mapping(flat) == params
    assert ProbParams.from_mapping({}) == ProbParams()
    # every parameter has one flat key (59), plus the odometry factors' and the floor light's groups
    assert (
        len(FLAT_KEYS)
        == len(set(FLAT_KEYS))
        == 59 + len(dataclasses.fields(EgoScale)) + len(dataclasses.fields(FloorLight))
    )
    assert ProbParams().tracks.centre_motion == "turn"
    assert ProbParams.from_mapping({"centre_motion": "off"}).tracks.centre_motion == "off"
    # a nested floor mapping updates the detector's floor defaults (the floor-motion test on), not FloorParams()'s
    floor = ProbParams.from_mapping({"floor": {"robust_h": 1.0}}).floor
    assert floor.robust_h == 1.0 and floor.motion_test == 0.999 and floor.motion_sample_step == 6 and floor.follow_gain
    assert ProbParams().floor.robust_h == 0.75 and FloorParams().robust_h == 1.0 and not FloorParams().follow_gain
    # a flat key updates the detector's default of its group too: the lit-floor test stays on under another shade_min
    assert ProbParams().light.lit_floor and not FloorLight().lit_floor
    assert ProbParams.from_mapping({"shade_min": 0.6}).light == FloorLight(lit_floor=True, shade_min=0.6)
    assert not ProbParams.from_mapping({"lit_floor": False}).light.lit_floor  # eq. 9 alone


def test_unknown_and_grouped_keys_are_refused_with_the_valid_ones():
    with pytest.raises(InputError, match=r"unknown parameter 'confidense'; valid: .*confidence.*max_age_s"):
        ProbParams.from_mapping({"confidense": 0.9})
    with pytest.raises(InputError, match="unknown parameter 'evidence'"):  # groups are not config keys
        ProbParams.from_mapping({"evidence": {"confidence": 0.9}})
    with pytest.raises(InputError, match="parameter 'lk' must be a mapping"):
        ProbParams.from_mapping({"lk": 3})
    with pytest.raises(InputError, match="parameter 'max_age_s' must be a number"):
        ProbParams.from_mapping({"max_age_s": "long"})


def test_a_step_leaves_the_previous_bank_untouched(camera):
    """Track states are values: each frame makes a new bank, and the old one's arrays keep their numbers."""
    img = _textured_scene(camera, np.random.default_rng(5))
    det = make_detector("probabilistic", camera, {}, free_space=FreeSpace((-0.5, 0.5), (-0.5, 0.5)))
    det.step(Frame(0, 0.0, img, np.zeros(3)))
    shifted = np.roll(img, 1, axis=1)  # the image moves a pixel: every track is updated
    for i in range(1, 4):
        before = det.bank
        copies = {k: getattr(before.state, k).copy() for k in ("x", "P", "mu", "pixels_uv", "age_s")}
        alive = before.alive.copy()
        det.step(Frame(i, i / 30.0, shifted if i % 2 else img, np.zeros(3)))
        assert det.bank is not before and det.bank.n_alive > 200
        for k, v in copies.items():
            np.testing.assert_array_equal(getattr(before.state, k), v)
        np.testing.assert_array_equal(before.alive, alive)
        assert not np.array_equal(det.bank.state.x[alive], copies["x"][alive])


def test_a_nested_mapping_updates_the_detectors_defaults_not_its_class_defaults():
    """ProbParams' Lucas-Kanade checks forward-backward over one level (LKParams' own default is -1): setting
    another key of ``lk:`` keeps that, and build_params does the same for any nested field's default."""

    from probdet.params_from_mapping import build_params
    from probdet.tracking import LKParams

    assert ProbParams().lk.fb_levels == 1 != LKParams().fb_levels
    p = ProbParams.from_mapping({"lk": {"window_px": 9}})
    assert p.lk.window_px == 9 and p.lk.fb_levels == 1
    assert ProbParams.from_mapping({"lk": {"fb_levels": 3}}).lk.fb_levels == 3

    @dataclasses.dataclass(frozen=True)
    class Outer:
        lk: LKParams = dataclasses.field(default_factory=lambda: LKParams(fb_levels=2))
        k: int = 1

    o = build_params(Outer, {"lk": {"levels": 1}})
    assert o.lk.levels == 1 and o.lk.fb_levels == 2 and o.k == 1
    assert build_params(Outer, {"k": 3}, base=Outer(lk=LKParams(levels=4))).lk.levels == 4
