"""The online odometry factors (probdet.detectors.probabilistic.ego_scale) on synthetic static scenes.

The robot's true route is stepped through the differential-drive simulator with known wheel errors;
static floor points are observed each frame at their true eq. 12 positions plus noise, and compared
with the prediction from the corrected odometry, as the detector does. The factors must converge to
the wheel errors' physics, ``c_t = 1 / (1 + e_r)``, ``c_r = (1 + e_b) / (1 + e_r)``, and a mover
among the points must not bias them.
"""

from __future__ import annotations

import numpy as np
import pytest

from probdet.detectors.probabilistic.ego_scale import corrected_motion, initial_factors, update_factors
from probdet.detectors.probabilistic.params import EgoScale, ProbParams
from probdet.errors import InputError
from probdet.filters import IMMUpdateResult
from probdet.odometry import OdometryNoise, apply_eq12, eq12_jacobians, relative_motion
from probdet.sim.wheel_odometry import WheelErrors, simulate_wheel_odometry

FPS = 30.0
E_R, E_B = 0.03, -0.02  # wheel radius and wheel base errors [1]
TRUE_CT, TRUE_CR = 1.0 / (1.0 + E_R), (1.0 + E_B) / (1.0 + E_R)
SIGMA_M = 0.004  # the observations' noise [m]


def _route(seconds: float) -> np.ndarray:
    """True world poses (N, 3): an arc (0.4 m/s, 0.5 rad/s), then turning in place (-0.9 rad/s)."""
    n = int(seconds * FPS) + 1
    t = np.arange(n) / FPS
    w = np.where(t < seconds / 2, 0.5, -0.9)
    v = np.where(t < seconds / 2, 0.4, 0.0)
    th = np.concatenate([[0.0], np.cumsum(w[:-1] / FPS)])
    x = np.concatenate([[0.0], np.cumsum(v[:-1] * np.cos(th[:-1]) / FPS)])
    y = np.concatenate([[0.0], np.cumsum(v[:-1] * np.sin(th[:-1]) / FPS)])
    return np.column_stack([x, y, th])


def _result(y: np.ndarray, S: np.ndarray) -> IMMUpdateResult:
    n = y.shape[0]
    yy = np.stack([y, y], axis=1)
    SS = np.stack([S, S], axis=1)
    zeros = np.zeros((n, 2))
    return IMMUpdateResult(yy, SS, np.zeros((n, 2, 4, 2)), zeros, zeros, np.zeros(n), np.ones(n, dtype=bool))


# all three factors (by default only the rotation factor is estimated)
ALL = EgoScale(trans_scale_sigma=0.05, yaw_bias_sigma=0.05)


def _run(
    camera,
    *,
    params: EgoScale = ALL,
    mover_points: int = 0,
    mover_p_moving: float = 0.9,
    seconds: float = 10.0,
    seed: int = 0,
    floor_reads: float | None = None,
):
    """The factors after ``seconds`` of the route, and their history (frames, 3); ``floor_reads``: every frame
    with a translation also brings the floor's reading that the translation factor is that, 1-sigma 2 %."""
    rng = np.random.default_rng(seed)
    truth = _route(seconds)
    quiet = OdometryNoise(trans_frac=0.005, trans_floor_m=0.0002, rot_frac=0.005, rot_per_m=0.0, rot_floor_rad=0.0002)
    wheels = WheelErrors(wheel_radius_error=E_R, wheel_base_error=E_B)
    odo_poses = simulate_wheel_odometry(truth, np.arange(len(truth)) / FPS, wheels, quiet, rng)
    noise = ProbParams().odometry
    # static points around the robot, 1-5 m, in the first robot frame; a mover's points walk at 1 m/s
    n_static = 150
    r = rng.uniform(1.0, 5.0, n_static)
    a = rng.uniform(-np.pi, np.pi, n_static)
    pts = np.column_stack([r * np.cos(a), r * np.sin(a)])
    mov = np.column_stack([rng.uniform(1.5, 2.0, mover_points), rng.uniform(-0.3, 0.3, mover_points)])
    p_moving = np.concatenate([np.full(n_static, 0.001), np.full(mover_points, mover_p_moving)])
    factors = initial_factors(params)
    history = []
    for k in range(1, len(truth)):
        odo = relative_motion(odo_poses[k - 1], odo_poses[k])
        true_motion = relative_motion(truth[k - 1], truth[k])
        used = corrected_motion(factors, odo)
        prev = np.vstack([pts, mov])
        S_odo = noise.motion_covariance(used)
        pred = apply_eq12(prev, used)
        pts = apply_eq12(pts, true_motion)
        mov = apply_eq12(mov + np.array([0.0, 1.0 / FPS]), true_motion)  # the mover walks left at 1 m/s
        z = np.vstack([pts, mov]) + SIGMA_M * rng.standard_normal(prev.shape)
        _, G = eq12_jacobians(prev, used)
        S = 2 * SIGMA_M**2 * np.eye(2) + G @ S_odo @ G.transpose(0, 2, 1)
        tensor = np.tile([1.0, 0.0, 1.0], (len(prev), 1))  # isotropic windows
        n = len(prev)
        factors = update_factors(
            factors,
            params,
            odo,
            1.0 / FPS,
            prev,
            p_moving,
            np.ones(n),
            np.ones(n, dtype=bool),
            _result(z - pred, S),
            S_odo,
            camera,
            tensor,
            None if floor_reads is None or not np.hypot(*odo[:2]) > 0 else (floor_reads - 1.0, 0.02**2),
        )
        history.append(factors.c.copy())
    return factors, np.array(history)


