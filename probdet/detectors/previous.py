"""The "previous" comparison method of paper Table 2 (reference [26] of the paper, Sec. 4.3.1).

The paper describes it in one sentence: it "modifies omnidirectional images to general images
and detects movements that is different from movements of background". This module rebuilds it
from that sentence alone, with image data only (no odometry):

1. unwarp each frame to a greyscale panorama: column = bearing (counter-clockwise, FORMATS.md),
   row = image radius over the usable annulus, outermost radius on top, so that the panorama is
   upright (the row nearest the image centre is the lowest in the world);
2. dense optical flow (DIS or Farneback) from the current panorama back to the one
   newest frame at least ``interval_s`` older, on a panorama padded across the +-180 deg seam;
3. the background's motion: the median flow of the textured pixels in each cell of a grid of
   column bands x row bands (cells with too few samples filled from their neighbours in bearing),
   interpolated smoothly (circularly in bearing) back to every pixel;
4. pixels whose flow differs from the background's by more than
   ``residual_px + residual_rel * |background|``, where the image has texture, form a mask;
   after a closing, its connected blobs above ``min_blob_px`` become candidates, each with the
   bearing of its centroid column and the floor range of its lowest row;
5. candidates within ``group_deg`` of each other are one detection (score 1), grouped as the
   paper method groups its points (:func:`probdet.detectors.grouping.group_points`).

The choices the paper leaves open are written down in ``docs/paper-method-previous.md``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

import cv2
import numpy as np

from probdet.camera import HyperbolicMirror
from probdet.detectors.base import Detection, Frame
from probdet.detectors.grouping import group_points
from probdet.errors import InputError, check_shape
from probdet.geometry import wrap_angle_rad
from probdet.params import build_params

__all__ = ["PreviousParams", "PanoramaMap", "panorama_map", "PreviousDetector", "make_previous"]

_INT_FIELDS = ("panorama_width", "seam_pad_cols", "farneback_levels",
               "farneback_winsize", "farneback_iterations", "background_bands",
               "background_row_bands", "background_stride", "background_min_px", "texture_block",
               "close_px", "min_blob_px")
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
    interval_s: float = 0.1  # compare with the newest frame at least this much older [s]; 0: previous
    flow_method: Literal["dis", "farneback"] = "dis"  # OpenCV dense optical flow
    dis_preset: Literal["ultrafast", "fast", "medium"] = "medium"  # DIS preset (flow_method dis)
    farneback_levels: int = 3  # pyramid levels (flow_method farneback)
    farneback_winsize: int = 15  # averaging window [px] (flow_method farneback)
    farneback_iterations: int = 3  # iterations per level (flow_method farneback)
    background_bands: int = 18  # column bands of the background grid (18: 20 deg each)
    background_row_bands: int = 4  # row bands of the background grid
    background_stride: int = 2  # fit the background on every n-th row and column [px]
    background_min_px: int = 8  # textured samples a cell needs for its own median [samples]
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
        for name in ("interval_s", "min_texture", "residual_px", "residual_rel", "group_deg"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
                raise InputError(f"must be a finite number, got {v!r}", where=f"field '{name}'")
            object.__setattr__(self, name, float(v))
        for name, choices in _CHOICES.items():
            if getattr(self, name) not in choices:
                raise InputError(f"must be one of {', '.join(choices)}, got {getattr(self, name)!r}",
                                 where=f"field '{name}'")
        _need(self.panorama_width >= 36, "panorama_width", "must be >= 36 columns")
        _need(self.panorama_rows is None or self.panorama_rows >= 8, "panorama_rows",
              "must be >= 8 rows (or null for one per pixel of radius)")
        _need(0 <= self.seam_pad_cols <= self.panorama_width // 2, "seam_pad_cols",
              f"must be in [0, panorama_width / 2 = {self.panorama_width // 2}]")
        _need(0.0 <= self.interval_s <= 10.0, "interval_s", "must be in [0, 10] s")
        _need(self.farneback_levels >= 1, "farneback_levels", "must be >= 1")
        _need(self.farneback_winsize >= 3, "farneback_winsize", "must be >= 3 px")
        _need(self.farneback_iterations >= 1, "farneback_iterations", "must be >= 1")
        _need(3 <= self.background_bands <= self.panorama_width, "background_bands",
              f"must be in [3, panorama_width = {self.panorama_width}]")
        _need(self.background_row_bands >= 1, "background_row_bands", "must be >= 1")
        _need(self.background_stride >= 1, "background_stride", "must be >= 1 px")
        _need(self.background_min_px >= 1, "background_min_px", "must be >= 1 sample")
        _need(self.texture_block >= 3 and self.texture_block % 2 == 1, "texture_block",
              "must be an odd number >= 3 px")
        _need(self.min_texture >= 0.0, "min_texture", "must be >= 0")
        _need(self.residual_px > 0.0, "residual_px", "must be > 0 px")
        _need(self.residual_rel >= 0.0, "residual_rel", "must be >= 0")
        _need(self.close_px >= 0, "close_px", "must be >= 0 px")
        _need(self.min_blob_px >= 1, "min_blob_px", "must be >= 1 px")
        _need(0.0 <= self.group_deg < 180.0, "group_deg", "must be in [0, 180) deg")


def _check_int(name: str, v: Any) -> None:
    if isinstance(v, bool) or not isinstance(v, int):
        raise InputError(f"must be an integer, got {v!r}", where=f"field '{name}'")


def _need(cond: bool, name: str, problem: str) -> None:
    if not cond:
        raise InputError(problem, where=f"field '{name}'")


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
    return PanoramaMap(map_u=map_u, map_v=map_v, bearing_rad=bearing_all[pad:pad + width],
                       radius_px=radius, pad=pad, cx=float(camera.cx), cy=float(camera.cy),
                       r_min_px=float(camera.r_min_px), r_max_px=float(camera.r_max_px))


def _interp_matrix(pos: np.ndarray, n: int, *, circular: bool) -> np.ndarray:
    """(M,) positions in cell units (cell k centred at k) -> (M, n) linear interpolation weights.

    ``circular``: cells wrap around (bearing); otherwise the outer half-cells are extrapolated.
    """
    if circular:
        k0 = np.floor(pos)
        w = pos - k0
        i0 = k0.astype(int) % n
        i1 = (i0 + 1) % n
    elif n == 1:
        i0 = i1 = np.zeros(pos.shape[0], dtype=int)
        w = np.zeros(pos.shape[0])
    else:  # linear between centres, extended linearly beyond the first and last centre
        i0 = np.clip(np.floor(pos).astype(int), 0, n - 2)
        i1 = i0 + 1
        w = pos - i0
    A = np.zeros((pos.shape[0], n))
    rows = np.arange(pos.shape[0])
    np.add.at(A, (rows, i0), 1.0 - w)
    np.add.at(A, (rows, i1), w)
    return A


def _grouped_median(values: np.ndarray, groups: np.ndarray, n_groups: int) -> tuple[np.ndarray, np.ndarray]:
    """Median of (M,) ``values`` per group id in [0, n_groups); returns (medians, counts), NaN if empty."""
    counts = np.bincount(groups, minlength=n_groups)
    med = np.full(n_groups, np.nan)
    if values.size == 0:
        return med, counts
    lo, hi = float(values.min()), float(values.max())
    key = groups + (values.astype(np.float64) - lo) / ((hi - lo) * 1.000001 + 1e-12)  # [g, g + 1)
    v = values[np.argsort(key)]
    start = np.cumsum(counts) - counts
    ok = counts > 0
    a = v[(start + (counts - 1) // 2)[ok]]
    b = v[(start + counts // 2)[ok]]
    med[ok] = 0.5 * (a.astype(np.float64) + b)
    return med, counts


def _fill_cells(grid: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Fill the invalid cells of a (row bands, column bands) grid from valid cells at the same depth first.

    Within a row band, each pass gives every invalid cell with a valid neighbour in bearing (the
    bands wrap around) the mean of those neighbours, until the row band is full; a row band
    without any valid cell then copies the nearest filled row band. A grid without any valid
    cell is all zeros. The loop runs over passes on the small grid (at most half the number of
    column bands), never over pixels.
    """
    if not valid.any():
        return np.zeros(grid.shape)
    g = np.where(valid, grid, 0.0)
    v = valid.astype(float)
    has = valid.any(axis=1)
    while not (v[has] > 0).all():
        num = np.roll(g * v, 1, axis=1) + np.roll(g * v, -1, axis=1)
        den = np.roll(v, 1, axis=1) + np.roll(v, -1, axis=1)
        new = (v == 0) & (den > 0)
        g = np.where(new, num / np.maximum(den, 1e-12), g)
        v = np.where(new, 1.0, v)
    filled = np.flatnonzero(has)
    nearest = filled[np.argmin(np.abs(np.arange(g.shape[0])[:, None] - filled[None, :]), axis=1)]
    return g[nearest]


