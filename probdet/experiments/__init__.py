"""Experiments: configs, the runner (local processes or Dask), comparisons, reports and plots.

An experiment file (``format: probdet-experiment/1``, see ``experiments/README.md``) names
scenarios, methods with parameter overrides, seeds and an optional sweep.
:func:`~probdet.experiments.config.load_experiment` validates it,
:func:`~probdet.experiments.runner.run_experiment` runs every missing cell and writes
``results/<name>/`` (``cells.csv``, ``summary.json``, ``report.md``), and
:func:`~probdet.experiments.compare.compare_experiment` adds the plots and the overlay strip.
"""

from probdet.experiments.config import Experiment, load_experiment, parse_experiment
from probdet.experiments.runner import RunOptions, RunResult, run_experiment

__all__ = ["Experiment", "load_experiment", "parse_experiment", "RunOptions", "RunResult", "run_experiment"]