def test_the_factors_converge_to_the_wheel_errors_of_a_static_scene(camera):
    factors, history = _run(camera)
    # stated tolerance: 0.5 % on both scales after 10 s (2-5 % errors before), and within 2 sigma
    # of the filter's own covariance
    assert factors.c[0] == pytest.approx(TRUE_CT, abs=0.005)
    assert factors.c[1] == pytest.approx(TRUE_CR, abs=0.005)
    sigma = np.sqrt(np.diag(factors.C))
    assert abs(factors.c[0] - TRUE_CT) < 2 * sigma[0] and abs(factors.c[1] - TRUE_CR) < 2 * sigma[1]
    # the translation factor learned on the arc is kept while turning in place (its steps are noise)
    half = len(history) // 2
    assert np.all(np.abs(history[half:, 0] - history[half - 1, 0]) < 1e-3)


def test_by_default_only_the_rotation_factor_is_estimated(camera):
    factors, _ = _run(camera, params=EgoScale())
    assert factors.c[0] == 1.0 and factors.c[2] == 0.0
    assert factors.c[1] == pytest.approx(TRUE_CR, abs=0.005)


def test_a_mover_does_not_bias_the_factors(camera):
    # flagged as moving: left out; not yet flagged (a fifth of the points): bounded by the Huber weights
    flagged, _ = _run(camera, mover_points=40, mover_p_moving=0.9)
    unflagged, _ = _run(camera, mover_points=40, mover_p_moving=0.001)
    for f in (flagged, unflagged):
        assert f.c[0] == pytest.approx(TRUE_CT, abs=0.005)
        assert f.c[1] == pytest.approx(TRUE_CR, abs=0.005)


def test_without_steps_the_factors_stay_at_their_prior(camera):
    params = EgoScale()
    f0 = initial_factors(params)
    n = 50
    pts = np.random.default_rng(1).uniform(-3, 3, (n, 2))
    res = _result(np.full((n, 2), 0.01), np.tile(1e-4 * np.eye(2), (n, 1, 1)))
    still = np.zeros(3)
    f1 = update_factors(
        f0, params, still, 1 / FPS, pts, np.zeros(n), np.ones(n), np.ones(n, dtype=bool), res,
        np.zeros((3, 3)), camera, np.tile([1.0, 0.0, 1.0], (n, 1)),
    )  # fmt: skip
    assert np.array_equal(f1.c, f0.c)
    assert f1.frames == 0


def test_ego_scale_parameters_are_checked():
    from probdet.errors import InputError

    with pytest.raises(InputError, match="scale_max_moving"):
        ProbParams.from_mapping({"scale_max_moving": 1.5})
    assert ProbParams.from_mapping({"ego_scale": False}).ego.ego_scale is False


