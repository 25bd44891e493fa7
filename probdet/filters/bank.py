"""Births and deaths of tracks: row helpers for batched states and a slot bank with an alive mask.

A batched state (:class:`~probdet.filters.GaussianState`, :class:`~probdet.filters.IMMState`) is a
frozen dataclass whose fields are arrays sharing a leading axis of filters. :func:`take`,
:func:`concatenate` and :func:`assign` select, join and overwrite rows of any such state;
:func:`assign_many` writes several sets of rows with one copy of the arrays (a step's updated rows
and its births, say).

:class:`TrackBank` keeps the tracks in a fixed number of slots (its capacity ``C``) with an
``alive`` mask and a stable integer id per track. Filters run over all ``C`` slots at once with
``mask=bank.alive`` (free slots keep their value and cost a few wasted flops; no compaction
per step). A death only flips ``alive`` (the state arrays are not touched, so the survivors stay
bit-identical); a birth writes the new rows into free slots (one copy of the arrays, cheaper than a
predict step); the capacity doubles only when no slot is free, so reallocation is amortised O(1)
per birth, as for a Python list. :meth:`TrackBank.compact` drops free slots when the bank has
grown far beyond the live tracks.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, fields
from functools import cache
from typing import Any, Generic, TypeVar

import numpy as np

from probdet.errors import InputError

__all__ = ["take", "concatenate", "assign", "assign_many", "num_rows", "TrackBank"]

S = TypeVar("S")


@cache
def _names(kind: type) -> tuple[str, ...]:
    """The field names of a batched state's class (looked up once per class)."""
    return tuple(f.name for f in fields(kind))


def _arrays(state: Any) -> dict[str, np.ndarray]:
    return {k: getattr(state, k) for k in _names(type(state))}


def num_rows(state: Any) -> int:
    """Number of filters (the leading axis shared by every field) of a batched state."""
    return int(getattr(state, _names(type(state))[0]).shape[0])


def take(state: S, index: np.ndarray | Sequence[int] | slice) -> S:
    """The rows ``index`` (integer array, bool mask or slice) of a batched state, as a new state.

    Examples
    --------
    >>> from probdet.filters import GaussianState
    >>> s = GaussianState(np.arange(6.0).reshape(3, 2), np.tile(np.eye(2), (3, 1, 1)))
    >>> take(s, np.array([True, False, True])).x
    array([[0., 1.],
           [4., 5.]])
    """
    if isinstance(index, np.ndarray) and index.dtype.kind in "iu":  # np.take: the same rows, faster
        return type(state)(**{k: np.take(v, index, axis=0) for k, v in _arrays(state).items()})
    return type(state)(**{k: v[index] for k, v in _arrays(state).items()})


def concatenate(states: Sequence[S]) -> S:
    """The rows of several batched states of one type, in order, as one state."""
    if not states:
        raise InputError("concatenate needs at least one state")
    first = states[0]
    if any(type(s) is not type(first) for s in states):
        raise InputError(f"concatenate needs states of one type, got {sorted({type(s).__name__ for s in states})}")
    return type(first)(**{k: np.concatenate([getattr(s, k) for s in states]) for k in _arrays(first)})


def assign(state: S, index: np.ndarray | Sequence[int], rows: S) -> S:
    """A copy of ``state`` with rows ``index`` replaced by the rows of ``rows`` (same type).

    Examples
    --------
    >>> from probdet.filters import GaussianState
    >>> s = GaussianState(np.zeros((3, 1)), np.ones((3, 1, 1)))
    >>> new = assign(s, [2], GaussianState([[7.0]], [[[0.5]]]))
    >>> new.x.ravel(), s.x.ravel()
    (array([0., 0., 7.]), array([0., 0., 0.]))
    """
    return assign_many(state, [(index, rows)])


def assign_many(state: S, updates: Sequence[tuple[np.ndarray | Sequence[int], S]]) -> S:
    """A copy of ``state`` with the rows of each ``(index, rows)`` of ``updates`` written in turn.

    Where two updates write the same row the later one wins, as a sequence of :func:`assign` calls
    would give; the arrays are copied once, however many updates there are.

    Examples
    --------
    >>> from probdet.filters import GaussianState
    >>> s = GaussianState(np.zeros((4, 1)), np.ones((4, 1, 1)))
    >>> new = assign_many(s, [([0, 1], GaussianState([[1.0], [2.0]], np.ones((2, 1, 1)))),
    ...                       ([1, 3], GaussianState([[5.0], [6.0]], np.ones((2, 1, 1))))])
    >>> new.x.ravel(), s.x.ravel()
    (array([1., 5., 0., 6.]), array([0., 0., 0., 0.]))
    """
    kind = type(state)
    for _, rows in updates:
        if type(rows) is not kind:
            raise InputError(f"rows must be a {kind.__name__}, got {type(rows).__name__}")
    out = {}
    for k in _names(kind):
        a = getattr(state, k).copy()
        for index, rows in updates:
            a[index] = getattr(rows, k)
        out[k] = a
    return kind(**out)


