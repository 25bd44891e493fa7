"""Per-person position filters: motion model, mode chain, face updates, association, touch constraint."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import linalg, stats

from probdet.errors import InputError
from probdet.partner import track as tk
from probdet.partner.association import match
from probdet.partner.evidence import run_evidence
from probdet.partner.map_cells import Cells
from probdet.partner.model import FUNCTIONS, Events, SensorModel

MODEL = SensorModel()


def with_tracking(**kw: float) -> SensorModel:
    tp = dataclasses.replace(MODEL.evidence.tracking, **kw)
    return dataclasses.replace(MODEL, evidence=dataclasses.replace(MODEL.evidence, tracking=tp))


def test_motion_model_is_the_exact_discretisation():
    # Van Loan: the continuous model (velocity OU, sway OU) integrated by a matrix exponential
    tp = MODEL.evidence.tracking
    dt = 0.7
    F, Q = tk.motion_model(dt, MODEL)
    beta, bh = 1.0 / tp.walk_speed_tau_s, 1.0 / tp.sway_tau_s
    for m, sv in enumerate((tp.stand_speed_sigma_m_s, tp.walk_speed_sigma_m_s)):
        A = np.zeros((7, 7))
        G = np.zeros((7, 7))
        for p, v in ((0, 2), (1, 3)):
            A[p, v], A[v, v] = 1.0, -beta
            G[v, v] = 2.0 * sv * sv * beta
        for h in (4, 5):
            A[h, h] = -bh
            G[h, h] = 2.0 * tp.sway_sigma_m**2 * bh
        M = np.block([[-A, G], [np.zeros((7, 7)), A.T]]) * dt
        E = linalg.expm(M)
        Fd = E[7:, 7:].T
        Qd = Fd @ E[:7, 7:]
        assert_allclose(F[m], Fd, atol=1e-12)
        assert_allclose(Q[m], Qd, atol=1e-12)


def test_mode_chain_rows_sum_to_one_and_compose():
    T1 = tk.mode_transition(0.4, MODEL)
    T2 = tk.mode_transition(0.8, MODEL)
    assert_allclose(T1.sum(axis=1), 1.0)
    assert_allclose(T1 @ T1, T2, atol=1e-12)  # a Markov chain in continuous time
    assert_allclose(tk.mode_transition(0.0, MODEL), np.eye(2))


def test_first_face_starts_a_track_at_the_report():
    tr, j = tk.update_face(tk.empty_tracks(), math.radians(30.0), 0.8, MODEL)
    assert j == 0 and len(tr) == 1
    b, r = tr.feet()
    # a broad prior and one report: the feet are where the face is, to a fraction of a millimetre
    assert abs(math.degrees(b[0]) - 30.0) < 0.05
    assert abs(r[0] - 0.8) < 1e-3
    assert_allclose(tr.mu.sum(axis=1), 1.0)
    # the position spread is the report's: face size (6 % of 0.8 m) dominates along the ray
    assert 0.03 < tr.position_sigma_m()[0] < 0.08


def test_reports_of_two_people_make_two_tracks():
    tr = tk.empty_tracks()
    rng = np.random.default_rng(1)
    for k in range(20):
        tr = tk.predict(tr, 0.2 * k, MODEL)
        for bdeg, r in ((30.0, 0.8), (-60.0, 0.45)):
            tr, _ = tk.update_face(tr, math.radians(bdeg + rng.normal(0, 1.0)), r + rng.normal(0, 0.03), MODEL)
    assert len(tr) == 2
    b, r = tr.feet()
    order = np.argsort(b)
    assert_allclose(np.degrees(b[order]), [-60.0, 30.0], atol=1.5)
    assert_allclose(r[order], [0.45, 0.8], atol=0.04)
    assert tr.n.tolist() == [20, 20]


def test_a_standing_persons_reports_are_averaged():
    # the spread after many reports of a standing person is far below one report's bearing sway
    rng = np.random.default_rng(2)
    tr = tk.empty_tracks()
    for k in range(40):
        tr = tk.predict(tr, 0.2 * k, MODEL)
        tr, _ = tk.update_face(tr, math.radians(rng.normal(0.0, 1.0)), 0.8 + rng.normal(0, 0.04), MODEL)
    xm, Pm = tr.mean()
    across = math.sqrt(Pm[0, 1, 1])  # the person stands on the x axis: y is across the ray
    assert across < 0.5 * math.hypot(0.8 * math.radians(1.0), MODEL.evidence.tracking.sway_sigma_m)
    assert tr.mu[0, 0] > 0.9  # standing


def _mixed_then_moved(tr: tk.Tracks, dt: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The IMM prediction written out: mixing, the standing mode's velocity reset, each mode's motion."""
    T = tk.mode_transition(dt, MODEL)
    c = tr.mu @ T
    w = tr.mu[:, :, None] * T[None] / c[:, None, :]
    x0 = np.einsum("nij,nik->njk", w, tr.x)
    d = tr.x[:, :, None, :] - x0[:, None, :, :]
    P0 = np.einsum("nij,nikl->njkl", w, tr.P) + np.einsum("nij,nijk,nijl->njkl", w, d, d)
    x0[:, 0, 2:4] = 0.0
    P0[:, 0, 2:4, :] = 0.0
    P0[:, 0, :, 2:4] = 0.0
    P0[:, 0, [2, 3], [2, 3]] = MODEL.evidence.tracking.stand_speed_sigma_m_s**2
    F, Q = tk.motion_model(dt, MODEL)
    return (np.einsum("mij,nmj->nmi", F, x0), np.einsum("mij,nmjk,mlk->nmil", F, P0, F) + Q, c)


