"""The edge-above-the-floor hypothesis (probdet.detectors.probabilistic.height) against independent computations."""

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter
from scipy.integrate import quad
from scipy.stats import multivariate_normal

from probdet.detectors import Frame, make_detector
from probdet.detectors.probabilistic import ProbParams
from probdet.detectors.probabilistic.height import (
    EdgeTracks,
    edge_process_noise,
    edge_step,
    edge_transition,
    empty_edges,
    m_prior,
)
from probdet.detectors.probabilistic.noise import floor_covariance
from probdet.errors import InputError
from probdet.filters import GaussianState, predict, update
from probdet.floor import FreeSpace
from probdet.odometry import apply_eq12, eq12_jacobians


def _apparent(q, k, mount):
    """The apparent floor point of a true point ``q`` (N, 2) whose ray meets the floor at k times its distance."""
    return mount + k * (q - mount)


def test_m_prior_is_the_moments_of_m_for_a_uniform_height():
    for a in (0.5, 0.8, 0.9):
        mean = quad(lambda u: u / (1 - u), 0, a)[0] / a
        second = quad(lambda u: (u / (1 - u)) ** 2, 0, a)[0] / a
        np.testing.assert_allclose(m_prior(a), [mean, second - mean**2], rtol=1e-9)
    with pytest.raises(ValueError):
        m_prior(1.0)


def test_an_edge_is_seen_at_k_times_its_distance_through_the_mirror(camera):
    # independent: eq. 10 of the 3-D edge point, then the floor point of that pixel
    H = camera.h
    q = np.array([[0.6, 0.2], [-0.4, 0.5], [0.3, -0.7]])
    for h in (0.2, 0.45, 0.75):
        uv = camera.project(np.column_stack([q, np.full(3, camera.Z + h)]))
        seen = camera.floor_point(uv).points_robot_m
        np.testing.assert_allclose(seen, _apparent(q, H / (H - h), camera.mount), atol=1e-9)


@pytest.mark.parametrize("mount", [(0.0, 0.0), (0.1, -0.05)])
def test_edge_transition_and_noise_follow_the_true_point_by_eq12(mount):
    mount = np.array(mount)
    k = 2.5
    q = np.array([[1.0, 0.4], [-0.3, 1.2]])
    motion = np.array([0.03, -0.01, 0.04])
    p = _apparent(q, k, mount)
    # the transition: the true point moves by eq. 12, the apparent one is k times its offset from the axis
    F = edge_transition(motion, mount)
    pred = (F[:2, :2] @ p.T).T + F[:2, 2] * (k - 1.0) + motion[:2]
    np.testing.assert_allclose(pred, _apparent(apply_eq12(q, motion), k, mount), atol=1e-12)
    # the odometry noise: the Jacobian of that map in (dX, dY, dTheta), by finite differences
    S = np.diag([1e-4, 4e-5, 2e-4])
    eps = 1e-6
    Ge = np.zeros((2, 2, 3))
    for j in range(3):
        dm = np.zeros(3)
        dm[j] = eps
        hi = _apparent(apply_eq12(q, motion + dm), k, mount)
        lo = _apparent(apply_eq12(q, motion - dm), k, mount)
        Ge[:, :, j] = (hi - lo) / (2 * eps)
    _, G = eq12_jacobians(p, motion)
    tracker = np.array([[1e-5, 2e-6], [2e-6, 3e-5]])
    Q_static = tracker + G @ S @ G.transpose(0, 2, 1)
    Q = edge_process_noise(p, np.full(2, k - 1.0), Q_static, motion, S, mount)
    np.testing.assert_allclose(Q[:, :2, :2], tracker + Ge @ S @ Ge.transpose(0, 2, 1), rtol=1e-6, atol=1e-14)
    assert np.all(np.linalg.eigvalsh(Q) > 0)


def _drive(n, rng, speed=1.0):
    """Odometry steps of a robot on an arc that speeds up, turns the other way and stops (3,) each."""
    steps = []
    for i in range(n):
        v = speed * (0.01 + 0.0004 * i if i < 40 else (0.02 if i < 70 else 0.0))
        w = 0.02 if i < 40 else -0.03
        steps.append(np.array([v, 0.002 * rng.standard_normal(), w]))
    return steps


