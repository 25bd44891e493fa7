"""Sensor-model files (``models/sensors/*.yaml``, ``probdet-sensors/1``)."""

from __future__ import annotations

from pathlib import Path

from probdet.errors import InputError, check_format
from probdet.io.yamlio import load_yaml
from probdet.partner.sensor_mapping import sensor_model_from_mapping
from probdet.partner.sensor_model import SENSORS_FORMAT, SensorModel

__all__ = ["load_sensor_model"]


def load_sensor_model(path: str | Path) -> SensorModel:
    """Read a ``probdet-sensors/1`` file into a :class:`SensorModel`; errors name file and key.

    Keys left out keep the defaults of ``SensorModel()``; unknown keys are refused.
    """
    path = Path(path)
    data = load_yaml(path)
    if "format" not in data:
        raise InputError(f"missing 'format: {SENSORS_FORMAT}'", source=path, where="field 'format'")
    try:
        check_format(data["format"], SENSORS_FORMAT)
        return sensor_model_from_mapping({k: v for k, v in data.items() if k != "format"})
    except InputError as exc:
        raise exc.with_source(path) from None
