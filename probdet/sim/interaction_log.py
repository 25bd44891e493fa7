"""An interaction log from simulated people: what the sensors report, where the people are, what two labelers say.

:func:`assemble` is shared by the fixed scenarios (:mod:`probdet.sim.interaction_generator`) and the randomised
ones (:mod:`probdet.sim.interaction_random`): it senses the cast, rounds the events to the file's precision,
samples ``people.csv`` and lets the two labelers pick, each second, the person who is calling (nobody otherwise);
with two callers each keeps the current one until the other calls more recently for long enough or pats.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from probdet.geometry import wrap_angle_rad
from probdet.io.interaction import Interaction
from probdet.io.interaction_meta import InteractionMeta
from probdet.io.interaction_truth import Labels, People
from probdet.partner.map_cells import Cells
from probdet.partner.model import Events, SensorModel
from probdet.sim.interaction_people import DT_S, SimPerson
from probdet.sim.interaction_sensing import sense

__all__ = ["PEOPLE_SAMPLE_S", "Labeler", "SimulatedInteraction", "assemble"]

PEOPLE_SAMPLE_S = 0.2  # people.csv sampling [s]


@dataclass(frozen=True, slots=True)
class SimulatedInteraction:
    """A generated interaction: what the directory holds, plus each event's true source.

    ``source`` (N,) is the person index of each event, -1 for a false alarm, -2 for the poster.
    """

    meta: InteractionMeta
    events: Events
    people: People
    labels: Labels
    source: np.ndarray
    roles: tuple[str, ...]
    t_grid: np.ndarray
    x: np.ndarray  # (P, T) true positions on the motion grid [m], NaN when absent
    y: np.ndarray

    def as_run(self, root: str | Path = ".") -> Interaction:
        """The log, people and labels as an :class:`~probdet.io.interaction.Interaction` named ``root``,
        unrounded: to run and score the partner methods without writing the directory."""
        return Interaction(root=Path(root), meta=self.meta, events=self.events, people=self.people, labels=self.labels)


@dataclass(frozen=True, slots=True)
class Labeler:
    """A labeler's reaction time [s], patience with a silent partner [s] and share of steps missed."""

    lag_s: float
    patience_s: float
    lapse: float = 0.02


def _label(
    rng: np.random.Generator,
    people: list[SimPerson],
    tg: np.ndarray,
    steps: np.ndarray,
    lag_s: float,
    patience_s: float,
    lapse: float,
) -> list[str]:
    """One labeler: at each step, the calling person (with inertia), or nobody."""
    out, current = [], -1
    for t in steps:
        tp = t - lag_s
        k = int(np.clip(round(tp / DT_S), 0, tg.size - 1))
        cands = [i for i, p in enumerate(people) if tp >= 0 and p.calling[k]]
        last = {
            i: (people[i].acts[people[i].acts <= tp].max() if np.any(people[i].acts <= tp) else -np.inf) for i in cands
        }
        if current not in cands:
            current = max(cands, key=lambda i: last[i]) if cands else -1
        else:
            for i in cands:
                touched = [tt for tt, nu in people[i].touches if nu > 0 and tt <= tp]
                fresh_touch = bool(touched) and max(touched) > last[current]
                if i != current and (fresh_touch or (tp - last[current] > patience_s and last[i] > last[current])):
                    current = i
        out.append("" if current < 0 or rng.random() < lapse else people[current].pid)
    return out


def assemble(
    name: str,
    seed: int,
    rng: np.random.Generator,
    duration: float,
    tg: np.ndarray,
    people: list[SimPerson],
    model: SensorModel,
    labelers: tuple[Labeler, Labeler] | None = None,
    poster_prob: float = 0.5,
) -> SimulatedInteraction:
    """The log of ``people`` (on the motion grid ``tg`` (T,) [s]) sensed with ``model``, labelled by two labelers.

    Without ``labelers`` they are drawn from ``rng`` as in the fixed scenarios: A within 0-0.8 s and 5 s of
    patience, B within 0.3-1.5 s and 8 s.
    """
    raw = sense(rng, people, tg, duration, model, poster_prob=poster_prob)
    raw = [e for e in raw if 0.0 <= e.t <= duration]
    t = np.round(np.array([e.t for e in raw]), 3)
    func = np.array([e.function for e in raw], dtype=int)
    order = np.lexsort((func, t))
    bear = wrap_angle_rad(np.array([e.bearing_rad for e in raw]))
    rng_m = np.array([e.range_m for e in raw])
    events = Events(
        t=t[order],
        function=func[order],
        bearing_rad=np.round(bear[order], 6),
        range_m=np.round(rng_m[order], 3),
        stimulus=np.array([e.stimulus for e in raw], dtype=int)[order],
    )
    source = np.array([e.source for e in raw], dtype=int)[order]
    step_s = 1.0
    steps = np.arange(int(duration / step_s) + 1) * step_s
    if labelers is None:
        a = Labeler(float(rng.uniform(0.0, 0.8)), 5.0)
        labs = {"A": _label(rng, people, tg, steps, a.lag_s, a.patience_s, a.lapse)}
        b = Labeler(float(rng.uniform(0.3, 1.5)), 8.0)
        labs["B"] = _label(rng, people, tg, steps, b.lag_s, b.patience_s, b.lapse)
    else:
        labs = {
            n: _label(rng, people, tg, steps, lb.lag_s, lb.patience_s, lb.lapse)
            for n, lb in zip(("A", "B"), labelers, strict=True)
        }
    labels = Labels(
        t=np.repeat(steps, 2),
        labeler=np.array(["A", "B"] * steps.size, dtype=object),
        partner_id=np.array([labs[lab][k] for k in range(steps.size) for lab in ("A", "B")], dtype=object),
    )
    samp = np.arange(0, tg.size, int(round(PEOPLE_SAMPLE_S / DT_S)))
    X = np.stack([p.x for p in people])
    Y = np.stack([p.y for p in people])
    ti, pi = np.meshgrid(samp, np.arange(len(people)), indexing="ij")
    ok = np.isfinite(X[pi, ti])
    pt = tg[ti[ok]]
    ppl = People(
        t=pt,
        person_id=np.array([people[i].pid for i in pi[ok]], dtype=object),
        bearing_rad=np.round(np.arctan2(Y[pi, ti][ok], X[pi, ti][ok]), 6),
        range_m=np.round(np.hypot(X[pi, ti][ok], Y[pi, ti][ok]), 3),
    )
    meta = InteractionMeta(name=f"{name} seed {seed}", duration_s=duration, step_s=step_s, cells=Cells.default())
    return SimulatedInteraction(
        meta=meta,
        events=events,
        people=ppl,
        labels=labels,
        source=source,
        roles=tuple(p.role for p in people),
        t_grid=tg,
        x=X,
        y=Y,
    )
