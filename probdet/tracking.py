"""Pyramidal Lucas-Kanade tracking of boundary points (paper Section 3.2.1, ref. [23]).

OpenCV is wrapped at the edge: ``cv2.calcOpticalFlowPyrLK`` takes and returns (N, 1, 2) float32
and a status column; :func:`track_points` converts to (N, 2) float64 and one boolean ``valid``.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from probdet.errors import InputError, check_shape

__all__ = ["LKParams", "Track", "track_points", "to_gray"]


@dataclass(frozen=True, slots=True)
class LKParams:
    """Parameters of the pyramidal Lucas-Kanade tracker."""

    window_px: int = 15  # side of the square search window [px], odd
    levels: int = 3  # pyramid levels above the base image
    max_iter: int = 30  # iterations per level
    eps_px: float = 0.01  # convergence threshold [px]
    fb_max_px: float = 1.0  # forward-backward disagreement above which a track is invalid [px];
    # <= 0 switches the backward pass off
    min_eig: float = 1e-4  # OpenCV's minimum eigenvalue threshold (texture-less windows fail)

    def __post_init__(self) -> None:
        if self.window_px < 3 or self.window_px % 2 == 0:
            raise InputError(f"window_px={self.window_px} must be an odd integer >= 3")
        if not 0 <= self.levels <= 8:
            raise InputError(f"levels={self.levels} must be in 0..8")
        if self.max_iter < 1 or self.eps_px <= 0:
            raise InputError("max_iter must be >= 1 and eps_px > 0")


@dataclass(frozen=True, slots=True)
class Track:
    """Result of :func:`track_points`.

    Attributes
    ----------
    pixels_uv : ndarray, shape (N, 2)
        Tracked positions (u, v) in the second image [px]; NaN where ``valid`` is False.
    valid : ndarray of bool, shape (N,)
        Tracked (OpenCV status), finite, inside the image and passing the forward-backward check.
    fb_error_px : ndarray, shape (N,)
        Forward-backward disagreement [px] (NaN where not computed).
    """

    pixels_uv: np.ndarray
    valid: np.ndarray
    fb_error_px: np.ndarray


def to_gray(image: np.ndarray) -> np.ndarray:
    """(H, W) uint8 grey image of a (H, W, 3) BGR or (H, W) image."""
    return image if image.ndim == 2 else cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)


def track_points(gray0: np.ndarray, gray1: np.ndarray, pixels_uv: np.ndarray, params: LKParams,
                 *, pyr0: tuple | None = None, pyr1: tuple | None = None) -> Track:
    """Track (N, 2) pixels from grey image ``gray0`` to ``gray1`` with pyramidal LK.

    Points with NaN coordinates are skipped (invalid on output). Optional prebuilt pyramids
    (from ``cv2.buildOpticalFlowPyramid``) avoid rebuilding them for several calls.

    Returns
    -------
    Track
    """
    p = np.asarray(pixels_uv, dtype=float)
    check_shape(p, "(N, 2)", name="pixels_uv")
    n = p.shape[0]
    out = np.full((n, 2), np.nan)
    fb = np.full(n, np.nan)
    ok_in = np.all(np.isfinite(p), axis=1)
    valid = np.zeros(n, dtype=bool)
    if not ok_in.any():
        return Track(out, valid, fb)
    p0 = p[ok_in].astype(np.float32).reshape(-1, 1, 2)
    win = (params.window_px, params.window_px)
    crit = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, params.max_iter, params.eps_px)
    a = pyr0 if pyr0 is not None else gray0
    b = pyr1 if pyr1 is not None else gray1
    kw = dict(winSize=win, maxLevel=params.levels, criteria=crit, minEigThreshold=params.min_eig)
    p1, st, _ = cv2.calcOpticalFlowPyrLK(a, b, p0, None, **kw)
    p1f = p1.reshape(-1, 2).astype(float)
    good = st.ravel().astype(bool) & np.all(np.isfinite(p1f), axis=1)
    if params.fb_max_px > 0:
        p0r, st_r, _ = cv2.calcOpticalFlowPyrLK(b, a, p1, None, **kw)
        err = np.abs(p0r.reshape(-1, 2).astype(float) - p[ok_in]).max(axis=1)
        good &= st_r.ravel().astype(bool) & (err <= params.fb_max_px)
        fb[ok_in] = err
    h, w = gray1.shape[:2]
    good &= (p1f[:, 0] >= 0) & (p1f[:, 0] <= w - 1) & (p1f[:, 1] >= 0) & (p1f[:, 1] <= h - 1)
    idx = np.flatnonzero(ok_in)
    valid[idx] = good
    out[idx[good]] = p1f[good]
    return Track(out, valid, fb)
