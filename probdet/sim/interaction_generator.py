"""Interaction simulator: a standing robot, 3-5 people, four sensor functions, two labelers.

The people and their roles are :mod:`probdet.sim.interaction_people`, the scenarios (data) are
:mod:`probdet.sim.interaction_scenarios`, what the sensors report is :mod:`probdet.sim.interaction_sensing`;
this module generates the log from them.

People play roles (paper Section 4.2 and Section 2.2.3):

- *caller*: walks up, stops at personal distance, talks to the robot, often steps into
  intimate distance to pat its head (comfortable touch), sometimes steps back, then leaves;
- *teaser*: walks up to intimate distance, hits the robot (uncomfortable), laughs, leaves;
- *passer*: crosses the scene in a straight line at social or public distance, looking where
  it walks, sometimes talking (on the phone, to a companion), glancing at the robot;
- *watcher*: stands at social distance looking at the robot for a while, silent.

The functions report only from inside their effective areas (Table 1, Sec. 2.1.2, and the
:class:`~probdet.partner.sensor_functions.FunctionSpec` of the sensor model): faces turned toward the
robot and not hidden behind a nearer person, to 4.5 m, with a bearing error, a range error
growing as r^2 and a per-person range bias (faces differ in size); the loudest sounding person
within 3 m, bearing only; recognised utterances within 1.5 m; touches within 0.5 m on the
nearest of eight body sensors. Faces and voices are located at the head, which sways a few
centimetres around the feet; ``people.csv`` holds where the person stands. Every function has
missed detections and false alarms, and half the scenes hold a poster whose printed face is
sometimes detected. People look away now and then. Two labelers with different reaction times
and patience pick, each second, the person who is calling (nobody otherwise); with two callers
each keeps the current one until the other calls more recently for long enough or pats.

Each scenario is ``function(seed, output_dir) -> Path`` in :data:`INTERACTION_SCENARIOS`; the
same name and seed give byte-identical directories.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from probdet.geometry import wrap_angle_rad
from probdet.io.interaction import Interaction, write_interaction
from probdet.io.interaction_meta import InteractionMeta
from probdet.io.interaction_truth import Labels, People
from probdet.partner.map_cells import Cells
from probdet.partner.model import Events, SensorModel
from probdet.sim.interaction_people import DT_S, SimPerson
from probdet.sim.interaction_scenarios import SCENARIO_SPECS, cast
from probdet.sim.interaction_sensing import sense

__all__ = ["INTERACTION_SCENARIOS", "SimulatedInteraction", "generate_interaction", "simulate_interaction", "DT_S"]

PEOPLE_SAMPLE_S = 0.2  # people.csv sampling [s]
_SPECS = {s.name: s for s in SCENARIO_SPECS}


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
        return Interaction(root=Path(root), meta=self.meta, events=self.events, people=self.people,
                           labels=self.labels)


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
            i: (people[i].acts[people[i].acts <= tp].max() if np.any(people[i].acts <= tp) else -np.inf)
            for i in cands
        }
        if current not in cands:
            current = max(cands, key=lambda i: last[i]) if cands else -1
        else:
            for i in cands:
                touched = [tt for tt, nu in people[i].touches if nu > 0 and tt <= tp]
                fresh_touch = bool(touched) and max(touched) > last[current]
                if i != current and (
                    fresh_touch or (tp - last[current] > patience_s and last[i] > last[current])
                ):
                    current = i
        out.append("" if current < 0 or rng.random() < lapse else people[current].pid)
    return out


def generate_interaction(name: str, seed: int, model: SensorModel | None = None) -> SimulatedInteraction:
    """Simulate scenario ``name`` (a key of :data:`INTERACTION_SCENARIOS`) with ``seed``, in memory."""
    if name not in _SPECS:
        raise KeyError(f"unknown interaction scenario {name!r}; known: {', '.join(INTERACTION_SCENARIOS)}")
    model = model or SensorModel()
    rng = np.random.default_rng([int(seed), zlib.crc32(name.encode())])
    duration = float(rng.integers(60, 121))
    tg = np.round(np.arange(0.0, duration + 1e-9, DT_S), 6)
    people = cast(_SPECS[name], rng, tg, duration)
    raw = sense(rng, people, tg, duration, model)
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
    labs = {
        "A": _label(rng, people, tg, steps, rng.uniform(0.0, 0.8), 5.0, 0.02),
        "B": _label(rng, people, tg, steps, rng.uniform(0.3, 1.5), 8.0, 0.02),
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
    meta = InteractionMeta(
        name=f"{name} seed {seed}", duration_s=duration, step_s=step_s, cells=Cells.default()
    )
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


def simulate_interaction(
    name: str, seed: int, output_dir: str | Path, *, model: SensorModel | None = None
) -> Path:
    """Simulate scenario ``name`` with ``seed`` and write it as an interaction directory ``output_dir``."""
    sim = generate_interaction(name, seed, model)
    return write_interaction(output_dir, sim.meta, sim.events, people=sim.people, labels=sim.labels)


@dataclass(frozen=True, slots=True)
class _Scenario:
    """A named interaction scenario: ``scenario(seed, output_dir) -> Path``."""

    name: str
    description: str

    def __call__(self, seed: int, output_dir: Path) -> Path:
        return simulate_interaction(self.name, seed, output_dir)


INTERACTION_SCENARIOS: dict[str, Callable[[int, Path], Path]] = {
    s.name: _Scenario(s.name, s.description) for s in SCENARIO_SPECS
}
