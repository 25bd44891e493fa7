"""Experiments: configs, the runner (local processes or Dask), comparisons, reports and plots.

An experiment file (``format: probdet-experiment/1``, see ``experiments/README.md``) names
scenarios, methods with parameter overrides, seeds and an optional sweep.
:func:`~probdet.experiments.config.load_experiment` validates it,
:func:`~probdet.experiments.runner.run_experiment` runs every missing cell and writes
``results/<name>/`` (``cells.csv``, ``summary.json``),
:func:`~probdet.experiments.compare.compare_experiment` adds the plots and the overlay strip, and
:func:`~probdet.experiments.report.write_report` writes ``report.md`` from either's result.
"""

from probdet.experiments.config import Experiment, load_experiment, parse_experiment
from probdet.experiments.report import write_report
from probdet.experiments.results import RunResult
from probdet.experiments.runner import RunOptions, run_experiment

__all__ = [
    "Experiment",
    "load_experiment",
    "parse_experiment",
    "RunOptions",
    "RunResult",
    "run_experiment",
    "write_report",
]
