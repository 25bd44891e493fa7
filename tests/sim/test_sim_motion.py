"""Routes against closed-form geometry; odometry corruption against its noise model."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from probdet.errors import InputError
from probdet.io.models import load_odometry_model
from probdet.odometry import OdometryNoise
from probdet.sim.actors import Person
from probdet.sim.motion import Arc, Drive, RobotRoute, Rotate, Route, Wait, Waypoint, simulate_odometry

QUIET = OdometryNoise(trans_frac=0.0, trans_floor_m=0.0, rot_frac=0.0, rot_per_m=0.0, rot_floor_rad=0.0)


@pytest.mark.parametrize("smoothing_s", [0.0, 0.3])
def test_arc_ends_on_its_circle(smoothing_s):
    # from standstill v and omega ramp together, so the curvature stays 1/R: an exact circle
    R, ang = 1.2, math.radians(75)
    route = RobotRoute((Arc(ang, R, 0.4),), smoothing_s=smoothing_s)
    p = route.poses(np.array([route.duration_s() + 0.1]))[0]
    np.testing.assert_allclose(p, [R * math.sin(ang), R * (1 - math.cos(ang)), ang], atol=1e-6)
    mid = route.poses(np.linspace(0, route.duration_s(), 50))
    np.testing.assert_allclose(np.hypot(mid[:, 0], mid[:, 1] - R), R, atol=1e-6)


def test_drive_rotate_wait_compose():
    route = RobotRoute(
        (Drive(1.0, 0.5), Rotate(-math.pi / 2, 0.5), Wait(1.0), Drive(0.6, 0.3)), start_pose=(0.5, 0.2, 0.0)
    )
    end = route.poses(np.array([30.0]))[0]
    np.testing.assert_allclose(end, [1.5, 0.2 - 0.6, -math.pi / 2], atol=1e-6)
    t = np.arange(0, route.duration_s(), 1 / 30)
    speed = np.hypot(*np.diff(route.poses(t)[:, :2], axis=0).T) * 30
    assert speed.max() <= 0.5 + 1e-6 and np.isclose(np.median(speed[speed > 0.45]), 0.5, atol=1e-3)


def test_route_speeds_pauses_and_heading():
    r = Route(
        (Waypoint(0.0, 0.0), Waypoint(3.0, 0.0, speed_m_s=1.5, pause_s=1.0), Waypoint(3.0, 3.0, speed_m_s=3.0)),
        start_s=0.5,
    )
    st = r.state(np.array([0.0, 1.0, 3.0, 4.0, 10.0]))  # walk 0.5-2.5 s, pause, run 3.5-4.5 s
    np.testing.assert_allclose(st.speed, [0.0, 1.5, 0.0, 3.0, 0.0])
    np.testing.assert_allclose(st.xy[1], [0.75, 0.0])
    np.testing.assert_allclose(st.xy[3], [3.0, 1.5], atol=1e-12)
    np.testing.assert_allclose(st.heading[1:4], [0.0, 0.0, math.pi / 2])
    np.testing.assert_allclose(st.distance[-1], 6.0)
    assert math.isclose(r.duration_s(), 0.5 + 2.0 + 1.0 + 1.0)


def test_person_legs_alternate_and_stay_near_the_centre():
    p = Person("p", Route((Waypoint(0.0, 0.0), Waypoint(10.0, 0.0, speed_m_s=1.2))))
    t = np.linspace(0.5, 5.0, 40)
    front = [np.array([leg.x for leg in p.legs(ti)]) - 1.2 * ti for ti in t]
    lead = np.array([f[0] - f[1] for f in front])
    assert lead.max() > 0.3 and lead.min() < -0.3  # the legs take turns in front
    assert np.all(np.abs(np.concatenate(front)) < p.radius)  # and stay within the footprint


def test_odometry_without_noise_is_the_truth_and_scale_error_scales_it():
    truth = RobotRoute((Drive(2.0, 0.4), Arc(1.0, 1.0, 0.4))).poses(np.arange(0, 10, 1 / 30))
    rel = truth - truth[0]
    odo = simulate_odometry(truth, QUIET, np.random.default_rng(1))
    np.testing.assert_allclose(odo, rel, atol=1e-9)
    scaled = simulate_odometry(truth, replace(QUIET, scale_error=0.03), np.random.default_rng(1))
    step_true = np.hypot(*np.diff(truth[:, :2], axis=0).T).sum()
    step_odo = np.hypot(*np.diff(scaled[:, :2], axis=0).T).sum()
    assert math.isclose(step_odo / step_true, 1.03, rel_tol=1e-9)


def test_odometry_step_errors_match_the_model_sigmas():
    n = 4000
    truth = np.column_stack([np.arange(n) * 0.01, np.zeros(n), np.zeros(n)])  # 1 cm per step
    noise = OdometryNoise(trans_frac=0.1, trans_floor_m=0.001, rot_frac=0.0, rot_per_m=0.5, rot_floor_rad=0.002)
    odo = simulate_odometry(truth, noise, np.random.default_rng(3125))
    th = odo[:, 2]
    dth = np.diff(th)
    steps = np.einsum(
        "nij,nj->ni",
        np.stack(
            [np.stack([np.cos(-th[:-1]), -np.sin(-th[:-1])], -1), np.stack([np.sin(-th[:-1]), np.cos(-th[:-1])], -1)],
            -2,
        ),
        np.diff(odo[:, :2], axis=0),
    )
    sxy, sth = noise.step_sigmas(np.array([0.01, 0.0, 0.0]))
    assert math.isclose(np.std(steps[:, 0] - 0.01), sxy, rel_tol=0.05)
    assert math.isclose(np.std(steps[:, 1]), sxy, rel_tol=0.05)
    assert math.isclose(np.std(dth), sth, rel_tol=0.05)
    assert abs(np.mean(steps[:, 0] - 0.01)) < 4 * sxy / math.sqrt(n)


def test_shipped_odometry_models_and_bad_input(tmp_path):
    assert load_odometry_model("default") == OdometryNoise()
    assert load_odometry_model("scale3pct").scale_error == 0.03
    with pytest.raises(InputError, match="not found"):
        load_odometry_model("no_such_model")
    bad = tmp_path / "bad.yaml"
    bad.write_text("format: probdet-odometry/1\ntrans_frac: -1\n")
    with pytest.raises(InputError, match=r"bad\.yaml: field 'trans_frac'"):
        load_odometry_model(bad)
    with pytest.raises(InputError, match="speed_m_s"):
        Drive(1.0, 0.0)
