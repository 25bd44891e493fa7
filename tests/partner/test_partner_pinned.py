"""Both partner methods give the pinned outputs on the four simulated interaction scenarios.

``data/partners_pinned.csv`` holds, for seeds 0 and 1 of every scenario of
:data:`~probdet.sim.interaction_generator.INTERACTION_SCENARIOS`, each step's choice (band, sector: -1 for
nobody), the partner's bearing [rad] and range [m] and the cell's friendliness, as the
event-by-event implementation of both methods computed them (10 significant digits). The
batched implementations must choose the same cells and report the same values.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from probdet.partner import run_method
from probdet.partner.model import SensorModel
from probdet.sim.interaction_generator import FIXED_SCENARIOS, generate_interaction

DATA = Path(__file__).parent / "data" / "partners_pinned.csv"


def _pinned() -> dict[tuple[str, int, str], dict[str, np.ndarray]]:
    with DATA.open(newline="") as fh:
        rows = list(csv.DictReader(fh))
    out: dict[tuple[str, int, str], dict[str, list]] = {}
    for r in rows:
        d = out.setdefault(
            (r["scenario"], int(r["seed"]), r["method"]), {k: [] for k in r if k not in ("scenario", "seed", "method")}
        )
        for k in d:
            d[k].append(float(r[k]) if r[k] != "" else np.nan)
    return {key: {k: np.array(v) for k, v in d.items()} for key, d in out.items()}


PINNED = _pinned()


def test_the_pinned_file_covers_every_scenario_and_method():
    assert set(PINNED) == {(n, s, m) for n in FIXED_SCENARIOS for s in (0, 1) for m in ("paper", "evidence")}
    for key, d in PINNED.items():
        assert (d["band"] >= 0).sum() > 0, key  # somebody is chosen somewhere: the pin is not vacuous


@pytest.mark.parametrize("name", list(FIXED_SCENARIOS))
@pytest.mark.parametrize("seed", [0, 1])
def test_outputs_are_the_pinned_ones(name, seed):
    run = generate_interaction(name, seed).as_run()
    for method in ("paper", "evidence"):
        want = PINNED[(name, seed, method)]
        got = run_method(method, run.events, run.meta.cells, SensorModel(), run.steps_t)
        assert_array_equal(got.t, want["t"])
        assert_array_equal(got.band, want["band"].astype(int), err_msg=f"{method} band")
        assert_array_equal(got.sector, want["sector"].astype(int), err_msg=f"{method} sector")
        for f in ("bearing_rad", "range_m", "friendliness"):
            assert_allclose(getattr(got, f), want[f], rtol=1e-8, atol=1e-9, equal_nan=True, err_msg=f"{method} {f}")
