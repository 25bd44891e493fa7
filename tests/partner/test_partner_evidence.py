"""Our evidence grid: report update, spread, free space, decay, silence, clamping, attitudes, choice."""

from __future__ import annotations

import math
import re
from dataclasses import replace

import numpy as np
from numpy.testing import assert_allclose
from scipy import stats

from probdet.partner import evidence as ev
from probdet.partner import grid
from probdet.partner.map_cells import Cells
from probdet.partner.model import FACE, FUNCTIONS, SOUND, TACTILE, Events, EvidenceParams, SensorModel

CELLS = Cells.default()
MODEL = SensorModel()
CTX = ev.make_context(CELLS, MODEL)
J = {k: k + 12 for k in range(-12, 12)}


def events(rows: list[tuple[float, str, float, float, int]]) -> Events:
    t, f, b, r, s = zip(*rows, strict=True)
    return Events(
        t=np.array(t, float),
        function=np.array([FUNCTIONS.index(x) for x in f]),
        bearing_rad=np.deg2rad(np.array(b, float)),
        range_m=np.array(r, float),
        stimulus=np.array(s),
    )


def feed(ev_log: Events, until: float | None = None) -> ev.GridState:
    st = ev.initial_state(CTX)
    for i in range(len(ev_log)):
        st = ev.advance(st, float(ev_log.t[i]), CTX)
        st, _ = ev.update(st, ev_log, i, CTX)
    return ev.advance(st, until if until is not None else st.t_s, CTX)


def test_a_face_report_raises_the_cells_its_error_covers():
    st = feed(events([(0.0, "face", 30.0, 0.85, 0)]))
    f = MODEL.functions.face
    sig_r = math.hypot(f.range_sigma_m + f.range_sigma_per_m2 * 0.85**2, f.range_rel_sigma * 0.85)
    # independent: Gaussian masses per sector and band, then log(1 + (e^hit - 1) w)
    sec = stats.norm.cdf(np.deg2rad(37.5), np.deg2rad(30), f.bearing_sigma_rad) - stats.norm.cdf(
        np.deg2rad(22.5), np.deg2rad(30), f.bearing_sigma_rad
    )
    band = stats.norm.cdf(1.2, 0.85, sig_r) - stats.norm.cdf(0.5, 0.85, sig_r)
    expected = math.log1p(math.expm1(1.0) * sec * band)
    assert_allclose(st.L[FACE, 1, J[2]], expected, rtol=1e-9)
    assert st.L[FACE, 1, J[2]] > 0.99  # almost all the mass is in one cell
    assert np.count_nonzero(st.L[FACE] > 1e-3) == 1
    assert np.all(st.L[[0, 1, 2]] == 0)  # other functions untouched


def test_the_spread_follows_the_localisation_error():
    near = ev.report_mass(FACE, math.radians(30.0), 0.85, CTX)
    far = ev.report_mass(FACE, math.radians(30.0), 3.55, CTX)  # sigma_r grows as r^2, straddles 3.6 m
    assert np.count_nonzero(far > 0.05) > np.count_nonzero(near > 0.05)
    assert far.max() < near.max()
    sound = ev.report_mass(SOUND, math.radians(30.0), math.nan, CTX)  # bearing only: along the ray
    assert_allclose(sound.sum(axis=1)[:3], [0.5 / 3.0, 0.7 / 3.0, 1.8 / 3.0], atol=1e-12)
    assert sound[3].sum() == 0.0  # sound does not hear beyond 3 m
    touch = ev.report_mass(TACTILE, math.radians(45.0), math.nan, CTX)
    assert touch[1:].sum() == 0.0 and touch[0].argmax() == J[3]  # touch is intimate


def test_free_space_in_front_of_a_located_face():
    st = feed(events([(0.0, "face", 0.0, 2.4, 0)]))
    L = st.L[FACE]
    assert L[2, J[0]] > 0.9  # the face's own cell
    assert L[0, J[0]] < -0.9 and L[1, J[0]] < -0.9  # the line of sight in front of it is free
    assert L[3, J[0]] > -1e-6  # behind the face: unknown, untouched
    assert np.all(L[:, J[6]] == 0)  # other directions untouched
    # a face at 0.55 m: the person's own body fills the intimate band, which is not cleared
    st = feed(events([(0.0, "face", 0.0, 0.55, 0)]))
    assert st.L[FACE, 0, J[0]] > -0.05


