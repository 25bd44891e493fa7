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

``interaction_random`` (:mod:`probdet.sim.interaction_random`) draws people, behaviour, sensors and labelers per
seed and writes its draw beside the log as ``scenario.yaml``; :data:`FIXED_SCENARIOS` are the other four.

Each scenario is ``function(seed, output_dir) -> Path`` in :data:`INTERACTION_SCENARIOS`; the
same name and seed give byte-identical directories.
"""

from __future__ import annotations

import zlib
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from probdet.io.interaction import write_interaction
from probdet.partner.model import SensorModel
from probdet.sim.interaction_log import PEOPLE_SAMPLE_S, SimulatedInteraction, assemble
from probdet.sim.interaction_people import DT_S
from probdet.sim.interaction_random import RANDOM_NAME, RANDOM_SCENARIO, generate_random
from probdet.sim.interaction_scenarios import SCENARIO_SPECS, cast

__all__ = [
    "INTERACTION_SCENARIOS",
    "FIXED_SCENARIOS",
    "SimulatedInteraction",
    "generate_interaction",
    "simulate_interaction",
    "DT_S",
    "PEOPLE_SAMPLE_S",
]

_SPECS = {s.name: s for s in SCENARIO_SPECS}
#: the four scenarios of fixed behaviour and sensors (the randomised one is ``interaction_random``)
FIXED_SCENARIOS: tuple[str, ...] = tuple(_SPECS)


def generate_interaction(name: str, seed: int, model: SensorModel | None = None) -> SimulatedInteraction:
    """Simulate scenario ``name`` (a key of :data:`INTERACTION_SCENARIOS`) with ``seed``, in memory.

    ``interaction_random`` draws its own sensors per seed (``model`` must then be None).
    """
    if name == RANDOM_NAME:
        if model is not None:
            raise ValueError(f"{RANDOM_NAME} draws its sensors per seed; it takes no model")
        return generate_random(seed).sim
    if name not in _SPECS:
        raise KeyError(f"unknown interaction scenario {name!r}; known: {', '.join(INTERACTION_SCENARIOS)}")
    model = model or SensorModel()
    rng = np.random.default_rng([int(seed), zlib.crc32(name.encode())])
    duration = float(rng.integers(60, 121))
    tg = np.round(np.arange(0.0, duration + 1e-9, DT_S), 6)
    people = cast(_SPECS[name], rng, tg, duration)
    return assemble(name, seed, rng, duration, tg, people, model)


def simulate_interaction(name: str, seed: int, output_dir: str | Path, *, model: SensorModel | None = None) -> Path:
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
    **{s.name: _Scenario(s.name, s.description) for s in SCENARIO_SPECS},
    RANDOM_NAME: RANDOM_SCENARIO,
}