def _measure(camera, q, h, rng, sigma_px):
    """The tracked pixel of edge points ``q`` (N, 2) at height h [m], with pixel noise; floor points and pixels."""
    uv = camera.project(np.column_stack([q, np.full(q.shape[0], camera.Z + h)]))
    uv = uv + sigma_px * rng.standard_normal(uv.shape)
    return camera.floor_point(uv).points_robot_m, uv


def _run(camera, h, rng, *, steps, edge_prior=0.05, sigma_px=0.3, odo_var=(1e-6, 1e-6, 1e-6)):
    """Static points at height h [m] tracked over ``steps``: the edge filter beside a floor static KF, and
    filterpy's KalmanFilter on the same (X, Y, m) model fed the same inputs.

    Returns the edge rows after the last step, the edge probabilities per step (T, N), filterpy's
    filters, the sums of their and the floor filter's log-likelihoods (N,) each, and the true points."""
    q = np.array([[0.7, 0.3], [0.4, -0.5], [-0.3, 0.5]])  # true points [m]
    n = q.shape[0]
    live = ids = np.arange(n)
    z, uv = _measure(camera, q, h, rng, sigma_px)
    R0 = floor_covariance(camera, z, uv, pixel_sigma=sigma_px, radial_sigma_px=0.0)
    floor = GaussianState(z.copy(), R0.copy())
    edges = empty_edges(n)
    prior = m_prior(0.9)
    kfs = []
    for i in range(n):
        kf = KalmanFilter(dim_x=3, dim_z=2, dim_u=2)
        kf.x = np.array([z[i, 0], z[i, 1], prior[0]])
        kf.P = np.zeros((3, 3))
        kf.P[:2, :2] = R0[i]
        kf.P[2, 2] = prior[1]
        kf.H = np.eye(2, 3)
        kf.B = np.eye(3, 2)
        kfs.append(kf)
    history, ll_edge, ll_floor = [], np.zeros(n), np.zeros(n)
    S = np.diag(odo_var)
    for motion in steps:
        q = apply_eq12(q, motion)
        z, uv = _measure(camera, q, h, rng, sigma_px)
        R = floor_covariance(camera, z, uv, pixel_sigma=sigma_px, radial_sigma_px=0.0)
        _, G = eq12_jacobians(floor.x, motion)
        Qs = 1e-6 * np.eye(2) + G @ S @ G.transpose(0, 2, 1)
        start = floor  # the floor estimate at the start of the step: a new edge row starts from it
        Fp, _ = eq12_jacobians(np.zeros((0, 2)), motion)
        floor, res = update(predict(floor, Fp, Qs, np.eye(2), motion[:2]), z, np.eye(2), R)
        F = edge_transition(motion, np.zeros(2))
        for i, kf in enumerate(kfs):
            Qi = edge_process_noise(kf.x[None, :2], kf.x[2:], Qs[i : i + 1], motion, S, np.zeros(2))[0]
            kf.predict(u=motion[:2], F=F, Q=Qi)
            kf.update(z[i], R=R[i])
            ll_edge[i] += multivariate_normal(np.zeros(2), kf.S).logpdf(kf.y)
            if kf.x[2] < 0:  # below the floor: the constrained estimate nearest in P's metric has m = 0
                kf.x = kf.x - kf.P[:, 2] * kf.x[2] / kf.P[2, 2]
        ll_floor += res.log_likelihood
        edges, p_edge = edge_step(
            edges,
            live,
            ids,
            start.x,
            start.P,
            res.log_likelihood,
            motion=motion,
            mount=np.zeros(2),
            Q_static=Qs,
            S_odo=S,
            z=z,
            R=R,
            ok=np.ones(n, dtype=bool),
            prior=prior,
            edge_prior=edge_prior,
            min_probability=1e-9,
        )
        history.append(p_edge)
    return edges, np.array(history), kfs, ll_edge, ll_floor, q