def test_a_face_in_a_cell_seen_free_first_forgets_that_share_of_its_emptiness():
    # two faces at 2.4 m clear the personal cell in front; a third face at 0.85 m lands in it
    seen = [(0.0, "face", 0.0, 2.4, 0), (0.2, "face", 0.0, 2.4, 0)]
    before = feed(events(seen), until=0.4).L[FACE, 1, J[0]]
    assert before < -1.5  # seen free twice
    after = feed(events([*seen, (0.4, "face", 0.0, 0.85, 0)])).L[FACE, 1, J[0]]
    w = ev.report_mass(FACE, 0.0, 0.85, CTX)[1, J[0]]
    free = grid.face_free_space(0.0, 0.85, CTX)[1, J[0]]  # the report's own free space (~0 in its cell)
    expected = before * (1.0 - w) + math.log1p(math.expm1(1.0) * w) - free
    assert_allclose(after, expected, rtol=1e-9)
    assert after > 0.8  # without forgetting: before + 1 < -0.5, the person's cell still looks empty
    # positive evidence is not scaled: a second face in an occupied cell just adds
    one = feed(events([(0.0, "face", 0.0, 0.85, 0)])).L[FACE, 1, J[0]]
    two = feed(events([(0.0, "face", 0.0, 0.85, 0), (0.0, "face", 0.0, 0.85, 0)])).L[FACE, 1, J[0]]
    assert_allclose(two, 2 * one, rtol=1e-9)


def test_relaxation_is_exact_however_the_interval_is_cut():
    st = feed(events([(0.0, "face", 30.0, 0.85, 0), (0.0, "tactile", 45.0, math.nan, 1)]))
    once = ev.advance(st, 6.0, CTX)
    twice = ev.advance(ev.advance(st, 2.5, CTX), 6.0, CTX)
    assert_allclose(once.L, twice.L, rtol=1e-12)
    assert_allclose(once.L[FACE], st.L[FACE] * math.exp(-6.0 / 8.0), rtol=1e-12)  # tau_face = 8 s
    assert_allclose(once.L[TACTILE], st.L[TACTILE] * math.exp(-6.0 / 6.0), rtol=1e-12)
    assert_allclose(once.comfort, st.comfort * math.exp(-6.0 / 20.0), rtol=1e-12)


def test_silence_lowers_covered_cells_only():
    st = feed(events([(0.0, "face", 30.0, 0.85, 0)]), until=3.0)
    C = ev.components(st, CTX)
    f = MODEL.evidence.functions.face
    expected = np.clip(st.L[FACE, 1, J[2]] - f.silence(3.0), f.clamp_min, f.clamp_max)
    assert_allclose(C[FACE, 1, J[2]], expected, rtol=1e-12)
    q, T, lam, d = 0.25, 1.5, 4.25, 3.0 - 0.2  # the closed form of the model's silence
    assert_allclose(f.silence(3.0), -math.log(q * math.exp(-d / T) + (1 - q) * math.exp(-lam * d)), rtol=1e-12)
    # face covers 61 % of the public band's area (4.5 of 5 m), sound none of it
    assert_allclose(C[FACE, 3, J[-6]], -min(0.605 * f.silence(3.0), 2.0), rtol=2e-3)
    assert C[SOUND, 3, J[-6]] == 0.0
    assert C[TACTILE].min() == 0.0  # touch has no silence: not touching says nothing
    # a later report in the cell resets its silence
    assert f.silence(0.0) == 0.0


def test_clamping():
    rows = [(0.2 * i, "face", 30.0, 0.85, 0) for i in range(40)]
    st = feed(events(rows))
    C = ev.components(st, CTX)
    assert_allclose(C[FACE, 1, J[2]], MODEL.evidence.functions.face.clamp_max)
    assert np.all(st.L[FACE] >= MODEL.evidence.functions.face.clamp_min)
    p = ev.occupancy(st, CTX)
    assert p.max() <= 1 / (1 + math.exp(-MODEL.evidence.log_odds_max)) + 1e-12
    # long silence everywhere else bottoms out at the clamps, not below
    far = ev.advance(st, 200.0, CTX)
    assert ev.components(far, CTX)[FACE].min() >= MODEL.evidence.functions.face.clamp_min
    assert ev.occupancy(far, CTX).min() >= 1 / (1 + math.exp(-MODEL.evidence.log_odds_min)) - 1e-12


