"""The interaction scenarios as data: who comes when, one dataclass per behaviour of the cast.

A scenario is an :class:`InteractionScenario`: a first caller, then a sequence of *acts* (another caller, a
teaser at some moment relative to the first call), the least number of people, and how many of the people who
fill the scene are close, talking passers-by. :func:`cast` plays it with one random generator; the draws are
made in the order the acts are listed, so a scenario and a seed always give the same people.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from probdet.sim.interaction_people import SimPerson, caller, free_bearing, passer, teaser, watcher

__all__ = [
    "FirstCaller",
    "OverlappingCaller",
    "NextCaller",
    "TeaserDuringCall",
    "TeaserAfterCall",
    "TeaserAnytime",
    "Act",
    "InteractionScenario",
    "SCENARIO_SPECS",
    "cast",
]


@dataclass(slots=True)
class _Stage:
    """The cast being assembled: the people so far, the bearings of those who come close, the first call."""

    rng: np.random.Generator
    tg: np.ndarray
    duration_s: float
    people: list[SimPerson] = field(default_factory=list)
    near_rad: list[float] = field(default_factory=list)
    call_s: tuple[float, float] = (0.0, 0.0)  # (start, end) of the first caller's call [s]

    def pid(self) -> str:
        return f"p{len(self.people) + 1}"

    def add_caller(self, t0: float, leave_by: float) -> SimPerson:
        b = free_bearing(self.rng, self.near_rad)
        self.near_rad.append(b)
        self.people.append(caller(self.rng, self.tg, self.pid(), t0, b, leave_by))
        return self.people[-1]

    def add_teaser(self, t0: float) -> None:
        b = free_bearing(self.rng, self.near_rad)
        self.near_rad.append(b)
        self.people.append(teaser(self.rng, self.tg, self.pid(), t0, b))


@dataclass(frozen=True, slots=True)
class FirstCaller:
    """The caller every scenario has: arrives at a uniform time in ``start_s``, leaves ``leave_margin_s`` before
    the end at the latest."""

    start_s: tuple[float, float]
    leave_margin_s: float

    def play(self, stage: _Stage) -> None:
        t0 = stage.rng.uniform(*self.start_s)
        c = stage.tg[stage.add_caller(t0, stage.duration_s - self.leave_margin_s).calling]
        stage.call_s = (float(c[0]), float(c[-1]))


@dataclass(frozen=True, slots=True)
class OverlappingCaller:
    """A second caller who arrives ``lead_s`` before the first call starts plus a uniform delay in ``delay_s``."""

    lead_s: float
    delay_s: tuple[float, float]
    leave_margin_s: float

    def play(self, stage: _Stage) -> None:
        t0 = max(0.0, stage.call_s[0] - self.lead_s + stage.rng.uniform(*self.delay_s))
        stage.add_caller(t0, stage.duration_s - self.leave_margin_s)


@dataclass(frozen=True, slots=True)
class NextCaller:
    """A second caller after the first call (a uniform gap in ``gap_s``), when more than ``min_rest_s`` of the
    scene is left; with probability ``probability`` (1: always, without a draw)."""

    gap_s: tuple[float, float]
    leave_margin_s: float
    min_rest_s: float
    probability: float = 1.0

    def play(self, stage: _Stage) -> None:
        s1 = stage.call_s[1]
        if stage.duration_s - s1 > self.min_rest_s and (
            self.probability >= 1.0 or stage.rng.random() < self.probability
        ):
            stage.add_caller(s1 + stage.rng.uniform(*self.gap_s), stage.duration_s - self.leave_margin_s)


@dataclass(frozen=True, slots=True)
class TeaserDuringCall:
    """A teaser arriving during the first call, no later than ``end_margin_s`` before it ends."""

    end_margin_s: float

    def play(self, stage: _Stage) -> None:
        s0, s1 = stage.call_s
        stage.add_teaser(stage.rng.uniform(s0, max(s0, s1 - self.end_margin_s)))


@dataclass(frozen=True, slots=True)
class TeaserAfterCall:
    """A teaser when nobody calls: ``gap_s`` after the first call if at least ``min_left_s`` of the scene is left
    then (arriving no later than ``end_margin_s`` before the end), else early, in ``early_s``."""

    gap_s: float
    end_margin_s: float
    min_left_s: float
    early_s: tuple[float, float]

    def play(self, stage: _Stage) -> None:
        s1, d = stage.call_s[1], stage.duration_s
        t0 = (
            stage.rng.uniform(s1 + self.gap_s, d - self.end_margin_s)
            if s1 < d - self.min_left_s
            else stage.rng.uniform(*self.early_s)
        )
        stage.add_teaser(t0)


@dataclass(frozen=True, slots=True)
class TeaserAnytime:
    """With probability ``probability``, a teaser at any time up to ``end_margin_s`` before the end."""

    probability: float
    end_margin_s: float

    def play(self, stage: _Stage) -> None:
        if stage.rng.random() < self.probability:
            stage.add_teaser(stage.rng.uniform(0.0, stage.duration_s - self.end_margin_s))


Act = OverlappingCaller | NextCaller | TeaserDuringCall | TeaserAfterCall | TeaserAnytime


@dataclass(frozen=True, slots=True)
class InteractionScenario:
    """One interaction scenario: the first caller, the acts after it, and the people who fill the scene.

    Between 3 and 5 people take part (drawn first), at least ``min_people``. Those beyond the callers and teasers
    are passers-by (the first ``close_passers`` of them close, at social distance, and talking) or, one in four
    of the others, watchers.
    """

    name: str
    description: str
    first: FirstCaller
    acts: tuple[Act, ...] = ()
    min_people: int = 3
    close_passers: int = 0


SCENARIO_SPECS: tuple[InteractionScenario, ...] = (
    InteractionScenario(
        "interaction_default",
        "standing robot: one or two callers, maybe a teaser, passers-by",
        FirstCaller(start_s=(0.0, 12.0), leave_margin_s=10.0),
        (
            NextCaller(gap_s=(0.0, 8.0), leave_margin_s=8.0, min_rest_s=40.0),
            TeaserAnytime(probability=0.6, end_margin_s=20.0),
        ),
    ),
    InteractionScenario(
        "interaction_teasing",
        "standing robot: a caller, a teaser during the call, another after",
        FirstCaller(start_s=(0.0, 25.0), leave_margin_s=10.0),
        (
            TeaserDuringCall(end_margin_s=8.0),
            TeaserAfterCall(gap_s=2.0, end_margin_s=20.0, min_left_s=22.0, early_s=(0.0, 4.0)),
        ),
        min_people=4,
    ),
    InteractionScenario(
        "interaction_two_callers",
        "standing robot: two callers at once, passers-by",
        FirstCaller(start_s=(0.0, 8.0), leave_margin_s=12.0),
        (OverlappingCaller(lead_s=4.0, delay_s=(3.0, 12.0), leave_margin_s=8.0),),
    ),
    InteractionScenario(
        "interaction_passers_by",
        "standing robot: a caller, talking passers-by at social distance",
        FirstCaller(start_s=(0.0, 12.0), leave_margin_s=10.0),
        (NextCaller(gap_s=(0.0, 8.0), leave_margin_s=8.0, min_rest_s=40.0, probability=0.5),),
        min_people=4,
        close_passers=2,
    ),
)


def cast(scenario: InteractionScenario, rng: np.random.Generator, tg: np.ndarray, duration_s: float) -> list[SimPerson]:
    """The people of ``scenario`` on the motion grid ``tg`` (T,) [s]: 3 to 5 of them, drawn from ``rng``."""
    stage = _Stage(rng, tg, duration_s)
    n_total = int(rng.integers(3, 6))
    scenario.first.play(stage)
    for act in scenario.acts:
        act.play(stage)
    n_total = max(n_total, scenario.min_people)
    for j in range(max(0, n_total - len(stage.people))):
        t0 = rng.uniform(-3.0, duration_s - 8.0)
        if j < scenario.close_passers:  # close, talking passers-by at social distance
            stage.people.append(passer(rng, tg, stage.pid(), t0, rng.uniform(1.3, 2.2), talk_prob=0.8))
        elif rng.random() < 0.25:
            b = free_bearing(rng, stage.near_rad, 30.0)
            stage.people.append(watcher(rng, tg, stage.pid(), rng.uniform(0.0, duration_s - 25.0), b))
        else:
            stage.people.append(passer(rng, tg, stage.pid(), t0, rng.uniform(1.4, 4.5)))
    return stage.people
