"""The ``sim.random:`` block of experiment configs, and results binned by the randomised scenes' factors."""

from __future__ import annotations

import math

import pytest

from probdet.errors import InputError
from probdet.experiments.aggregate import aggregate
from probdet.experiments.cells import expand_cells
from probdet.experiments.config import load_experiment
from probdet.experiments.factor_bins import factor_bins, factor_markdown
from probdet.experiments.results import CellOutcome

from .conftest import write_config

NARROW = {"camera": {"focal_px": [250, 300]}, "movers": {"people": [1, 2]}}


def test_ranges_parse_round_trip_and_key_the_cache(tmp_path):
    doc = {
        "scenarios": ["random", {"scenario": "random", "label": "narrow", "sim": {"random": NARROW}}],
        "methods": ["paper"],
        "seeds": [0, 1],
    }
    exp = load_experiment(write_config(tmp_path, doc))
    narrow = exp.scenario("narrow").sim
    assert narrow.to_mapping() == {"random": {"camera": {"focal_px": [250.0, 300.0]}, "movers": {"people": [1, 2]}}}
    keys = {c.data.key for c in expand_cells(exp)}
    assert "random-s0" in keys and "random-s1" in keys and len(keys) == 4  # ranges give other sequences


@pytest.mark.parametrize(
    ("scenario", "where", "reason"),
    [
        (
            {"scenario": "random", "sim": {"random": {"camera": {"focal": [250, 300]}}}},
            "key 'scenarios[0].sim.random.camera.focal'",
            "unknown key; valid keys are focal_px",
        ),
        (
            {"scenario": "random", "sim": {"random": {"movers": {"people": [0, 9]}}}},
            "key 'scenarios[0].sim.random.movers.people'",
            "must lie within",
        ),
        ({"scenario": "p1", "sim": {"random": NARROW}}, "key 'scenarios[0].sim.random'", "not of 'p1'"),
    ],
)
def test_bad_random_blocks_are_refused_naming_file_and_key(tmp_path, scenario, where, reason):
    path = write_config(tmp_path, {"scenarios": [scenario], "methods": ["paper"]}, name="bad.yaml")
    with pytest.raises(InputError) as info:
        load_experiment(path)
    msg = str(info.value)
    assert msg.startswith(f"{path}: {where}: ") and reason in msg and "\n" not in msg, msg


def test_cells_are_pooled_per_factor_bin(tmp_path):
    exp = load_experiment(
        write_config(tmp_path, {"scenarios": ["random"], "methods": ["paper", "probabilistic"], "seeds": [0, 1, 2]})
    )
    factors = {
        0: {"focal_px": 210.0, "occlusions": 0, "mover_speed_m_s": None},
        1: {"focal_px": 230.0, "occlusions": 4, "mover_speed_m_s": 3.0},
        2: {"focal_px": 300.0, "occlusions": 5, "mover_speed_m_s": 1.2},
    }
    counts = {
        (0, "paper"): (0, 20, 0),
        (1, "paper"): (10, 10, 10),
        (2, "paper"): (4, 4, 0),
        (0, "probabilistic"): (10, 10, 8),
        (1, "probabilistic"): (6, 6, 6),
        (2, "probabilistic"): (8, 8, 4),
    }
    outcomes = []
    for cell in expand_cells(exp):
        a, o, c = counts[(cell.data.seed, cell.variant.label)]
        res = {"counts": {"N_A": a, "N_O": o, "N_C": c}, "metrics": {}, "factors": factors[cell.data.seed]}
        outcomes.append(CellOutcome(cell, "ok", res))
    bins = factor_bins(aggregate(exp, outcomes))
    focal = {b.label: b for b in bins["focal_px"]}
    assert set(focal) == {"200-240", "280-341"} and focal["200-240"].n_sequences == 2
    # seeds 0 and 1 pooled for paper: N_A 10, N_O 30, N_C 10 -> F = 2 * 10 / (10 + 30)
    assert focal["200-240"].metrics("paper")["F"] == pytest.approx(0.5)
    assert focal["280-341"].metrics("probabilistic")["F"] == pytest.approx(0.5)
    speed = {b.label: b.n_sequences for b in bins["mover_speed_m_s"]}
    assert speed == {"none": 1, "1-1.6": 1, "2.5-4.6": 1}
    occl = {b.label: b.n_sequences for b in bins["occlusions"]}
    assert occl == {"0": 1, "3-6": 2}
    text = factor_markdown(aggregate(exp, outcomes))
    assert "*focal_px*" in text
    empty = next(b for b in bins["mover_speed_m_s"] if b.label == "none")  # seed 0: nothing to find
    assert math.isnan(empty.metrics("paper")["F"]) and "| none | 1 | 33 % | - (20 false) | 0.80 |" in text
