"""Unwarping the omnidirectional image to a panorama: column = bearing, row = image radius (outermost on top).

Used by the "previous" method (:mod:`probdet.detectors.previous`, step 1).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from probdet.camera import HyperbolicMirror
from probdet.detectors.previous_params import PreviousParams
from probdet.errors import check_shape
from probdet.geometry import wrap_angle_rad

__all__ = ["PanoramaMap", "panorama_map"]


@dataclass(frozen=True, slots=True)
class PanoramaMap:
    """Sampling grid from the omnidirectional image to the (seam-padded) panorama.

    Column ``j`` (of the unpadded panorama, ``0 <= j < width``) is the bearing about the mirror
    axis ``bearing_rad[j] = -pi + (j + 0.5) 2 pi / width``, counter-clockwise; padded columns
    continue it past +-pi. Row ``i`` is the image radius
    ``radius_px[i] = r_max_px - (i + 0.5) (r_max_px - r_min_px) / rows``: row 0 is the outer rim.

    Attributes
    ----------
    map_u, map_v : ndarray, shape (rows, width + 2 pad), float32
        Image column and row [px] sampled by each padded panorama pixel (for ``cv2.remap``).
    bearing_rad : ndarray, shape (width,)
        Bearing of each unpadded column [rad] (about the mirror axis, FORMATS.md convention).
    radius_px : ndarray, shape (rows,)
        Image radius of each row [px].
    pad : int
        Columns added on each side of the seam.
    """

    map_u: np.ndarray
    map_v: np.ndarray
    bearing_rad: np.ndarray
    radius_px: np.ndarray
    pad: int
    cx: float
    cy: float
    r_min_px: float
    r_max_px: float

    @property
    def width(self) -> int:
        """Columns of the unpadded panorama."""
        return int(self.bearing_rad.shape[0])

    @property
    def rows(self) -> int:
        """Rows of the panorama."""
        return int(self.radius_px.shape[0])

    def to_panorama(self, pixels_uv: np.ndarray) -> np.ndarray:
        """(N, 2) image pixels (u, v) [px] -> (N, 2) panorama (column, row), continuous [px].

        Columns are in [-0.5, width - 0.5) of the unpadded panorama; a pixel outside the annulus
        gets a row outside [-0.5, rows - 0.5).
        """
        uv = np.asarray(pixels_uv, dtype=float)
        check_shape(uv, "(N, 2)", name="pixels_uv")
        x, y = uv[:, 0] - self.cx, uv[:, 1] - self.cy
        col = (wrap_angle_rad(np.arctan2(y, x)) + np.pi) / (2.0 * np.pi) * self.width - 0.5
        row = (self.r_max_px - np.hypot(x, y)) / (self.r_max_px - self.r_min_px) * self.rows - 0.5
        return np.stack([col, row], axis=1)

    def to_image(self, colrow: np.ndarray) -> np.ndarray:
        """(N, 2) panorama (column, row) [px] -> (N, 2) image pixels (u, v) [px]; inverse of the above."""
        cr = np.asarray(colrow, dtype=float)
        check_shape(cr, "(N, 2)", name="colrow")
        bearing = -np.pi + (cr[:, 0] + 0.5) * (2.0 * np.pi / self.width)
        radius = self.r_max_px - (cr[:, 1] + 0.5) * (self.r_max_px - self.r_min_px) / self.rows
        return np.stack([self.cx + radius * np.cos(bearing), self.cy + radius * np.sin(bearing)], axis=1)


def panorama_map(camera: HyperbolicMirror, params: PreviousParams) -> PanoramaMap:
    """Build the unwarping grid of ``camera``'s usable annulus (once per camera).

    Pixel ``(u, v) = (cx + r cos(bearing), cy + r sin(bearing))``: bearing ``atan2(v - cy, u - cx)``
    is FORMATS.md's ``atan2(Y, X)`` about the mirror axis, because eq. 10 keeps the signs of X, Y.

    Examples
    --------
    >>> cam = HyperbolicMirror(b=0.0234, c=0.0365, f=320.0, Z=-1.0, cx=160.0, cy=120.0,
    ...                        r_min_px=20.0, r_max_px=115.0)
    >>> pm = panorama_map(cam, PreviousParams())
    >>> pm.map_u.shape, pm.width, pm.rows
    ((95, 784), 720, 95)
    >>> np.round(pm.to_panorama(np.array([[160.0 + 50.0, 120.0]])), 3)   # bearing 0, radius 50
    array([[359.5,  64.5]])
    """
    rows = params.panorama_rows or max(8, math.ceil(camera.r_max_px - camera.r_min_px))
    width, pad = params.panorama_width, params.seam_pad_cols
    dtheta = 2.0 * np.pi / width
    cols = np.arange(-pad, width + pad)
    bearing_all = -np.pi + (cols + 0.5) * dtheta
    radius = camera.r_max_px - (np.arange(rows) + 0.5) * (camera.r_max_px - camera.r_min_px) / rows
    map_u = (camera.cx + radius[:, None] * np.cos(bearing_all)[None, :]).astype(np.float32)
    map_v = (camera.cy + radius[:, None] * np.sin(bearing_all)[None, :]).astype(np.float32)
    return PanoramaMap(
        map_u=map_u,
        map_v=map_v,
        bearing_rad=bearing_all[pad : pad + width],
        radius_px=radius,
        pad=pad,
        cx=float(camera.cx),
        cy=float(camera.cy),
        r_min_px=float(camera.r_min_px),
        r_max_px=float(camera.r_max_px),
    )
