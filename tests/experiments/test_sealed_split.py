"""The sealed split: test seeds (10000-10199) appear only in the generalisation experiments."""

from __future__ import annotations

from pathlib import Path

from probdet.experiments.config import load_experiment
from probdet.io.yamlio import load_yaml

EXPERIMENTS = Path(__file__).resolve().parents[2] / "experiments"
SEALED = {"generalization.yaml", "partner_generalization.yaml"}
TEST = range(10000, 10200)


def test_only_the_generalisation_experiments_use_test_seeds():
    seen = set()
    for path in sorted(EXPERIMENTS.glob("*.yaml")):
        if load_yaml(path).get("format") != "probdet-experiment/1":  # a suite (regression.yaml) names experiments
            continue
        seeds = set(load_experiment(path).seeds)
        if path.name in SEALED:
            seen.add(path.name)
        else:
            assert not seeds & set(TEST), f"{path.name} uses sealed test seeds {sorted(seeds & set(TEST))[:5]}"
    assert "generalization.yaml" in seen


def test_the_generalisation_experiment_runs_only_test_seeds_and_its_design_twin_only_design_seeds():
    test = load_experiment(EXPERIMENTS / "generalization.yaml")
    design = load_experiment(EXPERIMENTS / "generalization_design.yaml")
    assert set(test.seeds) <= set(TEST) and len(test.seeds) >= 40
    assert all(0 <= s < 200 for s in design.seeds)
    assert [s.name for s in test.scenarios] == [s.name for s in design.scenarios] == ["random"]
    labels = ["previous", "simple", "paper", "probabilistic", "probabilistic_all_options"]
    assert [m.label for m in test.methods] == [m.label for m in design.methods] == labels
    assert [m.params for m in test.methods] == [m.params for m in design.methods]  # the same variants
