"""Tiny experiments for the runner tests: 1-s sequences, one or two fast methods."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

ROOT = Path(__file__).resolve().parents[2]

# route B: the person crosses in front of the robot within the first second
TINY = {"name": "tiny", "scenarios": ["p2"], "methods": ["paper", "probabilistic"], "seeds": [0, 1], "duration_s": 0.8}


def write_config(folder: Path, doc: dict, name: str = "exp.yaml") -> Path:
    """Write ``doc`` (with the format key added) as a YAML experiment file in ``folder``."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_text(yaml.safe_dump({"format": "probdet-experiment/1", **doc}, sort_keys=False), encoding="utf-8")
    return path


@pytest.fixture(scope="session")
def reference(tmp_path_factory):
    """The tiny experiment run once in this process (jobs=1): (experiment, RunResult)."""
    from probdet.experiments.config import load_experiment
    from probdet.experiments.report import write_report
    from probdet.experiments.runner import RunOptions, run_experiment

    base = tmp_path_factory.mktemp("ref")
    exp = load_experiment(write_config(base, TINY))
    result = run_experiment(exp, RunOptions(results_dir=base / "results", jobs=1))
    write_report(result)
    return exp, result
