"""The longer-baseline test of the static model (probdet.detectors.probabilistic.drift): physics-based checks.

A floor point is seen through the default mirror with pixel noise and tracked by the static model
(eq. 12 as a Kalman filter, the mirror-Jacobian measurement noise and a random-walk process noise
of the size the detector uses). A point walking along the line of sight at a known rate must be
called within a second although every frame's innovation is about one sigma; a static point, also
under an odometry whose rotation is mis-scaled, must not be.
"""

import numpy as np
import pytest
from scipy.stats import chi2

from probdet.detectors import Frame, make_detector
from probdet.detectors.probabilistic import ProbParams
from probdet.detectors.probabilistic.drift import drift_step, empty_drift
from probdet.detectors.probabilistic.noise import floor_covariance
from probdet.errors import InputError
from probdet.filters import GaussianState, predict, update
from probdet.floor import FreeSpace
from probdet.mat2 import inv2, sandwich2_t
from probdet.odometry import apply_eq12, eq12_jacobians

FPS = 30.0
SIGMA_PX = 0.05  # tracked-pixel noise [px]
JITTER_PX = 0.1  # the static model's random walk [px / sqrt(s)]
MOTION_JITTER = 0.05  # its motion-proportional error, a fraction of the predicted image motion [1]


def _track(camera, rng, p0, v_world, steps, *, turn_rad_s, rot_scale=1.0, radial=True):
    """Static-model Kalman tracks of points starting at ``p0`` (N, 2) [m] (robot frame) that move at
    ``v_world`` (N, 2) [m/s] over the floor while the robot turns in place at ``turn_rad_s``; the odometry
    reports the turn times ``rot_scale``. Returns each step's probability of drifting (T, N) and the
    static model's squared Mahalanobis distances (T, N)."""
    n = p0.shape[0]
    dt = 1.0 / FPS
    true_motion = np.array([0.0, 0.0, turn_rad_s * dt])
    odo = true_motion * np.array([1.0, 1.0, rot_scale])
    Fp, _ = eq12_jacobians(np.zeros((0, 2)), odo)
    R_true, _ = eq12_jacobians(np.zeros((0, 2)), true_motion)

    def measure(q):
        uv = camera.project(q) + SIGMA_PX * rng.standard_normal((n, 2))
        z = camera.floor_point(uv).points_robot_m
        return z, floor_covariance(camera, z, uv, pixel_sigma=SIGMA_PX, radial_sigma_px=1e-9)

    q = p0.copy()
    v = v_world.copy()
    z, R0 = measure(q)
    state = GaussianState(z, R0)
    sums, live, ids = empty_drift(n), np.arange(n), np.arange(n)
    probs, d2s = [], []
    for _ in range(steps):
        q = apply_eq12(q + v * dt, true_motion)  # the world moves by v dt, then the robot turns
        v = v @ R_true.T
        J = camera.jacobian(state.x)
        Jinv = inv2(J)
        du = (J @ (apply_eq12(state.x, odo) - state.x)[:, :, None])[:, :, 0]
        jitter = MOTION_JITTER * np.hypot(du[:, 0], du[:, 1])
        Q = (JITTER_PX**2 * dt + jitter**2)[:, None, None] * sandwich2_t(Jinv)
        z, R = measure(q)
        state, res = update(predict(state, Fp, Q, np.eye(2), odo[:2]), z, np.eye(2), R)
        # the motion-proportional error along the predicted motion, signed (the detector's form with
        # the window's centroid term taken out, centre_motion)
        bias = (Jinv @ du[:, :, None])[:, :, 0] * MOTION_JITTER
        los = state.x / np.hypot(state.x[:, 0], state.x[:, 1])[:, None] if radial else None
        sums, T, covered = drift_step(
            sums, live, ids, res.y, res.S, np.ones(n, dtype=bool), bias_m=bias, jitter_px=np.zeros(n),
            Jinv=Jinv, rotation=Fp, dt=dt, tau_s=1.0, los=los,
        )  # fmt: skip
        probs.append(np.where(covered >= 0.2, chi2.cdf(T, 1 if radial else 2), 0.0))
        d2s.append(res.d2)
    return np.array(probs), np.array(d2s)


