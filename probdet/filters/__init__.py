"""Reusable batched estimators: Kalman filters, multiple-model estimation, consistency checks.

Everything here works on ``N`` independent filters at once, held as stacked arrays (``x`` of
shape ``(N, n)``, ``P`` of shape ``(N, n, n)``), with filterpy's names where they overlap.
Every kernel is a plain numpy reference with a compiled twin (Numba, ``pip install probdet[fast]``);
:func:`backend` says which one runs by default, and each function takes ``backend=`` to choose.
See ``docs/filters.md`` for a tour with runnable examples.
"""

from probdet.filters._dispatch import backend
from probdet.filters._reference import NotPositiveDefiniteError
from probdet.filters.bank import TrackBank, assign, concatenate, num_rows, take
from probdet.filters.consistency import ConsistencyResult, average_test, chi2_interval, nees, nees_test, nis, nis_test
from probdet.filters.gating import chi2_cdf, chi2_gate, chi2_threshold
from probdet.filters.imm import (
    IMMState,
    IMMUpdateResult,
    combine,
    imm_predict,
    imm_step,
    imm_update,
    mixing_probabilities,
)
from probdet.filters.kalman import GaussianState, UpdateResult, predict, update
from probdet.filters.stateful import BatchIMMEstimator, BatchKalmanFilter

__all__ = [
    "backend",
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
    "imm_step",
    "combine",
    "BatchIMMEstimator",
    "nees",
    "nis",
    "chi2_interval",
    "ConsistencyResult",
    "average_test",
    "nees_test",
    "nis_test",
    "chi2_gate",
    "chi2_cdf",
    "chi2_threshold",
]