def test_prediction_and_face_update_are_the_written_out_extended_imm():
    """Predict: mixing, a standing mode without inherited velocity, each mode's motion. Face update:
    each mode's extended Kalman filter (Jacobian of the face model, bearing residual wrapped,
    Joseph form, gain by an explicit inverse here) and the modes weighted by their likelihoods."""
    rng = np.random.default_rng(4)
    tr = tk.empty_tracks()
    for k in range(6):
        tr = tk.predict(tr, 0.3 * k, MODEL)
        tr, _ = tk.update_face(tr, math.radians(178.0 + rng.normal(0, 2.0)), 0.9 + rng.normal(0, 0.03), MODEL)
    x_ref, P_ref, c = _mixed_then_moved(tr, 0.4)
    pred = tk.predict(tr, tr.t_s + 0.4, MODEL)
    assert_allclose(pred.x, x_ref, rtol=1e-9, atol=1e-12)
    assert_allclose(pred.P, P_ref, rtol=1e-9, atol=1e-12)
    assert_allclose(pred.mu, c, rtol=1e-12)
    bearing, rng_m = math.radians(-179.0), 0.93  # across the +-pi seam from the track's bearing
    out, j = tk.update_face(pred, bearing, rng_m, MODEL)
    assert j == 0 and len(out) == 1
    f = MODEL.functions.face
    R = np.diag([f.bearing_sigma_rad**2, float(f.range_sigma(rng_m)) ** 2])
    x, P = pred.x[0], pred.P[0]
    X, Y = x[:, 0] + x[:, 4], x[:, 1] + x[:, 5]
    r, g = np.hypot(X, Y), np.exp(x[:, 6])
    H = np.zeros((2, 2, 7))
    H[:, 0, [0, 4]] = (-Y / r**2)[:, None]
    H[:, 0, [1, 5]] = (X / r**2)[:, None]
    H[:, 1, [0, 4]] = (g * X / r)[:, None]
    H[:, 1, [1, 5]] = (g * Y / r)[:, None]
    H[:, 1, 6] = g * r
    nu = np.stack([np.angle(np.exp(1j * (bearing - np.arctan2(Y, X)))), rng_m - g * r], axis=1)
    assert np.all(np.abs(nu[:, 0]) < 0.2)  # wrapped
    S = H @ P @ H.transpose(0, 2, 1) + R
    K = P @ H.transpose(0, 2, 1) @ np.linalg.inv(S)
    A = np.eye(7) - K @ H
    assert_allclose(out.x[0], x + (K @ nu[..., None])[..., 0], rtol=1e-9, atol=1e-12)
    assert_allclose(out.P[0], A @ P @ A.transpose(0, 2, 1) + K @ R @ K.transpose(0, 2, 1), rtol=1e-9, atol=1e-12)
    like = np.exp(-0.5 * np.einsum("mi,mij,mj->m", nu, np.linalg.inv(S), nu)) / np.sqrt(np.linalg.det(S))
    assert_allclose(out.mu[0], pred.mu[0] * like / (pred.mu[0] @ like), rtol=1e-9)


