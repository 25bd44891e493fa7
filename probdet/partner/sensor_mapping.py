"""A :class:`SensorModel` from a plain mapping and back: the ``probdet-sensors/1`` keys (``*_deg``) over defaults.

Used for sensor-model files (:mod:`probdet.io.sensor_file`) and for experiments' parameter overrides.
"""

from __future__ import annotations

import dataclasses
import math
import typing
from typing import Any

from probdet.errors import InputError
from probdet.partner.sensor_model import SENSORS_FORMAT, SensorModel

__all__ = ["sensor_model_from_mapping", "sensor_model_mapping"]


def sensor_model_from_mapping(data: Any, *, base: SensorModel | None = None) -> SensorModel:
    """The :class:`SensorModel` of a ``probdet-sensors/1`` mapping ``data`` (without ``format``) over ``base``.

    Keys left out keep ``base`` (default ``SensorModel()``); ``*_deg`` keys fill ``*_rad`` fields; unknown keys
    are refused, naming the key.
    """
    return _build(SensorModel, data, "", SensorModel() if base is None else base)


def _file_key(field_name: str) -> str:
    return field_name[:-4] + "_deg" if field_name.endswith("_rad") else field_name


def _build(cls: type, data: Any, where: str, base: Any) -> Any:
    """Dataclass ``cls`` from a file mapping over the defaults ``base`` (an instance of ``cls``).

    ``*_deg`` keys fill ``*_rad`` fields (converted once, here); unknown keys are refused.
    """
    if not isinstance(data, dict):
        raise InputError("must be a mapping", where=f"field '{where}'" if where else None)
    hints = typing.get_type_hints(cls)
    by_key = {_file_key(f.name): f.name for f in dataclasses.fields(cls)}
    kwargs: dict[str, Any] = {f.name: getattr(base, f.name) for f in dataclasses.fields(cls)}
    for key, value in data.items():
        path = f"{where}.{key}" if where else str(key)
        if key not in by_key:
            raise InputError(f"unknown key; valid keys are {', '.join(by_key)}", where=f"field '{path}'")
        name = by_key[key]
        hint = hints[name]
        scale = math.pi / 180.0 if name.endswith("_rad") else 1.0
        if dataclasses.is_dataclass(hint):
            kwargs[name] = _build(hint, value, path, getattr(base, name))
        elif typing.get_origin(hint) is tuple:
            if not isinstance(value, list) or not all(_is_number(v) for v in value):
                raise InputError(f"must be a list of numbers, got {value!r}", where=f"field '{path}'")
            kwargs[name] = tuple(float(v) * scale for v in value)
        else:
            if not _is_number(value):
                raise InputError(f"must be a number, got {value!r}", where=f"field '{path}'")
            kwargs[name] = float(value) * scale
    try:
        return cls(**kwargs)
    except InputError as exc:
        inner = exc.where[len("field '") : -1] if exc.where and exc.where.startswith("field '") else None
        full = ".".join(p for p in (where, _file_key(inner) if inner else None) if p)
        raise InputError(exc.problem, where=f"field '{full}'" if full else None) from None


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def sensor_model_mapping(model: SensorModel) -> dict[str, Any]:
    """The ``probdet-sensors/1`` mapping of ``model`` (degrees where the file uses them)."""

    def conv(obj: Any) -> Any:
        out: dict[str, Any] = {}
        for f in dataclasses.fields(obj):
            v = getattr(obj, f.name)
            scale = 180.0 / math.pi if f.name.endswith("_rad") else 1.0
            if dataclasses.is_dataclass(v):
                out[_file_key(f.name)] = conv(v)
            elif isinstance(v, tuple):
                out[_file_key(f.name)] = [round(x * scale, 9) for x in v]
            else:
                out[_file_key(f.name)] = round(v * scale, 9) if math.isfinite(v) else v
        return out

    return {"format": SENSORS_FORMAT, **conv(model)}
