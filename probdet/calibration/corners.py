"""Checkerboard corners in omnidirectional images, with OpenCV wrapped at the edge.

``cv2.findChessboardCornersSB`` (the sector-based detector, with its own sub-pixel refinement)
is tried first; where it fails, ``cv2.findChessboardCorners`` with ``cv2.cornerSubPix`` in a small
window (the board's squares shrink and shear toward the mirror's centre, and a large window pulls
corners onto the neighbouring ones). OpenCV's ``(N, 1, 2)`` float32 becomes ``(N, 2)`` float64 at
once. A failed image is reported with a reason, never dropped silently.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from probdet.calibration.board import BoardView
from probdet.errors import InputError

__all__ = ["BoardPattern", "CornerResult", "detect_corners", "board_points"]


@dataclass(frozen=True, slots=True)
class BoardPattern:
    """A checkerboard: inner corners per row (cols) and per column (rows), square side [m]."""

    cols: int
    rows: int
    square_m: float

    def __post_init__(self) -> None:
        if not (3 <= self.cols <= 100 and 3 <= self.rows <= 100):  # OpenCV's detector needs 3 or more a side
            raise InputError(f"a board has 3 .. 100 inner corners a side, got {self.cols}x{self.rows}")
        if not 0.0 < self.square_m <= 10.0:
            raise InputError(f"the square size must be in (0, 10] m, got {self.square_m}")

    @classmethod
    def parse(cls, text: str, square_m: float) -> BoardPattern:
        """From ``"COLSxROWS"`` (inner corners, OpenCV's pattern size) and the square side [m]."""
        parts = text.lower().split("x")
        if len(parts) != 2 or not all(p.strip().isdigit() for p in parts):
            raise InputError(f"pattern must look like 8x6 (inner corners COLSxROWS), got {text!r}")
        return cls(int(parts[0]), int(parts[1]), float(square_m))


def board_points(pattern: BoardPattern) -> np.ndarray:
    """Board-frame corners (cols * rows, 3) [m] in OpenCV's order: row by row, ``k -> (k % cols, k // cols)``.

    Examples
    --------
    >>> board_points(BoardPattern(3, 3, 0.5))[:5, :2].tolist()
    [[0.0, 0.0], [0.5, 0.0], [1.0, 0.0], [0.0, 0.5], [0.5, 0.5]]
    """
    k = np.arange(pattern.cols * pattern.rows)
    return np.column_stack(
        [(k % pattern.cols) * pattern.square_m, (k // pattern.cols) * pattern.square_m, np.zeros(k.size)]
    )


@dataclass(frozen=True, slots=True)
class CornerResult:
    """Corners of one image: a :class:`BoardView` when found, else the reason it failed."""

    name: str
    view: BoardView | None
    reason: str
    method: str  # "sb", "classic" or "" when nothing was found


def detect_corners(gray: np.ndarray, pattern: BoardPattern, *, name: str, subpix_window_px: int = 5) -> CornerResult:
    """Find the board's inner corners in one grey image.

    Parameters
    ----------
    gray : ndarray, shape (H, W), uint8
    pattern : BoardPattern
    name : str
        Image name for the result and its reason.
    subpix_window_px : int
        Half-size of ``cv2.cornerSubPix``'s window for the classic detector [px] (OpenCV's
        ``winSize``); measured on Mei's parabolic set, 5 gives 0.39 px RMS, 7 and 11 move corners
        onto neighbours in the small squares near the centre (views then rejected).

    Returns
    -------
    CornerResult
    """
    if gray.ndim != 2 or gray.dtype != np.uint8:
        raise InputError(f"{name}: expected an (H, W) uint8 grey image, got {gray.shape} {gray.dtype}")
    size = (pattern.cols, pattern.rows)
    ok, c = cv2.findChessboardCornersSB(gray, size, flags=cv2.CALIB_CB_EXHAUSTIVE | cv2.CALIB_CB_ACCURACY)
    method = "sb"
    if not ok:
        ok, c = cv2.findChessboardCorners(gray, size, flags=cv2.CALIB_CB_ADAPTIVE_THRESH | cv2.CALIB_CB_NORMALIZE_IMAGE)
        method = "classic"
        if ok:
            crit = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 100, 1e-4)
            c = cv2.cornerSubPix(gray, c, (subpix_window_px, subpix_window_px), (-1, -1), crit)
    if not ok:
        contrast = float(np.percentile(gray, 95) - np.percentile(gray, 5))
        hint = (
            f"the image has little contrast ({contrast:.0f} grey levels between its 5th and 95th percentiles)"
            if contrast < 40
            else "the board may be cut by the image or the mirror "
            "rim, too small, blurred, or too distorted for OpenCV's detectors"
        )
        return CornerResult(
            name,
            None,
            f"no {pattern.cols}x{pattern.rows} inner-corner board found "
            f"(findChessboardCornersSB and findChessboardCorners both failed): {hint}",
            "",
        )
    uv = c.reshape(-1, 2).astype(np.float64)
    return CornerResult(name, BoardView(name, board_points(pattern), uv), "", method)
