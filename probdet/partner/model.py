"""Sensor events and partner choices, the values both partner methods take and return.

The robot's four interaction functions (paper Section 2.1.2, Table 1) are ``tactile``,
``speech``, ``sound`` (source localisation) and ``face`` (localisation). Which fields each one
measures is fixed by FORMATS.md: tactile gives the bearing of the touched sensor and a
stimulus, speech gives nothing but the fact that words were recognised, sound gives a bearing,
face gives bearing and range. Everything else about them (effective range, errors, rates) is
a :class:`~probdet.partner.sensor_functions.FunctionSpec` of the sensor model (:mod:`probdet.partner.sensor_model`,
re-exported here).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from probdet.errors import InputError
from probdet.partner.evidence_params import EvidenceFunction, EvidenceFunctions, EvidenceParams
from probdet.partner.friendliness_params import PaperMapParams
from probdet.partner.sensor_functions import FUNCTIONS, Functions, FunctionSpec, PerFunction
from probdet.partner.sensor_model import SENSORS_FORMAT, SensorModel
from probdet.partner.track_params import TrackingParams

__all__ = [
    "FUNCTIONS",
    "MEASURES",
    "STIMULI",
    "Events",
    "FunctionSpec",
    "Functions",
    "PerFunction",
    "PaperMapParams",
    "EvidenceFunction",
    "EvidenceFunctions",
    "EvidenceParams",
    "TrackingParams",
    "SensorModel",
    "PartnerTrack",
    "frames",
    "SENSORS_FORMAT",
]

TACTILE, SPEECH, SOUND, FACE = range(4)
#: fields each function measures (FORMATS.md): a blank field means "not measured"
MEASURES: dict[str, frozenset[str]] = {
    "tactile": frozenset({"bearing", "stimulus"}),
    "speech": frozenset(),
    "sound": frozenset({"bearing"}),
    "face": frozenset({"bearing", "range"}),
}
STIMULI: dict[str, int] = {"comfortable": 1, "uncomfortable": -1}


@dataclass(frozen=True, slots=True)
class Events:
    """A time-ordered event log (``events.csv``), one entry per sensor report.

    Attributes
    ----------
    t : ndarray, shape (N,) [s]
        Non-decreasing time stamps.
    function : ndarray of int, shape (N,)
        Index into :data:`FUNCTIONS`.
    bearing_rad : ndarray, shape (N,) [rad]
        Robot frame, ``atan2(Y, X)`` in [-pi, pi); NaN where the function does not measure it.
    range_m : ndarray, shape (N,) [m]
        Distance from the robot; NaN where not measured.
    stimulus : ndarray of int, shape (N,)
        +1 comfortable, -1 uncomfortable (tactile only), 0 otherwise.
    """

    t: np.ndarray
    function: np.ndarray
    bearing_rad: np.ndarray
    range_m: np.ndarray
    stimulus: np.ndarray

    def __post_init__(self) -> None:
        n = np.shape(self.t)
        for f in ("function", "bearing_rad", "range_m", "stimulus"):
            if np.shape(getattr(self, f)) != n or len(n) != 1:
                raise InputError(f"events.{f} must have shape {n} like events.t, got {np.shape(getattr(self, f))}")
        if n[0] and np.any(np.diff(self.t) < 0):
            raise InputError("events must be in time order")

    def __len__(self) -> int:
        return int(np.shape(self.t)[0])

    @classmethod
    def empty(cls) -> Events:
        z = np.zeros(0)
        return cls(t=z, function=z.astype(int), bearing_rad=z, range_m=z, stimulus=z.astype(int))


def frames(
    events: Events, *, window_s: float = 0.0, steps_t: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """(F,) first and (F,) one-past-last event index of each frame of the log.

    With ``window_s = 0`` a frame is a run of equal time stamps: the reports of one camera frame
    (its faces), one scan of the microphone array. With ``window_s > 0`` a frame is the run of
    events in one slot ``((j - 1) w, j w]`` of a fixed grid of width ``w = window_s`` [s], so that a
    log whose every report carries its own time stamp is still taken a few reports at a time. With
    ``steps_t`` (K,) [s], no frame holds events on both sides of a step (``t <= step`` and
    ``t > step``), so a step sees whole frames only. The frames are taken together by
    :func:`~probdet.partner.grid.update_frame` and :func:`~probdet.partner.friendliness.mark_frame`.

    Examples
    --------
    >>> ev = Events(t=np.array([0.0, 0.0, 0.2, 0.4, 0.4]), function=np.zeros(5, int),
    ...             bearing_rad=np.zeros(5), range_m=np.zeros(5), stimulus=np.zeros(5, int))
    >>> [a.tolist() for a in frames(ev)]
    [[0, 2, 3], [2, 3, 5]]
    >>> ev = Events(t=np.array([0.001, 0.013, 0.019, 0.021, 0.5]), function=np.zeros(5, int),
    ...             bearing_rad=np.zeros(5), range_m=np.zeros(5), stimulus=np.zeros(5, int))
    >>> [a.tolist() for a in frames(ev, window_s=0.02)]
    [[0, 3, 4], [3, 4, 5]]
    >>> [a.tolist() for a in frames(ev, window_s=0.02, steps_t=np.array([0.0, 0.015]))]
    [[0, 2, 3, 4], [2, 3, 4, 5]]
    """
    t = np.asarray(events.t, dtype=float)
    if not t.size:
        return np.zeros(0, dtype=int), np.zeros(0, dtype=int)
    if not (window_s >= 0.0 and np.isfinite(window_s)):
        raise ValueError(f"window_s={window_s!r} must be finite and >= 0 [s]")
    key = np.ceil(t / window_s - 1e-9) if window_s > 0 else t  # equal times share a slot
    new = np.r_[True, key[1:] != key[:-1]]
    if steps_t is not None:  # the first step that sees each event
        step = np.searchsorted(np.asarray(steps_t, dtype=float), t - 1e-9, side="left")
        new |= np.r_[True, step[1:] != step[:-1]]
    starts = np.flatnonzero(new)
    return starts, np.r_[starts[1:], t.size].astype(int)


@dataclass(frozen=True, slots=True)
class PartnerTrack:
    """A method's choice per step (what ``partners.csv`` holds).

    Attributes
    ----------
    t : ndarray, shape (K,) [s]
        Step times ``k * step_s``.
    band, sector : ndarray of int, shape (K,)
        Selected cell; -1 for nobody.
    bearing_rad, range_m : ndarray, shape (K,)
        Estimated position of the partner (robot frame); NaN for nobody (range NaN when unknown).
    friendliness : ndarray, shape (K,)
        The selected cell's friendliness; NaN for nobody.
    explanations : tuple of str, length K, or None
        Why each choice was made (``--explain``).
    maps : ndarray, shape (K, B, S), or None
        The friendliness of every cell at every step (for plots and animations).
    """

    t: np.ndarray
    band: np.ndarray
    sector: np.ndarray
    bearing_rad: np.ndarray
    range_m: np.ndarray
    friendliness: np.ndarray
    explanations: tuple[str, ...] | None = None
    maps: np.ndarray | None = None

    def __post_init__(self) -> None:
        n = np.shape(self.t)
        for f in ("band", "sector", "bearing_rad", "range_m", "friendliness"):
            if np.shape(getattr(self, f)) != n:
                raise InputError(f"partners.{f} must have shape {n}, got {np.shape(getattr(self, f))}")
        if np.any((np.asarray(self.band) < 0) != (np.asarray(self.sector) < 0)):
            raise InputError("band and sector must both be -1 (nobody) or both be a cell")
