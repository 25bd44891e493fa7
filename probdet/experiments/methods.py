"""The methods an experiment can run, and the checks of their parameter overrides.

Detection methods are the registered detectors (:func:`probdet.detectors.base.detector_names`);
their overrides are the detector's parameter dataclass as nested mappings, checked by building
the detector once for a probe camera (so every check the detector makes is made at load time).
Partner methods are :data:`probdet.partner.METHODS`; their overrides are a sensor-model mapping
(the keys of ``models/sensors/*.yaml``) over the built-in model.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping
from typing import Any

from probdet.errors import InputError

__all__ = ["TASKS", "method_names", "check_params", "resolved_params", "sensor_model", "with_value"]

TASKS = ("detection", "partner")


def method_names(task: str) -> list[str]:
    """The valid method names of ``task`` (``detection`` or ``partner``)."""
    if task == "detection":
        from probdet.detectors.base import detector_names

        return detector_names()
    from probdet.partner import METHODS

    return list(METHODS)


def _probe_camera() -> Any:
    from probdet.camera import HyperbolicMirror

    return HyperbolicMirror(
        b=0.0234, c=0.0365, f=320.0, Z=-1.0, cx=160.0, cy=120.0, r_min_px=20.0, r_max_px=115.0, width=320, height=240
    )


def sensor_model(params: Mapping[str, Any] | None) -> Any:
    """The built-in :class:`~probdet.partner.model.SensorModel` with ``params`` (file keys) applied."""
    from probdet.partner.model import SensorModel
    from probdet.partner.sensor_mapping import sensor_model_from_mapping

    base = SensorModel()
    if not params:
        return base
    return sensor_model_from_mapping(dict(params), base=base)


def check_params(task: str, method: str, params: Mapping[str, Any]) -> None:
    """Raise :class:`InputError` when ``params`` are not valid overrides of ``method``."""
    if task == "detection":
        from probdet.detectors.base import make_detector
        from probdet.floor import FreeSpace

        make_detector(method, _probe_camera(), dict(params), free_space=FreeSpace(x=(-0.5, 0.5), y=(-1.0, 1.0)))
    else:
        sensor_model(params)


def resolved_params(task: str, method: str, params: Mapping[str, Any]) -> dict[str, Any]:
    """Every parameter of ``method`` with ``params`` applied, as a plain mapping (for summaries)."""
    if task == "detection":
        from probdet.detectors.base import make_detector
        from probdet.floor import FreeSpace
        from probdet.params_from_mapping import params_to_mapping

        det = make_detector(method, _probe_camera(), dict(params), free_space=FreeSpace(x=(-0.5, 0.5), y=(-1.0, 1.0)))
        p = getattr(det, "params", None)
        return params_to_mapping(p) if p is not None else dict(params)
    from probdet.partner.sensor_mapping import sensor_model_mapping

    return sensor_model_mapping(sensor_model(params))


def with_value(params: Mapping[str, Any], keys: tuple[str, ...], value: Any) -> dict[str, Any]:
    """A copy of the nested mapping ``params`` with ``keys`` (a path) set to ``value``.

    Examples
    --------
    >>> with_value({"odometry": {"rot_frac": 0.02}}, ("odometry", "trans_frac"), 0.05)
    {'odometry': {'rot_frac': 0.02, 'trans_frac': 0.05}}
    """
    out = copy.deepcopy(dict(params))
    node = out
    for k in keys[:-1]:
        child = node.get(k)
        if child is None:
            child = node[k] = {}
        elif not isinstance(child, dict):
            raise InputError(f"'{k}' is a value, not a mapping of parameters")
        node = child
    node[keys[-1]] = value
    return out