def _radial_walkers(n, range_m, speed):
    """n points at ``range_m`` on bearings around the robot, walking towards it at ``speed`` [m/s]."""
    a = np.linspace(-np.pi, np.pi, n, endpoint=False)
    u = np.column_stack([np.cos(a), np.sin(a)])
    return range_m * u, -speed * u


@pytest.mark.parametrize("radial", [True, False])
def test_a_slow_radial_walker_is_called_within_a_second_though_each_frame_fits(camera, rng, radial):
    # 0.3 m/s along the line of sight at 3.5 m, robot turning at 0.5 rad/s: under 0.1 px a frame
    p0, v = _radial_walkers(24, 3.5, 0.3)
    probs, d2 = _track(camera, rng, p0, v, 30, turn_rad_s=0.5, radial=radial)
    mpp = camera.metres_per_pixel(np.array([3.5]))[0][0]
    assert 0.3 / FPS / mpp < 0.1  # the walker's image motion per frame [px]
    # every frame, the static model alone accepts it: no gate at 0.95 is failed on most frames
    assert np.median(d2) < chi2.ppf(0.95, 2)
    called = probs >= 0.999
    first = np.argmax(called, axis=0)
    assert called.any(axis=0).all()
    assert np.max(first) < 30  # within a second at 30 frames/s


@pytest.mark.parametrize("rot_scale", [1.0, 1.03])
@pytest.mark.parametrize("radial", [True, False])
def test_static_points_are_not_called_even_under_a_mis_scaled_rotation(camera, rng, rot_scale, radial):
    p0, v = _radial_walkers(200, 2.5, 0.0)
    probs, _ = _track(camera, rng, p0, v, 150, turn_rad_s=0.5, rot_scale=rot_scale, radial=radial)
    # chi-square at 0.999 on each point-frame: about one in a thousand (the frames are correlated, so
    # the bound leaves room), and a 3 % mis-scaled turn is inside the motion-proportional allowance
    assert np.mean(probs >= 0.999) < 0.004


def test_the_sums_follow_the_track_ids_and_rotate_with_the_robot():
    sums = empty_drift(3)
    live, ids = np.array([0, 2]), np.array([7, 9])
    y = np.array([[0.01, 0.0], [0.0, 0.02]])
    S = np.tile(1e-4 * np.eye(2), (2, 1, 1))
    zero = np.zeros((2, 2))
    quarter = np.array([[0.0, -1.0], [1.0, 0.0]])  # a quarter turn of robot-frame vectors
    kw = dict(bias_m=zero, jitter_px=np.zeros(2), Jinv=np.tile(np.eye(2), (2, 1, 1)), dt=0.1, tau_s=1e9)
    sums, T, t = drift_step(sums, live, ids, y, S, np.ones(2, dtype=bool), rotation=np.eye(2), **kw)
    np.testing.assert_allclose(T, [1.0, 4.0])  # one frame: y^T S^-1 y
    np.testing.assert_allclose(t, [0.1, 0.1])
    # the second frame: slot 0 keeps its track and rotates its sum, slot 2 holds a new track
    sums, T, t = drift_step(sums, live, np.array([7, 10]), y, S, np.array([True, False]), rotation=quarter, **kw)
    np.testing.assert_allclose(sums.u[0], [100.0, 100.0])  # S^-1 (0.01, 0) turned a quarter, plus S^-1 (0.01, 0)
    # the mean of two innovations (0.01, 0) and (0, 0.01) of covariance S each: |sum|^2 / (2 S)
    np.testing.assert_allclose(T[0], (0.01**2 + 0.01**2) / 2e-4)
    assert T[1] == 0.0 and t[1] == 0.0 and sums.ids[2] == 10
    assert sums.ids[1] == -1  # slots that are not live are untouched


