import numpy as np
import pytest

from probdet.errors import InputError
from probdet.geometry import rot2, wrap_angle_rad
from probdet.odometry import OdometryNoise, apply_eq12, eq12_jacobians, relative_motion, robot_step


def _world_to_robot(pose, p_world):
    return (p_world - pose[:2]) @ rot2(pose[2])  # R(-theta) (p - t), row-vector form


def test_relative_motion_maps_static_points_by_eq12(rng):
    for _ in range(20):
        pose0 = np.array([*rng.normal(0, 2, 2), rng.uniform(-np.pi, np.pi)])
        pose1 = pose0 + np.array([*rng.normal(0, 0.2, 2), rng.normal(0, 0.3)])
        world = rng.normal(0, 3, (7, 2))
        p_old, p_new = _world_to_robot(pose0, world), _world_to_robot(pose1, world)
        np.testing.assert_allclose(apply_eq12(p_old, relative_motion(pose0, pose1)), p_new, atol=1e-12)


def test_robot_step_is_the_inverse_view(rng):
    pose0 = np.array([1.0, 2.0, 0.3])
    pose1 = np.array([1.1, 2.05, 0.35])
    step = robot_step(pose0, pose1)
    m = relative_motion(pose0, pose1)
    np.testing.assert_allclose(m[2], -step[2])
    np.testing.assert_allclose(m[:2], -(rot2(-step[2]) @ step[:2]), atol=1e-12)


def test_eq12_jacobians_match_finite_differences(rng):
    pts = rng.normal(0, 2, (5, 2))
    motion = np.array([0.1, -0.05, 0.2])
    F, G = eq12_jacobians(pts, motion)
    eps = 1e-6
    for k in range(3):
        dm = np.zeros(3)
        dm[k] = eps
        fd = (apply_eq12(pts, motion + dm) - apply_eq12(pts, motion - dm)) / (2 * eps)
        np.testing.assert_allclose(G[:, :, k], fd, atol=1e-8)
    for k in range(2):
        dp = np.zeros(2)
        dp[k] = eps
        fd = (apply_eq12(pts + dp, motion) - apply_eq12(pts - dp, motion)) / (2 * eps)
        np.testing.assert_allclose(np.broadcast_to(F[:, k], fd.shape), fd, atol=1e-8)


def test_motion_covariance_matches_monte_carlo():
    rng = np.random.default_rng(77)
    noise = OdometryNoise(trans_frac=0.05, rot_frac=0.1, rot_per_m=0.05)
    step = np.array([0.2, 0.02, 0.15])  # forward, left, turn of the robot
    motion = relative_motion(np.zeros(3), step)
    sxy, sth = noise.step_sigmas(step)
    n = 200_000
    s = step + np.column_stack([rng.normal(0, sxy, (n, 2)), rng.normal(0, sth, n)])
    # motion of each sampled step: (dX, dY) = -R(-theta_s) t_s, dTheta = -theta_s
    c, si = np.cos(-s[:, 2]), np.sin(-s[:, 2])
    m = np.column_stack([-(c * s[:, 0] - si * s[:, 1]), -(si * s[:, 0] + c * s[:, 1]), -s[:, 2]])
    emp = np.cov(m, rowvar=False)
    # atol: about 4 Monte Carlo standard errors of the small off-diagonal terms
    np.testing.assert_allclose(noise.motion_covariance(motion), emp, rtol=0.03, atol=1.2e-6)


def test_odometry_noise_validation():
    with pytest.raises(InputError, match="trans_frac"):
        OdometryNoise(trans_frac=-1.0)
    with pytest.raises(InputError, match="unknown field"):
        OdometryNoise.from_mapping({"format": "probdet-odometry/1", "tran_frac": 0.1})
    with pytest.raises(InputError, match="unsupported version"):
        OdometryNoise.from_mapping({"format": "probdet-odometry/2"})


def test_wrap_angle():
    a = np.array([-np.pi, np.pi, 3 * np.pi, -3.5 * np.pi, 0.1])
    w = wrap_angle_rad(a)
    assert np.all((w >= -np.pi) & (w < np.pi))
    np.testing.assert_allclose(np.cos(w), np.cos(a), atol=1e-12)


def test_implausible_motion_refuses_what_its_contract_excludes():
    from probdet.odometry import OdometryLimits, implausible_motion

    t = np.arange(5) / 30.0
    pose = np.zeros((5, 3))
    assert implausible_motion(t, pose, OdometryLimits()) is None
    with pytest.raises(ValueError, match="finite"):
        implausible_motion(t, np.where(np.arange(15).reshape(5, 3) == 7, np.nan, pose), OdometryLimits())
    with pytest.raises(ValueError, match="strictly increasing"):
        implausible_motion(t[[0, 2, 1, 3, 4]], pose, OdometryLimits())
    with pytest.raises(ValueError, match="shape"):
        implausible_motion(t, pose[:4], OdometryLimits())
