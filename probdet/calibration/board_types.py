"""Inputs and settings of the board calibration: a view of the board, the free intrinsics, the options."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from probdet.calibration.omni import INTRINSIC_NAMES
from probdet.errors import InputError, check_finite, check_shape

__all__ = ["BoardView", "BoardModel", "BoardOptions", "Distortion", "Focal"]

Distortion = Literal["none", "radial", "full"]
Focal = Literal["single", "separate"]


@dataclass(frozen=True, slots=True)
class BoardView:
    """One view of a planar board: its corners on the board and in the image.

    Attributes
    ----------
    name : str
        Image file name or view label, used in reports.
    points_board : ndarray, shape (N, 3)
        Corner positions in the board frame, third coordinate 0 [m, or the file's unit].
    pixels_uv : ndarray, shape (N, 2)
        Their pixels (u column, v row), 0-based [px].
    """

    name: str
    points_board: np.ndarray
    pixels_uv: np.ndarray

    def __post_init__(self) -> None:
        n = check_shape(self.points_board, "(N, 3)", name=f"view {self.name}: points_board")["N"]
        check_shape(self.pixels_uv, f"({n}, 2)", name=f"view {self.name}: pixels_uv")
        check_finite(self.points_board, name=f"view {self.name}: points_board")
        check_finite(self.pixels_uv, name=f"view {self.name}: pixels_uv")
        if np.any(self.points_board[:, 2] != 0.0):
            raise InputError(f"view {self.name}: board points must be planar (third coordinate 0)")


@dataclass(frozen=True, slots=True)
class BoardModel:
    """Which intrinsics are free.

    ``xi=None`` fits xi; a number holds it there (1.0 for a parabolic mirror). ``focal="single"``
    fits one gamma for both axes (the hyperbolic-mirror model), ``"separate"`` gamma_x and
    gamma_y (OpenCV omnidir, Mei). ``distortion``: ``"none"``, ``"radial"`` (k1, k2) or
    ``"full"`` (k1, k2, p1, p2).
    """

    xi: float | None = None
    focal: Focal = "separate"
    distortion: Distortion = "none"

    def __post_init__(self) -> None:
        if self.xi is not None and not (math.isfinite(self.xi) and self.xi >= 0.0):
            raise InputError(f"a fixed xi must be a number >= 0, got {self.xi!r}")
        if self.focal not in ("single", "separate"):
            raise InputError(f"focal must be 'single' or 'separate', got {self.focal!r}")
        if self.distortion not in ("none", "radial", "full"):
            raise InputError(f"distortion must be 'none', 'radial' or 'full', got {self.distortion!r}")

    def free_names(self) -> tuple[str, ...]:
        """Names of the fitted coordinates (``gamma`` stands for both axes when single)."""
        names = [] if self.xi is not None else ["xi"]
        names += ["gamma"] if self.focal == "single" else ["gamma_x", "gamma_y"]
        names += ["cx", "cy"]
        names += {"none": [], "radial": ["k1", "k2"], "full": ["k1", "k2", "p1", "p2"]}[self.distortion]
        return tuple(names)

    def embedding(self) -> np.ndarray:
        """E (9, k): the full intrinsics are ``theta = theta_fixed + E z`` for the free z (k,)."""
        names = self.free_names()
        E = np.zeros((9, len(names)))
        for j, name in enumerate(names):
            for target in ("gamma_x", "gamma_y") if name == "gamma" else (name,):
                E[INTRINSIC_NAMES.index(target), j] = 1.0
        return E


@dataclass(frozen=True, slots=True)
class BoardOptions:
    """Numerical and rejection settings of :func:`calibrate_board`."""

    reject_factor: float = 3.0  # a view whose RMS exceeds this times the median view RMS ...
    reject_min_px: float = 1.0  # ... and this [px] is set aside and the rest refitted
    init_reject_px: float = 20.0  # after initialisation: a view missing by more [px] and by more
    # than 10x the best view is set aside before the joint fit (wrong corner order, another board)
    min_views: int = 3  # fewest views a calibration accepts
    max_rounds: int = 10  # reject-and-refit rounds at most
    max_iterations: int = 100  # Levenberg-Marquardt iterations per round

    def __post_init__(self) -> None:
        if not (self.reject_factor > 1.0 and self.reject_min_px > 0.0 and self.init_reject_px > 0.0):
            raise InputError("reject_factor must be > 1, reject_min_px and init_reject_px > 0 px")
        if self.min_views < 1 or self.max_rounds < 1 or self.max_iterations < 1:
            raise InputError("min_views, max_rounds and max_iterations must be >= 1")