def test_a_frame_of_large_covariance_counts_for_little():
    # the same drift seen once through a birth prior of 1 px and then sharply: the weighted sum keeps
    # the sharp frames' evidence where a plain sum of innovations would be swamped by the first
    live, ids = np.array([0]), np.array([1])
    kw = dict(bias_m=np.zeros((1, 2)), jitter_px=np.zeros(1), Jinv=np.eye(2)[None], rotation=np.eye(2), dt=0.1,
              tau_s=1e9)  # fmt: skip
    sums = empty_drift(1)
    S_big, S_small = 1.0 * np.eye(2)[None], 0.01 * np.eye(2)[None]
    y = np.array([[0.1, 0.0]])
    sums, _, _ = drift_step(sums, live, ids, y, S_big, np.ones(1, dtype=bool), **kw)
    for _ in range(16):  # each a one-sigma innovation
        sums, T, _ = drift_step(sums, live, ids, y, S_small, np.ones(1, dtype=bool), **kw)
    u = 0.1 / 1.0 + 16 * 0.1 / 0.01
    np.testing.assert_allclose(T, [u * u / (1.0 + 16 / 0.01)])
    assert T[0] > chi2.ppf(0.999, 2)
    plain = (0.1 + 16 * 0.1) ** 2 / (1.0 + 16 * 0.01)  # the unweighted sum against its covariance
    assert plain < chi2.ppf(0.95, 2)


def test_drift_parameters_are_validated():
    for bad in ({"drift_confidence": 0.3}, {"drift_tau_s": 0.0}, {"drift_min_s": -1.0}):
        with pytest.raises(InputError):
            ProbParams.from_mapping(bad)


def test_the_detector_keeps_one_drift_row_per_live_track_and_calls_nothing_at_standstill(camera, textured_room):
    img = textured_room
    det = make_detector("probabilistic", camera, {"drift_test": True}, free_space=FreeSpace((-0.5, 0.5), (-0.5, 0.5)))
    for i in range(20):
        assert det.step(Frame(i, i / 30.0, img.astype(np.uint8), np.zeros(3))) == []
    measured = np.flatnonzero(det.last.label == 0)
    assert measured.size > 200
    np.testing.assert_array_equal(det.drift.ids[measured], det.bank.ids[measured])
    assert np.all(det.drift.time_s[measured] > 0)


@pytest.mark.parametrize("grace_s", [0.0, 0.2])
def test_a_track_outlives_a_scan_that_misses_its_contact_for_the_grace_time_only(camera, textured_room, grace_s):
    # the scan finds no boundary on rays 0-29 from frame 5 on (its colour test missed the contact);
    # the tracker still follows those points, which live on for scan_grace_s and no longer
    from dataclasses import replace

    img = textured_room
    cfg = {"scan_grace_s": grace_s} if grace_s else {}
    det = make_detector("probabilistic", camera, cfg, free_space=FreeSpace((-0.5, 0.5), (-0.5, 0.5)))
    observe = det.front.observe

    def missing(frame, sigma):
        rec = observe(frame, sigma)
        if frame.index < 5:
            return rec
        found = rec.found.copy()
        found[:30] = False
        uv, pm = rec.boundary_uv.copy(), rec.points_m.copy()
        uv[:30], pm[:30] = np.nan, np.nan
        return replace(rec, found=found, boundary_uv=uv, points_m=pm)

    det.front.observe = missing
    ids = {}
    for i in range(14):
        det.step(Frame(i, i / 30.0, img, np.zeros(3)))
        ray = np.full(det.bank.capacity, -1)
        alive = np.flatnonzero(det.bank.alive)
        a = np.arctan2(det.bank.state.pixels_uv[alive, 1] - camera.cy, det.bank.state.pixels_uv[alive, 0] - camera.cx)
        ray[alive] = np.round(a / (2 * np.pi / 360)).astype(int) % 360
        ids[i] = set(det.bank.ids[(ray >= 0) & (ray < 30)].tolist())
    assert len(ids[4]) >= 20
    frames_kept = [i for i in range(5, 14) if ids[i] & ids[4]]
    if grace_s == 0:
        assert frames_kept == []  # killed on the first frame the scan misses them
    else:
        # frames 5-10 are 0.033-0.2 s without a boundary: kept; frame 11 is past the grace
        assert frames_kept == [5, 6, 7, 8, 9, 10]
