"""The detector protocol, its frame and detection types, and the registry of methods."""

from __future__ import annotations

import importlib
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np

from probdet.camera import HyperbolicMirror
from probdet.errors import InputError
from probdet.floor import FreeSpace

__all__ = ["Frame", "Detection", "Detector", "make_detector", "detector_names", "REGISTRY"]


@dataclass(frozen=True, slots=True)
class Frame:
    """One camera frame with its odometry.

    Attributes
    ----------
    index : int
        Frame number in the sequence.
    t : float
        Time stamp [s].
    image : ndarray, shape (H, W, 3), uint8
        BGR image (OpenCV channel order).
    pose : ndarray, shape (3,)
        Odometry pose (x [m], y [m], theta [rad]) of the robot in its odometry frame.
    """

    index: int
    t: float
    image: np.ndarray
    pose: np.ndarray


@dataclass(frozen=True, slots=True)
class Detection:
    """A moving obstacle after grouping: its foot point on the floor (robot frame).

    ``score`` is in [0, 1]: a probability for probabilistic methods, 1 for deterministic ones.
    """

    bearing_rad: float  # atan2(y, x), counter-clockwise
    range_m: float  # distance from the robot origin [m]
    x_m: float  # robot frame [m]
    y_m: float  # robot frame [m]
    score: float


class Detector(Protocol):
    """What every method answers, frame by frame, in constant memory."""

    def step(self, frame: Frame) -> list[Detection]:
        """Process one frame; return the moving obstacles detected in it."""
        ...


# method name -> "module:factory"; the factory takes (camera, config, free_space=...) keywords
REGISTRY: dict[str, str] = {
    "paper": "probdet.detectors.paper:make_paper",
    "simple": "probdet.detectors.paper:make_simple",
    "probabilistic": "probdet.detectors.probabilistic:make_probabilistic",
    "previous": "probdet.detectors.previous:make_previous",
}


def detector_names() -> list[str]:
    """Names of the registered methods."""
    return sorted(REGISTRY)


def make_detector(
    name: str, camera: HyperbolicMirror, config: Mapping[str, Any] | None = None, *, free_space: FreeSpace | None
) -> Detector:
    """Build the detector ``name`` for ``camera`` with parameter overrides ``config``.

    Parameters
    ----------
    name : str
        One of :func:`detector_names`; an unknown name lists the valid ones.
    camera : HyperbolicMirror
    config : mapping, optional
        Parameter overrides (keys of the method's parameter dataclass); unknown keys are refused.
    free_space : probdet.floor.FreeSpace
        Floor rectangle known free in the first frame, for floor-colour learning.
    """
    if name not in REGISTRY:
        raise InputError(f"unknown method {name!r}; valid methods are {', '.join(detector_names())}")
    mod_name, _, factory = REGISTRY[name].partition(":")
    mod = importlib.import_module(mod_name)
    return getattr(mod, factory)(camera, dict(config or {}), free_space=free_space)