def test_touch_stimuli_are_signed_and_credited_to_the_toucher():
    base = [(0.2 * i, "face", 30.0, 0.45, 0) for i in range(10)] + [(0.2 * i, "face", -90.0, 0.8, 0) for i in range(10)]
    pat = feed(events(sorted([*base, (2.0, "tactile", 45.0, math.nan, 1)], key=lambda r: r[0])))
    hit = feed(events(sorted([*base, (2.0, "tactile", 45.0, math.nan, -1)], key=lambda r: r[0])))
    assert pat.comfort[0, J[2]] > 0.4 and hit.comfort[0, J[2]] < -0.4
    assert pat.comfort[1, J[2]] == pat.comfort[0, J[2]]  # within reach: the toucher may step back
    assert_allclose(pat.comfort[2:, J[2]], pat.comfort[0, J[2]])  # every band: the toucher may step back anywhere
    assert abs(pat.comfort[0, J[-6]]) < 1e-3  # not the other person
    F_pat, _ = ev.friendliness_map(pat, CTX)
    F_hit, _ = ev.friendliness_map(hit, CTX)
    assert F_pat.argmax() == np.ravel_multi_index((0, J[2]), CELLS.shape)
    assert F_hit[0, J[2]] < -0.5 < F_hit[1, J[-6]]  # the teaser is the least friendly


def test_a_stimulus_near_nobody_credits_nobody():
    st = feed(events([(0.0, "tactile", 45.0, math.nan, 1)]))
    assert st.comfort.max() < 0.5 * MODEL.evidence.comfort_gain


def test_choice_needs_occupancy_and_keeps_the_partner_with_hysteresis():
    F = np.zeros(CELLS.shape)
    p = np.full(CELLS.shape, 0.9)
    F[1, 5], F[1, 6] = 0.6, 0.7
    params = EvidenceParams()
    assert ev.choose(F, p, (1, 5), params) == (1, 5)
    F[1, 6] = 0.6 + params.switch_margin - 0.01
    assert ev.choose(F, p, (1, 5), params) == (1, 5)  # not beaten by the margin
    F[1, 6] = 0.6 + params.switch_margin + 0.01
    assert ev.choose(F, p, (1, 5), params) == (1, 6)  # beaten by more than the margin
    p[1, 6] = 0.3
    assert ev.choose(F, p, (-1, -1), params) == (1, 5)  # (1, 6) is probably empty
    assert ev.choose(np.full(CELLS.shape, 0.1), p, (-1, -1), params) == (-1, -1)


def test_a_switch_needs_the_lead_to_last_the_dwell():
    F = np.zeros(CELLS.shape)
    p = np.full(CELLS.shape, 0.9)
    params = replace(EvidenceParams(), switch_dwell_s=2.0)
    F[1, 5], F[1, 6] = 0.5, 0.5 + params.switch_margin + 0.1
    assert ev.beaten(F, p, (1, 5), params)
    assert ev.choose(F, p, (1, 5), params, beaten_s=1.0) == (1, 5)  # a dip of one step
    assert ev.choose(F, p, (1, 5), params, beaten_s=2.0) == (1, 6)  # a lead that lasts
    assert ev.choose(F, p, (1, 5), replace(params, switch_dwell_s=0.0), beaten_s=0.0) == (1, 6)
    F[1, 6] = 0.5 + params.switch_margin - 0.1
    assert not ev.beaten(F, p, (1, 5), params)
    F[1, 5] = 0.1  # below release_threshold: a partner who fades out is released at once, dwell or not
    assert not ev.beaten(F, p, (1, 5), params)
    assert ev.choose(F, p, (1, 5), params, beaten_s=0.0) == (1, 6)
    assert not ev.beaten(F, p, (-1, -1), params)