@dataclass(frozen=True, slots=True)
class TrackBank(Generic[S]):
    """Tracks in ``C`` slots: a batched state, which slots are alive, and each track's id.

    Attributes
    ----------
    state : GaussianState or IMMState
        ``C`` rows; rows of free slots hold a finite filler and are never read as tracks.
    alive : ndarray, shape (C,), bool
        True where the slot holds a live track.
    ids : ndarray, shape (C,), int64
        Track id of each slot (unique, never reused), -1 in free slots.
    next_id : int
        The id the next birth receives.

    Examples
    --------
    >>> from probdet.filters import GaussianState, predict
    >>> bank = TrackBank.empty(GaussianState.broadcast(np.zeros(1), np.eye(1), N=1), capacity=2)
    >>> bank, ids = bank.spawn(GaussianState([[1.0], [2.0], [3.0]], np.ones((3, 1, 1))))
    >>> ids, bank.capacity  # three births in two slots: the capacity doubled
    (array([0, 1, 2]), 4)
    >>> bank = bank.kill([1])
    >>> bank = bank.with_state(predict(bank.state, 2.0 * np.eye(1), np.eye(1), mask=bank.alive))
    >>> bank.live().x.ravel(), bank.live_ids()
    (array([2., 6.]), array([0, 2]))
    """

    state: S
    alive: np.ndarray
    ids: np.ndarray
    next_id: int = 0

    def __post_init__(self) -> None:
        C = num_rows(self.state)
        alive = np.asarray(self.alive)
        ids = np.asarray(self.ids, dtype=np.int64)
        if alive.shape != (C,) or alive.dtype != bool:
            raise InputError(f"alive must be a bool array of shape ({C},), got {alive.dtype} {alive.shape}")
        if ids.shape != (C,):
            raise InputError(f"ids must have shape ({C},), got {ids.shape}")
        object.__setattr__(self, "alive", alive)
        object.__setattr__(self, "ids", ids)

    @classmethod
    def empty(cls, filler: S, capacity: int) -> TrackBank[S]:
        """A bank of ``capacity`` free slots, each holding the single row of ``filler``.

        ``filler`` is a one-row state of the kind the bank will hold, finite and valid (e.g. zero
        mean, identity covariance): free slots are predicted and updated under a False mask,
        so they must not produce warnings.
        """
        if num_rows(filler) != 1:
            raise InputError(f"filler must have exactly one row, got {num_rows(filler)}")
        if capacity < 0:
            raise InputError(f"capacity={capacity} must be >= 0")
        state = take(filler, np.zeros(capacity, dtype=np.intp))
        return cls(state, np.zeros(capacity, dtype=bool), np.full(capacity, -1, dtype=np.int64), 0)

    @property
    def capacity(self) -> int:
        """Number of slots ``C``."""
        return int(self.alive.shape[0])

    @property
    def n_alive(self) -> int:
        """Number of live tracks."""
        return int(self.alive.sum())

    def with_state(self, state: S) -> TrackBank[S]:
        """The same slots and ids with a new state, e.g. ``predict(bank.state, F, Q, mask=bank.alive)``."""
        if num_rows(state) != self.capacity:
            raise InputError(f"state must have {self.capacity} rows (the bank's capacity), got {num_rows(state)}")
        return TrackBank(state, self.alive, self.ids, self.next_id)

    def spawn(self, rows: S) -> tuple[TrackBank[S], np.ndarray]:
        """Birth of ``k`` tracks with initial ``rows``; returns the new bank and their ids (k,).

        New tracks fill the lowest free slots; when there are too few, the capacity grows to
        ``max(2 C, live + k)`` (new free slots hold copies of the first new row).
        """
        k = num_rows(rows)
        bank = self
        free = np.flatnonzero(~bank.alive)
        if free.size < k:
            grow = max(bank.capacity, k - free.size)
            pad = take(rows, np.zeros(grow, dtype=np.intp))
            bank = TrackBank(
                concatenate([bank.state, pad]),
                np.concatenate([bank.alive, np.zeros(grow, dtype=bool)]),
                np.concatenate([bank.ids, np.full(grow, -1, dtype=np.int64)]),
                bank.next_id,
            )
            free = np.flatnonzero(~bank.alive)
        slots = free[:k]
        new_ids = np.arange(bank.next_id, bank.next_id + k, dtype=np.int64)
        alive = bank.alive.copy()
        alive[slots] = True
        ids = bank.ids.copy()
        ids[slots] = new_ids
        return TrackBank(assign(bank.state, slots, rows), alive, ids, bank.next_id + k), new_ids

    def slots(self, ids: np.ndarray | Sequence[int]) -> np.ndarray:
        """Slot index of each live track id, shape (k,); an unknown or dead id raises InputError."""
        q = np.asarray(ids, dtype=np.int64).ravel()
        if q.size == 0:
            return np.zeros(0, dtype=np.intp)
        if self.capacity == 0:
            raise InputError(f"no live track with id {int(q[0])}")
        order = np.argsort(self.ids, kind="stable")
        sorted_ids = self.ids[order]
        pos = np.minimum(np.searchsorted(sorted_ids, q), self.capacity - 1)
        found = (sorted_ids[pos] == q) & (q >= 0)
        if not np.all(found):
            raise InputError(f"no live track with id {int(q[~found][0])}")
        return order[pos]

    def kill(self, ids: np.ndarray | Sequence[int]) -> TrackBank[S]:
        """Death of the tracks ``ids``: their slots become free; the state arrays are untouched."""
        return self.kill_slots(self.slots(ids))

    def kill_slots(self, slots: np.ndarray) -> TrackBank[S]:
        """Death of the tracks in ``slots`` (integer indices or a (C,) bool mask)."""
        alive = self.alive.copy()
        alive[slots] = False
        ids = np.where(alive, self.ids, -1)
        return TrackBank(self.state, alive, ids, self.next_id)

    def live(self) -> S:
        """The live tracks' rows in slot order, as a compact state (a copy)."""
        return take(self.state, self.alive)

    def live_ids(self) -> np.ndarray:
        """Ids of the live tracks in slot order, shape (n_alive,)."""
        return self.ids[self.alive]

    def compact(self) -> TrackBank[S]:
        """A bank holding only the live tracks (capacity = n_alive), ids and order kept."""
        return TrackBank(self.live(), np.ones(self.n_alive, dtype=bool), self.live_ids(), self.next_id)