def _scene(camera, rng):
    """A floor texture inside a textured wall of four lobes round the robot (bgr uint8)."""
    h, w = camera.height, camera.width
    v, u = np.mgrid[0:h, 0:w]
    tex = np.kron(rng.normal(0, 8, (h // 4 + 1, w // 4 + 1)), np.ones((4, 4)))[:h, :w]
    img = np.clip(np.array([120.0, 130.0, 140.0]) + tex[..., None], 0, 255)
    r = np.hypot(u - camera.cx, v - camera.cy)
    wall = r > 85 + 10 * np.cos(4 * np.arctan2(v - camera.cy, u - camera.cx))
    img[wall] = np.array([40.0, 60.0, 160.0]) + 3 * tex[wall][:, None]
    return np.clip(img, 0, 255).astype(np.uint8)


def _turned(camera, img, theta, rotate):
    """``img`` as seen after the robot turned in place by ``theta`` [rad]: the image rotated about the
    mirror axis by the angle the camera model gives a static floor point."""
    p = np.array([[2.0, 0.0]])
    c, s = np.cos(-theta), np.sin(-theta)
    q = p @ np.array([[c, s], [-s, c]])  # the point in the turned robot frame
    a0, a1 = (np.arctan2(x[0, 1] - camera.cy, x[0, 0] - camera.cx) for x in (camera.project(p), camera.project(q)))
    d = a1 - a0  # the image angle a static point moves by
    return rotate(camera, img, d)


def _learned_rotation_factor(camera, rotate, over: float, centre_motion: str = "turn") -> float:
    """The detector's rotation factor after 3 s turning in place at 0.6 rad/s, the odometry reporting ``over``
    times the turn."""
    from probdet.detectors import Frame, make_detector
    from probdet.floor import FreeSpace

    img = _scene(camera, np.random.default_rng(5))
    rate = 0.6
    det = make_detector(
        "probabilistic",
        camera,
        {"ego_scale": True, "centre_motion": centre_motion},
        free_space=FreeSpace((-0.5, 0.5), (-0.5, 0.5)),
    )
    for i in range(90):
        t = i / FPS
        det.step(Frame(i, t, _turned(camera, img, rate * t, rotate), np.array([0.0, 0.0, over * rate * t])))
    assert det.ego.frames > 60
    return float(det.ego.c[1])


def test_the_detector_learns_an_over_reported_turn_from_the_image(camera, rotate_about_axis):
    # the same images, the odometry once right and once 3 % over: the factors differ by the 3 %,
    # and with the right odometry the image chain reads the true turn
    right, over = (
        _learned_rotation_factor(camera, rotate_about_axis, 1.0),
        _learned_rotation_factor(camera, rotate_about_axis, 1.03),
    )
    assert over / right == pytest.approx(1 / 1.03, abs=0.003)
    assert right == pytest.approx(1.0, abs=0.003)


def test_without_the_centroid_term_the_image_reads_the_turn_high(camera, rotate_about_axis):
    # the wall lobes' windows have their stronger texture outward: Lucas-Kanade follows their
    # centroids, which a turn moves faster than the centres (motion_field.py)
    assert _learned_rotation_factor(camera, rotate_about_axis, 1.0, centre_motion="off") > 1.008


def test_the_update_is_the_kalman_update_on_the_measured_step(camera):
    # independent: the true step measured by the static points, used + dm, against the factors'
    # prediction D(motion) c of it, by the textbook Kalman update (frame Huber bound included)
    from probdet.detectors.probabilistic.ego_scale import EgoFactors, frame_step_error, motion_design, observed_design

    rng = np.random.default_rng(5021)
    params = EgoScale(trans_scale_sigma=0.05, yaw_bias_sigma=0.05, scale_edge_px=0.0)
    f0 = EgoFactors(np.array([0.98, 1.03, 0.01]), np.diag([2e-3, 2e-3, 1e-3]) ** 2)
    odo, dt, n = np.array([-0.02, 0.002, 0.015]), 1.0 / FPS, 80
    used = corrected_motion(f0, odo)
    pts = np.column_stack([rng.uniform(-4, 4, n), rng.uniform(-4, 4, n)])
    _, G = eq12_jacobians(pts, used)
    S_odo = np.diag([1e-4, 1e-4, 2e-4]) ** 2
    S_own = np.tile(SIGMA_M**2 * np.eye(2), (n, 1, 1))
    S_total = S_own + G @ S_odo @ G.transpose(0, 2, 1)
    noise = SIGMA_M * rng.standard_normal((n, 2))
    for scale in (1.0, 30.0):  # a step error inside and beyond the frame's Huber bound
        y = G @ (scale * np.array([4e-4, -2e-4, 6e-4])) + noise
        f1 = update_factors(
            f0, params, odo, dt, pts, np.zeros(n), np.ones(n), np.ones(n, dtype=bool), _result(y, S_total),
            S_odo, camera, np.tile([1.0, 0.0, 1.0], (n, 1)),
        )  # fmt: skip
        dm, C_dm = frame_step_error(
            pts, y, S_total - G @ S_odo @ G.transpose(0, 2, 1), used, params.scale_huber, params.scale_tukey
        )
        walk = np.array([params.scale_walk, params.scale_walk, params.yaw_bias_walk])
        C = f0.C + np.diag(walk**2) * dt
        D = observed_design(odo, dt, params)
        nu = (used + dm) - motion_design(odo) @ f0.c
        N = C_dm + S_odo
        d = np.sqrt(nu @ np.linalg.solve(D @ C @ D.T + N, nu))
        N = N * max(1.0, d / params.scale_frame_huber)
        K = C @ D.T @ np.linalg.inv(D @ C @ D.T + N)
        np.testing.assert_allclose(f1.c, f0.c + K @ nu, rtol=0, atol=1e-12)
        assert (d > params.scale_frame_huber) == (scale > 1.0)
        assert f1.frames == 1


def test_each_point_reads_the_translation_factor_its_innovation_says():
    """A floor point whose step was 3 % longer than the one predicted reads the factor times 1.03, with the
    information g^T S^-1 g; an edge at height h under the focus at H reads H / (H - h) times it."""
    from probdet.detectors.probabilistic.ego_scale import point_translation_factors

    rng = np.random.default_rng(4)
    motion = np.array([-0.012, 0.003, 0.0])  # the step predicted with c_t = 1.02
    n = 50
    S = np.stack([np.diag(rng.uniform(1e-6, 4e-6, 2)) for _ in range(n)])
    H, h = 1.1, np.where(np.arange(n) < 25, 0.0, 0.1)  # half on the floor, half 10 cm above it
    scale = H / (H - h)
    y = (1.03 * scale[:, None] - 1.0) * motion[:2]  # the observed minus the predicted displacement
    f, info = point_translation_factors(y, S, motion, 1.02)
    np.testing.assert_allclose(f, 1.02 * 1.03 * scale, rtol=1e-12)
    g = motion[:2]
    np.testing.assert_allclose(info, [g @ np.linalg.inv(Si) @ g for Si in S], rtol=1e-12)
    f0, info0 = point_translation_factors(y, S, np.array([0.0, 0.0, 0.01]), 1.0)  # turning in place
    assert np.all(np.isnan(f0)) and np.all(info0 == 0.0)


def test_with_the_floor_as_source_the_points_do_not_measure_the_translation(camera):
    """The floor reads a translation factor of 0.95 where the points' motion says 1 / 1.03: with
    ``trans_scale_source: floor`` the factor follows the floor, the rotation factor still the points."""
    floor = EgoScale(trans_scale_sigma=0.05, yaw_bias_sigma=0.05, trans_scale_source="floor")
    factors, _ = _run(camera, params=floor, floor_reads=0.95)
    assert factors.c[0] == pytest.approx(0.95, abs=0.005)
    assert factors.c[1] == pytest.approx(TRUE_CR, abs=0.005)
    points, _ = _run(camera, floor_reads=0.95)  # the points as the source: the floor's reading is not used
    assert points.c[0] == pytest.approx(TRUE_CT, abs=0.005)
    with pytest.raises(InputError, match="trans_scale_source"):
        EgoScale(trans_scale_source="wheels")
