"""Parameters of the "previous" comparison method (:mod:`probdet.detectors.previous`)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Literal

from probdet.errors import InputError

__all__ = ["PreviousParams"]

_INT_FIELDS = (
    "panorama_width",
    "seam_pad_cols",
    "farneback_levels",
    "farneback_winsize",
    "farneback_iterations",
    "background_bands",
    "background_degree",
    "background_iterations",
    "background_stride",
    "background_min_px",
    "texture_block",
    "close_px",
    "min_blob_px",
)
_FLOAT_FIELDS = (
    "inner_margin_px",
    "interval_s",
    "background_tukey",
    "min_texture",
    "residual_px",
    "residual_rel",
    "group_deg",
)
_CHOICES = {"flow_method": ("dis", "farneback"), "dis_preset": ("ultrafast", "fast", "medium")}


@dataclass(frozen=True, slots=True)
class PreviousParams:
    """Parameters of the panorama + background-motion method; defaults suit 320x240 images.

    Panorama pixels are the unit of every flow quantity: with the default 720 columns one column
    is 0.5 deg of bearing, and one row is one image pixel of radius.
    """

    panorama_width: int = 720  # columns over 360 deg [px]
    panorama_rows: int | None = None  # rows over [r_min_px, r_max_px]; None: one per px of radius
    seam_pad_cols: int = 32  # columns repeated across the +-180 deg seam before the flow [px]
    inner_margin_px: float = 4.0  # rows within this image radius of r_min_px are not tested [px]
    interval_s: float = 0.1  # compare with the newest frame at least this much older [s]; 0: previous
    flow_method: Literal["dis", "farneback"] = "dis"  # OpenCV dense optical flow
    dis_preset: Literal["ultrafast", "fast", "medium"] = "medium"  # DIS preset (flow_method dis)
    farneback_levels: int = 3  # pyramid levels (flow_method farneback)
    farneback_winsize: int = 15  # averaging window [px] (flow_method farneback)
    farneback_iterations: int = 3  # iterations per level (flow_method farneback)
    background_bands: int = 18  # column bands of the background model (18: 20 deg each)
    background_degree: int = 2  # degree of the background's polynomial in the row, per band
    background_iterations: int = 3  # passes of iteratively reweighted least squares
    background_tukey: float = 4.685  # Tukey biweight cut-off [robust sigmas of the residual]
    background_stride: int = 2  # fit the background on every n-th row and column [px]
    background_min_px: int = 8  # textured samples a band needs for its own fit [samples]
    texture_block: int = 5  # window of the structure tensor [px], odd
    min_texture: float = 4.0  # smallest eigenvalue of the structure tensor [(grey level/px)^2]
    residual_px: float = 1.0  # flow difference from the background that counts as motion [px]
    residual_rel: float = 0.25  # plus this fraction of the background flow's magnitude [1]
    close_px: int = 5  # side of the closing applied to the motion mask [px]; 0 or 1: none
    min_blob_px: int = 16  # smallest blob kept [panorama px]
    group_deg: float = 10.0  # blobs closer than this in bearing are one detection [deg]

    def __post_init__(self) -> None:
        for name in _INT_FIELDS:
            _check_int(name, getattr(self, name))
        if self.panorama_rows is not None:
            _check_int("panorama_rows", self.panorama_rows)
        for name in _FLOAT_FIELDS:
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise InputError(f"must be a finite number, got {v!r}", where=f"field '{name}'")
            object.__setattr__(self, name, float(v))
        for name, choices in _CHOICES.items():
            if getattr(self, name) not in choices:
                raise InputError(
                    f"must be one of {', '.join(choices)}, got {getattr(self, name)!r}", where=f"field '{name}'"
                )
        _need(36 <= self.panorama_width <= 8192, "panorama_width", "must be in 36 .. 8192 columns")
        _need(
            self.panorama_rows is None or 8 <= self.panorama_rows <= 4096,
            "panorama_rows",
            "must be in 8 .. 4096 rows (or null for one per pixel of radius)",
        )
        _need(
            0 <= self.seam_pad_cols <= self.panorama_width // 2,
            "seam_pad_cols",
            f"must be in [0, panorama_width / 2 = {self.panorama_width // 2}]",
        )
        _need(self.inner_margin_px >= 0.0, "inner_margin_px", "must be >= 0 px")
        _need(0.0 <= self.interval_s <= 10.0, "interval_s", "must be in [0, 10] s")
        _need(self.farneback_levels >= 1, "farneback_levels", "must be >= 1")
        _need(3 <= self.farneback_winsize <= 101, "farneback_winsize", "must be in 3 .. 101 px")
        _need(self.farneback_iterations >= 1, "farneback_iterations", "must be >= 1")
        _need(
            3 <= self.background_bands <= self.panorama_width,
            "background_bands",
            f"must be in [3, panorama_width = {self.panorama_width}]",
        )
        _need(0 <= self.background_degree <= 4, "background_degree", "must be in [0, 4]")
        _need(1 <= self.background_iterations <= 100, "background_iterations", "must be in 1 .. 100")
        _need(self.background_tukey > 0.0, "background_tukey", "must be > 0")
        _need(1 <= self.background_stride <= 64, "background_stride", "must be in 1 .. 64 px")
        _need(self.background_min_px >= 1, "background_min_px", "must be >= 1 sample")
        _need(
            3 <= self.texture_block <= 101 and self.texture_block % 2 == 1,
            "texture_block",
            "must be an odd number in 3 .. 101 px",
        )
        _need(self.min_texture >= 0.0, "min_texture", "must be >= 0")
        _need(self.residual_px > 0.0, "residual_px", "must be > 0 px")
        _need(self.residual_rel >= 0.0, "residual_rel", "must be >= 0")
        _need(0 <= self.close_px <= 101, "close_px", "must be in 0 .. 101 px")
        _need(self.min_blob_px >= 1, "min_blob_px", "must be >= 1 px")
        _need(0.0 <= self.group_deg < 180.0, "group_deg", "must be in [0, 180) deg")


def _check_int(name: str, v: Any) -> None:
    if isinstance(v, bool) or not isinstance(v, int):
        raise InputError(f"must be an integer, got {v!r}", where=f"field '{name}'")


def _need(cond: bool, name: str, problem: str) -> None:
    if not cond:
        raise InputError(problem, where=f"field '{name}'")