def test_touch_constraint_is_the_truncated_gaussian():
    # one track straddling the reach: its feet range after the touch has the truncated moments
    x = np.zeros((1, 2, 7))
    x[0, :, 0] = 0.52  # on the x axis, at 0.52 m
    P = np.tile(np.eye(7) * 1e-4, (1, 2, 1, 1))
    P[0, :, 0, 0] = 0.04**2
    tr = tk.Tracks(0.0, x, P, np.array([[0.5, 0.5]]), np.zeros(1), np.ones(1, dtype=int))
    out, j = tk.constrain_reach(tr, 0.0, MODEL)
    assert j == 0
    a = MODEL.functions.tactile.range_m
    expected = stats.truncnorm(-np.inf, (a - 0.52) / 0.04, loc=0.52, scale=0.04)
    assert_allclose(out.x[0, :, 0], expected.mean(), rtol=1e-9)
    assert_allclose(out.P[0, :, 0, 0], expected.var(), rtol=1e-6)
    assert_allclose(out.x[0, :, 1:], 0.0, atol=1e-12)  # uncorrelated components do not move
    # a sensor on the far side credits nobody
    _, j2 = tk.constrain_reach(tr, math.pi, MODEL)
    assert j2 == -1


def test_uncertain_tracks_are_dropped():
    tr, _ = tk.update_face(tk.empty_tracks(), 0.0, 2.0, MODEL)
    assert len(tk.prune(tk.predict(tr, 0.5, MODEL), MODEL)) == 1
    assert len(tk.prune(tk.predict(tr, 60.0, MODEL), MODEL)) == 0


def test_the_partner_is_located_by_its_track():
    # a caller standing 0.8 m away at 10 deg, seen and heard: the reported position is the filter's
    rows = []
    rng = np.random.default_rng(3)
    for k in range(60):
        t = 0.2 * k
        rows.append((t, "face", 10.0 + rng.normal(0, 1.0), 0.8 + rng.normal(0, 0.04), 0))
        if k % 10 == 5:
            rows.append((t, "speech", math.nan, math.nan, 0))
            rows.append((t, "sound", 10.0, math.nan, 0))
    rows.sort(key=lambda r: (r[0], FUNCTIONS.index(r[1])))
    t, f, b, r, s = zip(*rows, strict=True)
    ev = Events(
        t=np.array(t),
        function=np.array([FUNCTIONS.index(x) for x in f]),
        bearing_rad=np.deg2rad(np.array(b)),
        range_m=np.array(r),
        stimulus=np.array(s),
    )
    cells = Cells.default()
    out = run_evidence(ev, cells, MODEL, np.arange(0.0, 12.0))
    assert out.band[-1] == 1 and cells.sector_centres_deg[out.sector[-1]] == 15.0
    assert abs(math.degrees(out.bearing_rad[-1]) - 10.0) < 1.0
    assert abs(out.range_m[-1] - 0.8) < 0.04
    again = run_evidence(ev, cells, MODEL, np.arange(0.0, 12.0))
    assert np.array_equal(out.band, again.band) and np.array_equal(out.bearing_rad, again.bearing_rad, equal_nan=True)


def test_tracking_parameters_are_validated():
    with pytest.raises(InputError):
        with_tracking(gate_chi2=0.0)
    with pytest.raises(InputError):
        with_tracking(min_touch_weight=2.0)


def test_one_report_is_matched_as_in_the_general_rounds():
    """``match``'s one-report shortcut against its rounds (a second report gated nowhere leaves them unchanged)."""
    rng = np.random.default_rng(5)
    for _ in range(200):
        n = int(rng.integers(1, 6))
        gated = rng.random((1, n)) < 0.6
        score = np.round(rng.normal(size=(1, n)), 1)  # ties too
        rank = score + rng.normal()
        two = match(np.vstack([gated, np.zeros((1, n), bool)]), np.vstack([score, score]), np.vstack([rank, rank]))
        assert match(gated, score, rank).tolist() == two[:1].tolist()
        if not gated.any():
            assert match(gated, score, rank).tolist() == [-1]
