"""The probabilistic detector (DESIGN.md "The probabilistic method"), ours, as a package of roles.

* ``params``: the parameters, one frozen dataclass per concern, built from flat config keys;
* ``noise``: the measurement and process noise of a set of tracks (pure functions);
* ``tracks``: the point tracks on a :class:`probdet.filters.TrackBank`, births and deaths;
* ``redetect``: the paper's dynamic threshold with a gate;
* ``gain``: the global gain between frames, for Lucas-Kanade;
* ``junction``: occlusion junctions and depth jumps along the rays, by the mirror's radial variance;
* ``mixture``: the measurement noise of a tracking window that straddles a nearer surface;
* ``detector``: :class:`ProbabilisticDetector`, which composes them frame by frame.
"""

from probdet.detectors.probabilistic.detector import ProbabilisticDetector, make_probabilistic
from probdet.detectors.probabilistic.noise import floor_covariance
from probdet.detectors.probabilistic.params import (
    Evidence,
    Grouping,
    MeasurementNoise,
    ProbParams,
    ProcessNoise,
    Threshold,
    TrackRules,
)

__all__ = [
    "ProbParams",
    "ProbabilisticDetector",
    "floor_covariance",
    "make_probabilistic",
    "MeasurementNoise",
    "ProcessNoise",
    "Evidence",
    "TrackRules",
    "Threshold",
    "Grouping",
]