def test_edge_filter_is_filterpys_kalman_filter_on_x_y_m(camera, rng):
    h = 0.45
    edges, history, kfs, ll_edge, ll_floor, _ = _run(camera, h, rng, steps=_drive(30, rng))
    np.testing.assert_allclose(edges.x, [kf.x for kf in kfs], rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(edges.P, [kf.P for kf in kfs], rtol=1e-7, atol=1e-15)
    # the posterior odds are the prior odds times the ratio of the summed marginal likelihoods
    logit = np.log(0.05 / 0.95) + ll_edge - ll_floor
    np.testing.assert_allclose(history[-1], 1.0 / (1.0 + np.exp(-logit)), rtol=1e-6)


def test_a_table_edge_is_told_from_the_floor_by_its_apparent_motion(camera, rng):
    # a table top at 0.7 m under a mirror focus at about 1.04 m: k = H / (H - h) ~ 3
    h = 0.7
    k = camera.h / (camera.h - h)
    edges, history, *_ = _run(camera, h, rng, steps=_drive(100, rng, 0.3))
    sd = np.sqrt(edges.P[:, 2, 2])
    assert np.all(np.abs(edges.x[:, 2] - (k - 1.0)) < 3 * sd + 0.05)
    assert np.all(history[-1] > 0.99)
    # points on the floor (h = 0) under the same drive: the edge hypothesis loses
    _, floor_history, *_ = _run(camera, 0.0, np.random.default_rng(7), steps=_drive(100, rng, 0.3))
    assert np.all(floor_history[-1] < 0.05)


def test_turning_in_place_tells_nothing_about_the_height(camera, rng):
    # no translation (and no translation noise): an edge at any height moves as the floor does, so the
    # odds stay at the prior
    steps = [np.array([0.0, 0.0, 0.03]) for _ in range(40)]
    _, history, *_ = _run(camera, 0.7, rng, steps=steps, odo_var=(0.0, 0.0, 1e-6))
    np.testing.assert_allclose(history, 0.05, rtol=1e-6)


def test_an_estimate_below_the_floor_is_projected_onto_it():
    n = 2
    P = np.tile(np.diag([1e-4, 1e-4, 1.0]), (n, 1, 1))
    edges = EdgeTracks(np.array([[1.0, 0.0, 0.5], [2.0, 0.0, 0.5]]), P, np.full(n, -2.0), np.arange(n))
    motion = np.array([0.1, 0.0, 0.0])  # a static floor point moves from X to X + 0.1, the edge's to X + 0.15
    # the first point moves less than the floor (m ~ -1.5 unconstrained), the second as the edge
    z = np.array([[0.95, 0.0], [2.15, 0.0]])
    out, _ = edge_step(
        edges,
        np.arange(n),
        np.arange(n),
        np.zeros((n, 2)),
        np.tile(np.eye(2), (n, 1, 1)),
        np.zeros(n),
        motion=motion,
        mount=np.zeros(2),
        Q_static=np.tile(1e-6 * np.eye(2), (n, 1, 1)),
        S_odo=np.zeros((3, 3)),
        z=z,
        R=np.tile(1e-6 * np.eye(2), (n, 1, 1)),
        ok=np.ones(n, dtype=bool),
        prior=(1.0, 1.0),
        edge_prior=0.1,
        min_probability=1e-3,
    )
    assert out.x[0, 2] == 0.0  # projected onto the floor
    # with the position moved along the covariance: here the position and m are correlated through d
    assert out.x[0, 0] > 0.95
    np.testing.assert_allclose(out.x[1, 2], 0.5, atol=0.01)


def test_edge_parameters_are_validated():
    assert ProbParams().evidence.edge_prior == 0.0  # off by default
    with pytest.raises(InputError, match="edge_prior"):
        ProbParams.from_mapping({"edge_prior": 1.0})
    with pytest.raises(InputError, match="edge_max_height"):
        ProbParams.from_mapping({"edge_max_height": 1.0})


def test_the_detector_keeps_one_edge_row_per_live_track_and_learns_little_at_standstill(camera, textured_room):
    # identical frames and no motion: only the odometry's per-step translation noise at rest, which an
    # edge would feel k times, speaks (a little) for the floor
    img = textured_room
    det = make_detector("probabilistic", camera, {"edge_prior": 0.05}, free_space=FreeSpace((-0.5, 0.5), (-0.5, 0.5)))
    for i in range(20):
        assert det.step(Frame(i, i / 30.0, img.astype(np.uint8), np.zeros(3))) == []
    live = np.flatnonzero(det.bank.alive)
    measured = np.flatnonzero(det.last.label == 0)
    assert measured.size > 200
    np.testing.assert_array_equal(det.edges.ids[measured], det.bank.ids[measured])
    p_edge = 1.0 / (1.0 + np.exp(-det.edges.log_odds[measured]))
    assert np.all(p_edge <= 0.05) and np.all(p_edge > 0.02)
    assert live.size >= measured.size
