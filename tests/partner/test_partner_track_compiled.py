"""The position filters' compiled twins (:mod:`probdet.partner._track_compiled`) against their numpy forms."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from probdet._jit import numba_available
from probdet.partner import track as tk
from probdet.partner.evidence import run_evidence
from probdet.partner.model import SensorModel
from probdet.partner.track_motion import prediction
from probdet.sim.interaction_generator import generate_interaction

pytestmark = pytest.mark.skipif(not numba_available(), reason="numba is not installed: only the numpy forms run")

MODEL = SensorModel()
TP = MODEL.evidence.tracking
FACE = MODEL.functions.face


def _tracks(rng: np.random.Generator, n: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """n people around the robot, both modes, with covariances of a few reports' worth."""
    b, r = rng.uniform(-math.pi, math.pi, n), rng.uniform(0.4, 4.0, n)
    x = np.zeros((n, 2, 7))
    x[:, :, 0], x[:, :, 1] = (r * np.cos(b))[:, None], (r * np.sin(b))[:, None]
    x[:, 1, 2:4] = rng.normal(0.0, 0.5, (n, 2))
    x[:, :, 4:6] = rng.normal(0.0, 0.02, (n, 2, 2))
    x[:, :, 6] = rng.normal(0.0, 0.05, (n, 2))
    A = rng.normal(0.0, 0.1, (n, 2, 7, 7))
    P = A @ np.swapaxes(A, -1, -2) + np.diag([0.01, 0.01, 0.05, 0.05, 0.0006, 0.0006, 0.003])
    mu = rng.dirichlet([2.0, 1.0], n)
    return x, P, mu


def test_with_numba_the_filters_run_their_compiled_twins():
    assert tk._predict is tk._track_compiled.predict_loop
    assert tk._faces is tk._track_compiled.faces_loop


def test_the_compiled_prediction_is_the_numpy_one():
    rng = np.random.default_rng(1)
    x, P, mu = _tracks(rng, 6)
    mu[0] = [1.0, 0.0]  # one mode only
    for dt in (0.02, 0.2, 1.0, 7.5):
        F, Q, T = prediction(dt, TP)
        want = tk._predict_numpy(x, P, mu, F, Q, T)
        got = tk._track_compiled.predict_loop(x, P, mu, F, Q, T)
        for g, w in zip(got, want, strict=True):
            assert_allclose(g, w, rtol=1e-9, atol=1e-12)
        assert_allclose(got[1], np.swapaxes(got[1], -1, -2), atol=0.0)  # exactly symmetric


@pytest.mark.parametrize("seed", range(6))
def test_the_compiled_face_frame_is_the_numpy_one(seed):
    """Reports near tracks (some two to one track), new people, bearings across the +-pi seam, no tracks."""
    rng = np.random.default_rng(seed)
    n = [0, 1, 3, 5, 8, 2][seed]
    x, P, mu = _tracks(rng, n)
    if n:
        x[0, :, 0], x[0, :, 1] = -2.0, 1e-3 * (seed - 2)  # a person on the seam
    feet = x[:, 0, :2] + x[:, 0, 4:6]
    pick = rng.integers(0, max(n, 1), 3)
    zb = np.r_[np.arctan2(feet[pick, 1], feet[pick, 0]) if n else [], rng.uniform(-math.pi, math.pi, 2)]
    zr = np.r_[np.hypot(feet[pick, 0], feet[pick, 1]) if n else [], rng.uniform(0.5, 4.0, 2)]
    zb = np.remainder(zb + rng.normal(0.0, 0.01, zb.size) + math.pi, 2 * math.pi) - math.pi
    zr = zr + rng.normal(0.0, 0.03, zr.size)
    P0, mu0 = tk._new_track(FACE.range_rel_sigma, TP)
    args = (x, P, mu, zb, zr, FACE.bearing_sigma_rad**2, FACE.range_sigma_m, FACE.range_sigma_per_m2, TP.gate_chi2)
    want = tk._faces_numpy(*args, P0, mu0)
    got = tk._track_compiled.faces_loop(*args, P0, mu0)
    assert got[4] and want[4]
    assert_array_equal(got[0], want[0])
    for g, w in zip(got[1:4], want[1:4], strict=True):
        assert_allclose(g, w, rtol=1e-9, atol=1e-12)
    assert (want[0] < n).any() if n else (want[0] >= 0).all()  # not vacuous: reports join tracks, or start them
    assert len(set(want[0].tolist())) == zb.size  # each track takes at most one report


def test_the_evidence_grid_gives_the_same_choices_with_the_numpy_forms(monkeypatch):
    run = generate_interaction("interaction_two_callers", 0).as_run()
    fast = run_evidence(run.events, run.meta.cells, MODEL, run.steps_t)
    monkeypatch.setattr(tk, "_predict", tk._predict_numpy)
    monkeypatch.setattr(tk, "_faces", tk._faces_numpy)
    slow = run_evidence(run.events, run.meta.cells, MODEL, run.steps_t)
    assert (slow.band >= 0).sum() > 20  # somebody is chosen and located
    assert_array_equal(fast.band, slow.band)
    assert_array_equal(fast.sector, slow.sector)
    for f in ("bearing_rad", "range_m", "friendliness"):
        assert_allclose(getattr(fast, f), getattr(slow, f), rtol=1e-9, atol=1e-12, equal_nan=True)
