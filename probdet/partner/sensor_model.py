"""The sensor model: the sensor functions and both partner methods' parameters (``models/sensors/*.yaml``).

A ``probdet-sensors/1`` file loads into one :class:`SensorModel` (``probdet.io.sensor_file.
load_sensor_model``); ``SensorModel()`` is the shipped ``models/sensors/default.yaml``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from probdet.partner.evidence_params import EvidenceParams
from probdet.partner.friendliness_params import PaperMapParams
from probdet.partner.sensor_functions import Functions

__all__ = ["SENSORS_FORMAT", "SensorModel"]

SENSORS_FORMAT = "probdet-sensors/1"


@dataclass(frozen=True, slots=True)
class SensorModel:
    """A ``models/sensors/*.yaml`` file: the functions and both methods' parameters.

    ``SensorModel()`` is the shipped ``models/sensors/default.yaml`` (a test keeps them equal).
    """

    functions: Functions = field(default_factory=Functions)
    paper: PaperMapParams = field(default_factory=PaperMapParams)
    evidence: EvidenceParams = field(default_factory=EvidenceParams)