class PreviousDetector:
    """Image-only moving-obstacle detector: panorama, dense flow, background motion, blobs.

    Implements the :class:`~probdet.detectors.base.Detector` protocol; ``frame.pose`` is ignored.
    After each :meth:`step`, ``last_mask`` holds the (rows, width) boolean motion mask of the
    panorama (None before the first comparison), for overlays.
    """

    def __init__(self, camera: HyperbolicMirror, params: PreviousParams) -> None:
        self.camera = camera
        self.params = params
        self.pmap = panorama_map(camera, params)
        self._maps = cv2.convertMaps(self.pmap.map_u, self.pmap.map_v, cv2.CV_16SC2)
        self._history: list[tuple[float, np.ndarray]] = []  # (t [s], panorama), oldest first
        self._image_shape: tuple[int, ...] | None = None
        self.last_mask: np.ndarray | None = None
        p, pm = params, self.pmap
        if p.flow_method == "dis":
            preset = {"ultrafast": cv2.DISOPTICAL_FLOW_PRESET_ULTRAFAST,
                      "fast": cv2.DISOPTICAL_FLOW_PRESET_FAST,
                      "medium": cv2.DISOPTICAL_FLOW_PRESET_MEDIUM}[p.dis_preset]
            self._dis = cv2.DISOpticalFlow_create(preset)
        # background grid: cell of each fitted sample, interpolation back to every padded pixel
        nb, nr, s = p.background_bands, p.background_row_bands, p.background_stride
        r_idx = np.arange(0, pm.rows, s)
        c_idx = np.arange(0, pm.width, s)
        row_band = np.minimum(r_idx * nr // pm.rows, nr - 1)
        col_band = np.minimum(c_idx * nb // pm.width, nb - 1)
        self._fit_rows, self._fit_cols = r_idx, c_idx + pm.pad
        self._fit_cell = (row_band[:, None] * nb + col_band[None, :]).ravel()
        self._fit_band = np.broadcast_to(col_band[None, :], (r_idx.size, c_idx.size)).ravel()
        cols_all = np.arange(-pm.pad, pm.width + pm.pad)
        self._A_rows = _interp_matrix((np.arange(pm.rows) + 0.5) * nr / pm.rows - 0.5, nr, circular=False)
        self._A_cols = _interp_matrix((cols_all + 0.5) * nb / pm.width - 0.5, nb, circular=True)
        k = max(p.close_px, 1)
        self._kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (k, k))

    # ------------------------------------------------------------------ stages
    def panorama(self, image: np.ndarray) -> np.ndarray:
        """(H, W, 3) BGR or (H, W) grey uint8 image -> (rows, width + 2 pad) grey uint8 panorama."""
        img = np.asarray(image)
        if img.dtype != np.uint8 or img.ndim not in (2, 3) or (img.ndim == 3 and img.shape[2] != 3):
            raise InputError(f"frame image must be (H, W, 3) or (H, W) uint8, got {img.shape} {img.dtype}")
        grey = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY) if img.ndim == 3 else img
        return cv2.remap(grey, self._maps[0], self._maps[1], cv2.INTER_LINEAR,
                         borderMode=cv2.BORDER_CONSTANT, borderValue=0)

    def flow(self, pano: np.ndarray, earlier: np.ndarray) -> np.ndarray:
        """Dense flow (rows, width + 2 pad, 2) [px] from ``pano`` to ``earlier``: (d_col, d_row)."""
        p = self.params
        if p.flow_method == "dis":
            return self._dis.calc(np.ascontiguousarray(pano), np.ascontiguousarray(earlier), None)
        return cv2.calcOpticalFlowFarneback(pano, earlier, None, 0.5, p.farneback_levels,
                                            p.farneback_winsize, p.farneback_iterations, 5, 1.1, 0)

    def texture(self, pano: np.ndarray) -> np.ndarray:
        """Smallest eigenvalue of the windowed structure tensor [(grey level/px)^2], pano's shape."""
        g = pano.astype(np.float32)
        gx = cv2.Sobel(g, cv2.CV_32F, 1, 0, ksize=3, scale=0.125)
        gy = cv2.Sobel(g, cv2.CV_32F, 0, 1, ksize=3, scale=0.125)
        b = (self.params.texture_block,) * 2
        jxx, jyy, jxy = (cv2.boxFilter(a, -1, b) for a in (gx * gx, gy * gy, gx * gy))
        half = 0.5 * (jxx - jyy)
        return 0.5 * (jxx + jyy) - np.sqrt(half * half + jxy * jxy)

    def background(self, flow: np.ndarray, textured: np.ndarray) -> np.ndarray:
        """Background flow (rows, width + 2 pad, 2) [px]: cell medians of textured samples, interpolated.

        A cell with fewer than ``background_min_px`` textured samples is filled from the cells
        beside it in bearing, or from the nearest row band (:func:`_fill_cells`); with no such
        cell at all, the background is zero.
        """
        p = self.params
        nb, nr = p.background_bands, p.background_row_bands
        sub = np.ix_(self._fit_rows, self._fit_cols)
        ok = textured[sub].ravel()
        cells = self._fit_cell[ok]
        out = np.empty(flow.shape, dtype=np.float32)
        for comp in range(2):  # two flow components, not a loop over pixels
            med, n = _grouped_median(flow[..., comp][sub].ravel()[ok], cells, nb * nr)
            grid = _fill_cells(med.reshape(nr, nb), (n >= p.background_min_px).reshape(nr, nb))
            out[..., comp] = self._A_rows @ grid @ self._A_cols.T
        return out

    # ------------------------------------------------------------------ protocol
    def step(self, frame: Frame) -> list[Detection]:
        """Process one frame; return the moving obstacles found against an earlier frame.

        The earlier frame is the newest one at least ``interval_s`` older than ``frame``
        (time stamps must not decrease); until one exists, no detections are returned.
        """
        img = np.asarray(frame.image)
        if self._image_shape is None:
            self._image_shape = img.shape
        elif img.shape != self._image_shape:
            raise InputError(f"frame {frame.index}: image shape {img.shape} differs from the first "
                             f"frame's {self._image_shape}")
        t = float(frame.t)
        if not math.isfinite(t) or (self._history and t < self._history[-1][0]):
            raise InputError(f"frame {frame.index}: time stamp {t} is not finite or goes backwards")
        pano = self.panorama(img)
        old = [k for k, (t_k, _) in enumerate(self._history) if t - t_k >= self.params.interval_s - 1e-6]
        self._history.append((t, pano))  # a handful of panoramas: interval_s times the frame rate
        if not old:
            return []
        earlier = self._history[old[-1]][1]
        del self._history[:old[-1]]  # older ones will never be the newest old-enough frame again
        return self._detect(pano, earlier)

    def _detect(self, pano: np.ndarray, earlier: np.ndarray) -> list[Detection]:
        p, pm = self.params, self.pmap
        flow = self.flow(pano, earlier)
        textured = self.texture(pano) > p.min_texture
        bg = self.background(flow, textured)
        residual = np.hypot(flow[..., 0] - bg[..., 0], flow[..., 1] - bg[..., 1])
        limit = p.residual_px + p.residual_rel * np.hypot(bg[..., 0], bg[..., 1])
        mask = ((residual > limit) & textured).astype(np.uint8)
        if p.close_px > 1:
            mask = cv2.morphologyEx(mask, cv2.MORPH_CLOSE, self._kernel)
        core = mask[:, pm.pad:pm.pad + pm.width]
        self.last_mask = core.astype(bool)
        # label with the seam moved to an empty column, so that no blob is cut at +-180 deg
        empty = np.flatnonzero(~self.last_mask.any(axis=0))
        shift = int(empty[0]) if empty.size else 0
        rolled = np.ascontiguousarray(np.roll(core, -shift, axis=1))
        _, _, stats, centroids = cv2.connectedComponentsWithStats(rolled, connectivity=8)
        keep = np.flatnonzero(stats[1:, cv2.CC_STAT_AREA] >= p.min_blob_px) + 1
        if keep.size == 0:
            return []
        bottom_row = stats[keep, cv2.CC_STAT_TOP] + stats[keep, cv2.CC_STAT_HEIGHT] - 1
        colrow = np.stack([centroids[keep, 0] + shift, bottom_row.astype(float)], axis=1)
        foot = self.camera.floor_point(pm.to_image(colrow))
        pts = foot.points_robot_m[foot.valid]
        return group_points(pts, np.ones(pts.shape[0]), max_gap_rad=math.radians(p.group_deg))


def make_previous(camera: HyperbolicMirror, config: dict[str, Any], *, free_space: Any = None) -> PreviousDetector:
    """Factory of the registry: :class:`PreviousDetector` with ``config`` overriding :class:`PreviousParams`.

    ``free_space`` is accepted for the common factory signature and ignored (no floor model).

    Raises
    ------
    InputError
        On an unknown key (the message lists the valid ones) or an invalid value.

    Examples
    --------
    >>> cam = HyperbolicMirror(b=0.0234, c=0.0365, f=320.0, Z=-1.0, cx=160.0, cy=120.0,
    ...                        r_min_px=20.0, r_max_px=115.0)
    >>> make_previous(cam, {"residual_px": 0.8}, free_space=None).params.residual_px
    0.8
    """
    if not isinstance(config, Mapping):
        raise InputError(f"the parameters of method 'previous' must be a mapping, got {type(config).__name__}")
    return PreviousDetector(camera, build_params(PreviousParams, config))
