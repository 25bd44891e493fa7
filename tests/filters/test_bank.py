"""Births and deaths: the TrackBank and the row helpers."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from probdet.errors import InputError
from probdet.filters import (
    GaussianState,
    IMMState,
    TrackBank,
    assign,
    concatenate,
    imm_predict,
    imm_update,
    predict,
    take,
    update,
)
from probdet.filters.bank import assign_many

F = np.array([[1.0, 0.1], [0.0, 1.0]])
Q = 0.01 * np.eye(2)
H = np.array([[1.0, 0.0]])


def _rows(rng: np.random.Generator, k: int) -> GaussianState:
    return GaussianState(rng.normal(size=(k, 2)), np.tile(np.diag([0.5, 2.0]), (k, 1, 1)))


def _step(bank: TrackBank, z: np.ndarray, R: np.ndarray, seen: np.ndarray) -> TrackBank:
    s = predict(bank.state, F, Q, mask=bank.alive)
    s, _ = update(s, z, H, R, mask=bank.alive & seen)
    return bank.with_state(s)


def test_births_and_deaths_keep_survivors_bit_identical() -> None:
    """A churning bank and one where nobody dies or is born give the survivors the same bits."""
    rng = np.random.default_rng(6021)
    empty = TrackBank.empty(GaussianState.broadcast(np.zeros(2), np.eye(2), N=1), capacity=24)
    churn, ids = empty.spawn(_rows(rng, 12))
    steady = churn
    for step in range(40):
        C = churn.capacity
        z = rng.normal(size=(C, 1))
        R = (0.1 + 0.05 * np.arange(C)).reshape(C, 1, 1)  # per-slot measurement noise
        seen = rng.random(C) < 0.8
        churn, steady = _step(churn, z, R, seen), _step(steady, z, R, seen)
        if step % 8 == 3:  # two deaths and a few births, in the churning bank only
            live = churn.live_ids()
            before = churn.state
            churn = churn.kill(rng.choice(live, size=2, replace=False))
            assert churn.state is before  # a death does not touch the state arrays
            survivors = churn.alive.copy()
            churn, _ = churn.spawn(_rows(rng, int(rng.integers(1, 4))))
            assert churn.capacity == C  # no growth: the slots keep their positions
            assert np.array_equal(churn.state.x[survivors], before.x[survivors])
            assert np.array_equal(churn.state.P[survivors], before.P[survivors])
        both = np.isin(churn.ids, steady.ids) & churn.alive
        assert np.array_equal(churn.state.x[both], steady.state.x[both])
        assert np.array_equal(churn.state.P[both], steady.state.P[both])
    assert len(set(churn.live_ids().tolist())) == churn.n_alive  # ids unique
    assert 2 <= both.sum() < 12  # some of the first tracks died, some survived every churn


def test_growth_copies_survivors_and_matches_singleton_runs() -> None:
    rng = np.random.default_rng(99)
    bank = TrackBank.empty(GaussianState.broadcast(np.zeros(2), np.eye(2), N=1), capacity=3)
    bank, ids = bank.spawn(_rows(rng, 3))
    alone = {int(i): take(bank.state, bank.slots([i])) for i in ids}
    for step in range(20):
        z = rng.normal(size=(bank.capacity, 1))
        bank = _step(bank, z, 0.2 * np.ones((bank.capacity, 1, 1)), np.ones(bank.capacity, bool))
        for i, a in alone.items():
            slot = bank.slots([i])
            a, _ = update(predict(a, F, Q), z[slot], H, np.array([[0.2]]))
            alone[i] = a
            assert_allclose(bank.state.x[slot], a.x, rtol=1e-13, atol=1e-15)  # batch size: rounding only
            assert_allclose(bank.state.P[slot], a.P, rtol=1e-13, atol=1e-15)
        if step == 10:
            before = bank
            bank, new = bank.spawn(_rows(rng, 2))  # no free slot: the capacity doubles
            assert bank.capacity == 6
            assert np.array_equal(bank.state.x[:3], before.state.x) and np.array_equal(bank.state.P[:3], before.state.P)
            alone.update({int(i): take(bank.state, bank.slots([i])) for i in new})


def test_spawn_fills_free_slots_then_doubles() -> None:
    rng = np.random.default_rng(1)
    bank = TrackBank.empty(GaussianState.broadcast(np.zeros(2), np.eye(2), N=1), capacity=3)
    bank, ids = bank.spawn(_rows(rng, 3))
    assert bank.capacity == 3 and list(ids) == [0, 1, 2]
    bank = bank.kill([1])
    bank, ids = bank.spawn(_rows(rng, 1))
    assert bank.capacity == 3 and list(bank.slots(ids)) == [1] and list(ids) == [3]
    bank, ids = bank.spawn(_rows(rng, 2))
    assert bank.capacity == 6 and list(bank.slots(ids)) == [3, 4]
    assert not bank.alive[5] and np.isfinite(bank.state.P[5]).all()
    c = bank.compact()
    assert c.capacity == 5 and list(c.live_ids()) == [0, 3, 2, 4, 5]
    assert np.array_equal(c.state.x, bank.state.x[bank.alive])


def test_bank_of_imm_states_and_row_helpers() -> None:
    rng = np.random.default_rng(2)
    filler = IMMState.broadcast(np.zeros(2), np.eye(2), np.array([0.5, 0.5]), N=1)
    bank = TrackBank.empty(filler, capacity=2)
    bank, ids = bank.spawn(IMMState.broadcast(np.ones(2), np.eye(2), np.array([0.9, 0.1]), N=3))
    Fm = np.stack([np.eye(2), F])
    Qm = np.stack([1e-4 * np.eye(2), Q])
    T = np.array([[0.95, 0.05], [0.05, 0.95]])
    assert bank.capacity == 4 and list(np.flatnonzero(~bank.alive)) == [3]
    free_before = take(bank.state, [3])
    s = imm_predict(bank.state, Fm, Qm, T, mask=bank.alive)
    s, _ = imm_update(s, rng.normal(size=(bank.capacity, 1)), H, np.eye(1), mask=bank.alive)
    bank = bank.with_state(s).kill([ids[0]])
    assert_allclose(bank.live().mu.sum(1), 1.0, atol=1e-14)
    for name in ("x", "P", "mu"):  # the free slot is untouched by masked predict and update
        assert np.array_equal(getattr(bank.state, name)[3], getattr(free_before, name)[0])
    joined = concatenate([take(s, [0]), take(s, [2])])
    assert np.array_equal(joined.x, s.x[[0, 2]])
    swapped = assign(s, [0, 2], take(s, [2, 0]))
    assert np.array_equal(swapped.P[0], s.P[2]) and np.array_equal(swapped.P[2], s.P[0])


def test_bank_errors() -> None:
    bank = TrackBank.empty(GaussianState.broadcast(np.zeros(1), np.eye(1), N=1), capacity=2)
    with pytest.raises(InputError, match="no live track with id 0"):
        bank.kill([0])
    bank, _ = bank.spawn(GaussianState([[1.0]], [[[1.0]]]))
    with pytest.raises(InputError, match="no live track with id 7"):
        bank.slots([7])
    with pytest.raises(InputError, match="2 rows"):
        bank.with_state(GaussianState([[1.0]], [[[1.0]]]))
    with pytest.raises(InputError, match="exactly one row"):
        TrackBank.empty(GaussianState(np.zeros((2, 1)), np.ones((2, 1, 1))), capacity=3)
    with pytest.raises(InputError, match="one type"):
        concatenate(
            [GaussianState([[1.0]], [[[1.0]]]), IMMState.broadcast(np.zeros(1), np.eye(1), np.array([1.0, 1.0]), N=1)]
        )


def test_assign_many_equals_assign_in_turn_and_leaves_the_state() -> None:
    """Overlapping updates: the later one wins, as successive assign calls; the input keeps its numbers."""
    rng = np.random.default_rng(7103)
    state = _rows(rng, 10)
    before = state.x.copy()
    updates = [
        (np.array([1, 4, 7]), _rows(rng, 3)),
        (np.array([4, 9]), _rows(rng, 2)),
        (np.array([0, 7]), _rows(rng, 2)),
    ]
    one = assign_many(state, updates)
    turn = state
    for index, rows in updates:
        turn = assign(turn, index, rows)
    assert np.array_equal(one.x, turn.x) and np.array_equal(one.P, turn.P)
    assert np.array_equal(one.x[4], updates[1][1].x[0]) and np.array_equal(one.x[7], updates[2][1].x[1])
    assert np.array_equal(state.x, before) and one.x is not state.x
    with pytest.raises(InputError, match="rows must be a GaussianState"):
        assign_many(state, [(np.array([0]), IMMState.broadcast(np.zeros(2), np.eye(2), np.array([0.5, 0.5]), N=1))])
