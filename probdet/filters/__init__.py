"""Reusable batched estimators: Kalman filters, multiple-model estimation, consistency checks.

Everything here works on ``N`` independent filters at once, held as stacked arrays (``x`` of
shape ``(N, n)``, ``P`` of shape ``(N, n, n)``), with filterpy's names where they overlap.
See ``docs/filters.md`` for a tour with runnable examples.
"""

from probdet.filters._kernels import NotPositiveDefiniteError
from probdet.filters.bank import TrackBank, assign, concatenate, num_rows, take
from probdet.filters.imm import IMMState, IMMUpdateResult, combine, imm_predict, imm_update, mixing_probabilities
from probdet.filters.kalman import GaussianState, UpdateResult, predict, update
from probdet.filters.stateful import BatchIMMEstimator, BatchKalmanFilter

__all__ = [
    "GaussianState",
    "UpdateResult",
    "predict",
    "update",
    "NotPositiveDefiniteError",
    "BatchKalmanFilter",
    "TrackBank",
    "take",
    "concatenate",
    "assign",
    "num_rows",
    "IMMState",
    "IMMUpdateResult",
    "mixing_probabilities",
    "imm_predict",
    "imm_update",
    "combine",
    "BatchIMMEstimator",
]
