"""Gain compensation: the previous tracking image times the global gain between it and the current one.

Lucas-Kanade assumes brightness constancy; a change of exposure or of the light breaks it for
every window at once. The gain is the median, over a fixed sample of annulus pixels, of their
brightness ratio (robust to what moves or enters the view); below a 0.3 % change the previous image
is used as it is.
"""

from __future__ import annotations

import cv2
import numpy as np

from probdet._jit import twin
from probdet.camera import HyperbolicMirror
from probdet.detectors import _gain_compiled

__all__ = ["gain_sample", "median_gain", "gain_matched", "with_gain"]

MIN_LEVEL = 16.0  # darker pixels of the previous image do not vote [grey level]
MIN_COUNT = 100  # fewer voting pixels: the gain is unknown (NaN)


def gain_sample(camera: HyperbolicMirror, shape: tuple[int, int]) -> np.ndarray:
    """Flat indices (K,) intp of every sixth pixel, in both directions, inside the usable annulus of an
    image of ``shape`` (H, W): about a thousand pixels, the median to 0.1 %."""
    h, w = shape
    v, u = np.mgrid[0:h:6, 0:w:6]
    r = np.hypot(u - camera.cx, v - camera.cy)
    inside = (r > camera.r_min_px + 2) & (r < camera.r_max_px - 2)
    return (v[inside] * w + u[inside]).astype(np.intp)


def median_gain(prev_gray: np.ndarray, gray: np.ndarray, sample: np.ndarray) -> float:
    """Median of ``gray / prev_gray`` over the pixels ``sample`` (K,) lit in ``prev_gray`` (images uint8,
    same shape); NaN when fewer than ``MIN_COUNT`` are lit."""
    return float(_median_gain(prev_gray, gray, sample, MIN_LEVEL, MIN_COUNT))


def gain_matched(prev_gray: np.ndarray, gray: np.ndarray, sample: np.ndarray) -> np.ndarray:
    """``prev_gray`` (H, W) uint8 times the gain to ``gray`` (:func:`median_gain` over ``sample``), or
    ``prev_gray`` itself when the gain is within 0.3 % of 1 or unknown."""
    return with_gain(prev_gray, median_gain(prev_gray, gray, sample))


def with_gain(prev_gray: np.ndarray, gain: float) -> np.ndarray:
    """``prev_gray`` (H, W) uint8 times ``gain`` [1] (a :func:`median_gain`), or ``prev_gray`` itself when
    the gain is within 0.3 % of 1 or unknown (NaN)."""
    if not abs(gain - 1.0) >= 3e-3:  # also NaN: too few lit pixels to tell
        return prev_gray
    return cv2.convertScaleAbs(prev_gray, alpha=gain)


def _median_gain_numpy(
    prev_gray: np.ndarray, gray: np.ndarray, sample: np.ndarray, min_level: float, min_count: int
) -> float:
    """:func:`median_gain` in numpy, with its thresholds as arguments."""
    g0 = prev_gray.reshape(-1)[sample].astype(float)
    g1 = gray.reshape(-1)[sample].astype(float)
    lit = g0 >= min_level
    return float(np.median(g1[lit] / g0[lit])) if lit.sum() >= min_count else np.nan


# the kernel's one dispatch point (probdet._jit): the compiled twin with Numba, else the numpy form
_median_gain = twin(_gain_compiled.median_gain, _median_gain_numpy)