def test_a_new_partner_is_held_through_its_own_first_dip():
    """The count of a lead starts again with every partner: the lead that made the switch is not the new
    partner's, so a one-step dip right after the switch does not switch back."""
    params = replace(EvidenceParams(), switch_dwell_s=2.0)
    p = np.full(CELLS.shape, 0.9)
    a, b = (1, 5), (1, 9)

    def maps(fa: float, fb: float) -> np.ndarray:
        F = np.zeros(CELLS.shape)
        F[a], F[b] = fa, fb
        return F

    cell, since, chosen = a, math.inf, []
    for t, (fa, fb) in enumerate([(0.5, 1.2), (0.5, 1.2), (1.2, 0.5), (1.2, 0.5), (1.2, 0.5)], start=1):
        cell, since = ev.choose_step(maps(fa, fb), p, cell, params, None, float(t), 1.0, since)
        chosen.append(cell)
    # b leads for two steps and takes over; a leads back for two steps and takes over again, not at once
    assert chosen == [a, b, b, a, a]


def test_a_pat_takes_over_without_the_dwell():
    params = replace(EvidenceParams(), switch_dwell_s=2.0)
    F = np.zeros(CELLS.shape)
    p = np.full(CELLS.shape, 0.9)
    F[1, 5], F[0, 12] = 0.5, 0.5 + params.switch_margin + 0.6
    patted = np.zeros(CELLS.shape, dtype=bool)
    assert ev.choose(F, p, (1, 5), params, beaten_s=1.0, patted=patted) == (1, 5)  # a lead of faces: wait
    patted[0, 13] = True  # the touch credited beside the leading cell
    assert ev.choose(F, p, (1, 5), params, beaten_s=1.0, patted=patted) == (0, 12)  # a pat: at once
    patted[:] = False
    patted[1, 5] = True  # a pat of the partner itself waives nothing for another cell
    assert ev.choose(F, p, (1, 5), params, beaten_s=1.0, patted=patted) == (1, 5)
    prev = {"comfort": np.zeros(CELLS.shape)}
    now = {"comfort": np.where(np.arange(24) == 7, 0.3, 0.0)[None, :].repeat(4, 0)}
    assert ev.pats(now, prev, 1.0, params)[:, 7].all() and not ev.pats(now, prev, 1.0, params)[:, 6].any()
    assert not ev.pats(now, None, 1.0, params).any()


def test_the_dwell_only_removes_switches():
    """A partner held through a dip is the same partner: with the dwell the grid changes partner no more often,
    and with no dwell it chooses exactly as a grid that switches at once."""
    from probdet.sim.interaction_generator import generate_interaction

    run = generate_interaction("interaction_two_callers", 3).as_run()

    def changes(dwell: float) -> tuple[np.ndarray, int]:
        model = replace(MODEL, evidence=replace(MODEL.evidence, switch_dwell_s=dwell))
        tr = ev.run_evidence(run.events, run.meta.cells, model, run.steps_t)
        cell = tr.band * 100 + tr.sector
        return cell, int(np.count_nonzero((cell[1:] != cell[:-1]) & (cell[1:] >= 0) & (cell[:-1] >= 0)))

    at_once, n_at_once = changes(0.0)
    tiny, _ = changes(1e-9)  # any lead lasts one step: the same choices
    held, n_held = changes(3.0)
    np.testing.assert_array_equal(at_once, tiny)
    assert n_held <= n_at_once


def test_run_evidence_follows_a_caller_and_explains_why():
    rows = [(0.2 * i, "face", 30.0 + 0.5 * math.sin(i), 0.8, 0) for i in range(30)]
    rows += [
        (1.0, "sound", 31.0, math.nan, 0),
        (1.2, "speech", math.nan, math.nan, 0),
        (3.0, "face", -100.0, 2.5, 0),
        (4.0, "tactile", 45.0, math.nan, 1),
    ]
    rows.sort(key=lambda r: r[0])
    track = ev.run_evidence(events(rows), CELLS, MODEL, np.arange(0.0, 12.0), explain=True, maps=True)
    assert (track.band[2], track.sector[2]) == (1, J[2])
    assert_allclose(np.rad2deg(track.bearing_rad[5]), 30.0, atol=1.0)
    assert_allclose(track.range_m[5], 0.8, atol=0.05)
    assert track.maps.shape == (12, 4, 24) and track.maps[5, 1, J[2]] == track.friendliness[5]
    assert "speech@1.2" in track.explanations[2] and "tactile comfortable@4" in track.explanations[5]
    assert track.explanations[0].startswith("t=0: nobody")
    # the face stops after 5.8 s: the partner is kept through a short silence (a look away),
    # released once the cell is probably empty
    assert track.band[6] == 1 and np.all(track.band[9:] == -1)


