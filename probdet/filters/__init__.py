"""Reusable batched estimators: Kalman filters, multiple-model estimation, consistency checks.

Everything here works on ``N`` independent filters at once, held as stacked arrays (``x`` of
shape ``(N, n)``, ``P`` of shape ``(N, n, n)``), with filterpy's names where they overlap.
See ``docs/filters.md`` for a tour with runnable examples.
"""

from probdet.filters._kernels import NotPositiveDefiniteError
from probdet.filters.kalman import GaussianState, UpdateResult, predict, update
from probdet.filters.stateful import BatchKalmanFilter

__all__ = [
    "GaussianState",
    "UpdateResult",
    "predict",
    "update",
    "NotPositiveDefiniteError",
    "BatchKalmanFilter",
]