def test_nobody_is_explained_by_the_occupancy_of_the_friendliest_cell():
    # a lone comfortable pat: comfort makes the touched side's cells the friendliest, but without a face nothing
    # says a person stands there (p < 0.5), so nobody is chosen, and the explanation must say why
    track = ev.run_evidence(
        events([(0.5, "tactile", 90.0, math.nan, 1)]), CELLS, MODEL, np.array([1.0]), explain=True, maps=True
    )
    assert track.band[0] == -1
    note = track.explanations[0]
    top = divmod(int(np.argmax(track.maps[0])), CELLS.shape[1])
    m = re.search(r"; the friendliest cell, (.+) F=([0-9.]+), has p=([0-9.]+)\)$", note)
    assert note.startswith("t=1: nobody (no cell has occupancy p >= 0.5") and m is not None, note
    assert m.group(1) == CELLS.label(*top) and top[0] == 0 and abs(int(m.group(1).split()[1]) - 90) <= 45
    assert_allclose(float(m.group(2)), track.maps[0][top], atol=5e-4)
    assert 0 < float(m.group(3)) < MODEL.evidence.min_occupancy


def test_a_call_act_is_a_rise_of_engagement_or_comfort_or_a_steady_face_seen_now():
    params = EvidenceParams()
    z = np.zeros(CELLS.shape)
    prev = {"attention": z, "engagement": z + 0.5, "comfort": z + 0.5}
    # left to themselves, the attitudes relax over the step (1 s): no act
    eng, com, att = (
        z + 0.5 * math.exp(-1.0 / params.engagement_tau_s),
        z + 0.5 * math.exp(-1.0 / params.comfort_tau_s),
        z.copy(),
    )
    eng[1, 3] = 0.6  # words: engagement above its decayed value
    com[0, 7] = 0.7  # a pat
    att[2, 9] = att[2, 11] = 1.0  # faces turned steadily to the robot; only the first seen since the last step
    seen = np.zeros(CELLS.shape, dtype=bool)
    seen[2, 9] = True
    last = ev.calls(
        {"attention": att, "engagement": eng, "comfort": com}, prev, seen, np.full(CELLS.shape, 1.0), 5.0, 1.0, params
    )
    assert set(zip(*np.nonzero(last == 5.0), strict=True)) == {(1, 3), (0, 7), (2, 9)}
    assert np.all(last[last != 5.0] == 1.0)


def test_a_partner_who_has_just_called_stays_chosen_through_a_short_silence():
    """A person at 1 m faces the robot steadily, at 2.5 faces a second, for 10 s, is unseen for 3.4 s, then seen
    again: a partner who made a call act within call_hold_s keeps qualifying down to call_occupancy, so it is
    kept further into the silence; once the hold is over it is dropped as before."""
    rng = np.random.default_rng(1)
    rows = [(0.4 * i, "face", 30.0 + rng.normal(0, 1), 1.0 + rng.normal(0, 0.03), 0) for i in range(1, 26)]
    rows += [(13.0 + 0.4 * i, "face", 30.0 + rng.normal(0, 1), 1.0 + rng.normal(0, 0.03), 0) for i in range(15)]
    steps = np.arange(0.0, 16.0, 0.25)
    chosen = {}
    for hold in (MODEL.evidence.call_hold_s, 0.0):
        model = replace(MODEL, evidence=replace(MODEL.evidence, call_hold_s=hold))
        band = ev.run_evidence(events(rows), CELLS, model, steps).band
        silent = (steps > 10.0) & (steps < 13.0)
        chosen[hold] = steps[silent & (band >= 0)]
    held, plain = chosen[MODEL.evidence.call_hold_s], chosen[0.0]
    assert plain.size and held.max() > plain.max()  # kept longer into the silence
    assert held.max() < 10.0 + MODEL.evidence.call_hold_s  # but not past the hold


def test_near_max_at_reads_one_cell_of_near_max():
    from probdet.partner.grid_readout import near_max, near_max_at

    x = np.random.default_rng(5).normal(size=CELLS.shape)
    full = near_max(x)
    for cell in [(0, 0), (0, 23), (1, 12), (3, 0), (3, 23), (2, 7)]:
        assert near_max_at(x, cell) == full[cell]
