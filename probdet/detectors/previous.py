"""The "previous" comparison method of paper Table 2 (reference [26] of the paper, Sec. 4.3.1).

The paper describes it in one sentence: it "modifies omnidirectional images to general images
and detects movements that is different from movements of background". This module rebuilds it
from that sentence alone, with image data only (no odometry):

1. unwarp each frame to a greyscale panorama: column = bearing (counter-clockwise, FORMATS.md),
   row = image radius over the usable annulus, outermost radius on top, so that the panorama is
   upright (the row nearest the image centre is the lowest in the world);
2. dense optical flow (DIS or Farneback) from the current panorama back to the panorama of the
   newest frame at least ``interval_s`` older, both padded across the +-180 deg seam;
3. the background's motion, image only: in each column band (20 deg by default) a robust
   (Tukey-weighted least squares) polynomial in the row fitted to the flow of the textured
   pixels, so that the near floor may move faster than the far floor; interpolated linearly
   (circularly) in bearing between band centres back to every pixel;
4. pixels whose flow differs from the background's by more than
   ``residual_px + residual_rel * |background|``, where the image has texture, form a mask;
   after a closing, its connected blobs above ``min_blob_px`` become candidates, each with the
   bearing of its centroid column and the floor range of its lowest row;
5. candidates within ``group_deg`` of each other are one detection (score 1), grouped as the
   paper method groups its points (:func:`probdet.detectors.grouping.group_points`).

The choices the paper leaves open are written down in ``docs/paper-method.md`` (section "Previous method").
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

_INT_FIELDS = ("panorama_width", "seam_pad_cols", "farneback_levels", "farneback_winsize",
               "farneback_iterations", "background_bands", "background_degree", "background_iterations",
               "background_stride", "background_min_px", "texture_block", "close_px", "min_blob_px")
_FLOAT_FIELDS = ("inner_margin_px", "interval_s", "background_tukey", "min_texture", "residual_px",
                 "residual_rel", "group_deg")
_RIDGE = 0.01  # weight (in samples x t^2) pulling a band's slope and curvature in the row to zero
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
                raise InputError(f"must be one of {', '.join(choices)}, got {getattr(self, name)!r}",
                                 where=f"field '{name}'")
        _need(self.panorama_width >= 36, "panorama_width", "must be >= 36 columns")
        _need(self.panorama_rows is None or self.panorama_rows >= 8, "panorama_rows",
              "must be >= 8 rows (or null for one per pixel of radius)")
        _need(0 <= self.seam_pad_cols <= self.panorama_width // 2, "seam_pad_cols",
              f"must be in [0, panorama_width / 2 = {self.panorama_width // 2}]")
        _need(self.inner_margin_px >= 0.0, "inner_margin_px", "must be >= 0 px")
        _need(0.0 <= self.interval_s <= 10.0, "interval_s", "must be in [0, 10] s")
        _need(self.farneback_levels >= 1, "farneback_levels", "must be >= 1")
        _need(self.farneback_winsize >= 3, "farneback_winsize", "must be >= 3 px")
        _need(self.farneback_iterations >= 1, "farneback_iterations", "must be >= 1")
        _need(3 <= self.background_bands <= self.panorama_width, "background_bands",
              f"must be in [3, panorama_width = {self.panorama_width}]")
        _need(0 <= self.background_degree <= 4, "background_degree", "must be in [0, 4]")
        _need(self.background_iterations >= 1, "background_iterations", "must be >= 1")
        _need(self.background_tukey > 0.0, "background_tukey", "must be > 0")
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


def _interp_matrix(pos: np.ndarray, n: int) -> np.ndarray:
    """(M,) positions in band units (band k centred at k, n bands around the circle) -> (M, n) weights."""
    k0 = np.floor(pos)
    w = pos - k0
    i0 = k0.astype(int) % n
    i1 = (i0 + 1) % n
    A = np.zeros((pos.shape[0], n))
    rows = np.arange(pos.shape[0])
    np.add.at(A, (rows, i0), 1.0 - w)
    np.add.at(A, (rows, i1), w)
    return A


def _fill_bands(coef: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Fill the invalid columns of a (K, bands) array from the valid bands beside them in bearing.

    Each pass gives every invalid band with a valid neighbour (bands wrap around) the mean of
    its valid neighbours, until all are filled; without any valid band the result is zero. The
    loop runs over passes (at most half the number of bands), never over pixels.
    """
    if not valid.any():
        return np.zeros(coef.shape)
    g = np.where(valid[None, :], coef, 0.0)
    v = valid.astype(float)
    while not (v > 0).all():
        num = np.roll(g * v, 1, axis=1) + np.roll(g * v, -1, axis=1)
        den = np.roll(v, 1) + np.roll(v, -1)
        new = (v == 0) & (den > 0)
        g = np.where(new[None, :], num / np.maximum(den, 1e-12), g)
        v = np.where(new, 1.0, v)
    return g


def _robust_band_fit(row: np.ndarray, band: np.ndarray, flow: np.ndarray, phi_rows: np.ndarray,
                     n_bands: int, *, iterations: int, tukey: float,
                     ridge: float) -> tuple[np.ndarray, np.ndarray]:
    """Per-band robust least squares ``flow ~ phi_rows[row] @ beta[band]`` by iteratively reweighted LS.

    Parameters
    ----------
    row : ndarray of int, shape (M,)
        Panorama row of each sample.
    band : ndarray of int, shape (M,)
        Column band of each sample, in [0, n_bands), sorted (non-decreasing).
    flow : ndarray, shape (M, 2)
        Flow of each sample [px].
    phi_rows : ndarray, shape (rows, K)
        Basis functions of each panorama row (powers of the normalised row).
    iterations, tukey, ridge
        IRLS passes, started from weights against the median flow of each band's near,
        middle and far third of the rows; Tukey biweight
        cut-off in robust sigmas (1.4826 x the median residual norm over all samples, at least
        0.05 px); ridge weight pulling the non-constant coefficients to zero (keeps a band whose
        samples lie on few rows solvable).

    Returns
    -------
    beta : ndarray, shape (n_bands, K, 2)
        Coefficients per band and flow component (zero for a band without samples).
    count : ndarray of int, shape (n_bands,)
        Samples per band.
    """
    k = phi_rows.shape[1]
    count = np.bincount(band, minlength=n_bands)
    starts = np.minimum(np.cumsum(count) - count, max(band.size - 1, 0))
    iu, ju = np.triu_indices(k)
    phi_t = np.ascontiguousarray(phi_rows[row].T)  # (K, M)
    flat = band * phi_rows.shape[0] + row  # index of each sample in a (bands x rows) table
    # the normal equations' products per sample, once: K (K + 1) / 2 for A, 2 K for the right side
    prod = np.concatenate([phi_t[iu] * phi_t[ju], phi_t * flow[:, 0], phi_t * flow[:, 1]])  # (S, M)
    reg = np.diag(np.r_[0.0, np.full(k - 1, ridge)]) + 1e-9 * np.eye(k)
    # robust start: weights from the residuals to the median flow of each band's third of the
    # rows (near, middle, far floor), so that neither a moving object nor the depth trend wins
    cell = band * 3 + np.minimum(3 * row // phi_rows.shape[0], 2)
    cell_count = np.bincount(cell, minlength=3 * n_bands)
    order = np.argsort(cell, kind="stable")
    med = np.zeros((3 * n_bands, 2))
    for c in range(2):  # two flow components
        med[:, c] = _band_median(flow[order, c], cell[order], cell_count)
    w = _tukey_weights(flow - med[cell], tukey)
    beta = np.zeros((n_bands, k, 2))
    for _ in range(iterations):  # IRLS passes, each vectorised over all samples and bands
        sums = np.add.reduceat(prod * w, starts, axis=1) * (count > 0)  # (S, bands); samples sorted
        A = np.zeros((n_bands, k, k))
        A[:, iu, ju] = sums[:iu.size].T
        A[:, ju, iu] = A[:, iu, ju]
        y = np.stack([sums[iu.size:iu.size + k].T, sums[iu.size + k:].T], axis=2)  # (bands, K, 2)
        beta = np.linalg.solve(A + reg[None], y)
        model = np.einsum("rk,bkc->brc", phi_rows, beta).reshape(-1, 2)  # each band's curve per row
        w = _tukey_weights(flow - np.take(model, flat, axis=0), tukey)
    return beta, count


def _tukey_weights(e: np.ndarray, tukey: float) -> np.ndarray:
    """Tukey biweights of (M, 2) residuals [px]; scale 1.4826 x their median norm, at least 0.05 px."""
    norm = np.hypot(e[:, 0], e[:, 1])
    u = norm / (tukey * max(1.4826 * float(np.median(norm)), 0.05))
    return np.where(u < 1.0, (1.0 - u * u) ** 2, 0.0)


def _band_median(values: np.ndarray, band: np.ndarray, count: np.ndarray) -> np.ndarray:
    """Median of (M,) ``values`` per group, for samples sorted by group; 0 for an empty group."""
    lo, hi = float(values.min()), float(values.max())
    key = band + (values - lo) / ((hi - lo) * 1.000001 + 1e-12)  # in [band, band + 1): one sort
    v = values[np.argsort(key)]
    start = np.cumsum(count) - count
    ok = count > 0
    med = np.zeros(count.size)
    med[ok] = 0.5 * (v[(start + (count - 1) // 2)[ok]] + v[(start + count // 2)[ok]])
    return med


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
        # background model: the fitted samples (sorted by band), the row basis, and the
        # interpolation in bearing from band centres back to every padded column
        nb, s = p.background_bands, p.background_stride
        # rows next to the robot's own body (inside r_min_px) see its edge, which moves with the camera
        self._tested_rows = pm.radius_px >= camera.r_min_px + p.inner_margin_px
        rr, cc = np.meshgrid(np.flatnonzero(self._tested_rows)[::s], np.arange(0, pm.width, s), indexing="ij")
        band = np.minimum(cc.ravel() * nb // pm.width, nb - 1)
        order = np.argsort(band, kind="stable")  # samples sorted by band, for reduceat
        self._fit_row, self._fit_col, self._fit_band = rr.ravel()[order], cc.ravel()[order] + pm.pad, band[order]
        t_all = 2.0 * np.arange(pm.rows) / max(pm.rows - 1, 1) - 1.0  # row normalised to [-1, 1]
        self._phi_rows = t_all[:, None] ** np.arange(p.background_degree + 1)[None, :]  # (rows, K)
        cols_all = np.arange(-pm.pad, pm.width + pm.pad)
        self._A_cols_T = np.ascontiguousarray(_interp_matrix((cols_all + 0.5) * nb / pm.width - 0.5, nb).T)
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
        """Background flow (rows, width + 2 pad, 2) [px] from the textured pixels' flow.

        Per column band, a polynomial of degree ``background_degree`` in the row is fitted
        robustly (:func:`_robust_band_fit`) to the flow of the textured pixels, sampled every
        ``background_stride`` px; a band with fewer than ``background_min_px`` samples takes
        the coefficients of the bands beside it (:func:`_fill_bands`). The band models are
        interpolated linearly in bearing between band centres. Without texture: zero.
        """
        p = self.params
        ok = textured[self._fit_row, self._fit_col]
        row, band = self._fit_row[ok], self._fit_band[ok]
        if row.size == 0:
            return np.zeros(flow.shape, dtype=np.float32)
        samples = flow[row, self._fit_col[ok]].astype(np.float64)  # (M, 2)
        beta, count = _robust_band_fit(row, band, samples, self._phi_rows, p.background_bands,
                                       iterations=p.background_iterations, tukey=p.background_tukey,
                                       ridge=_RIDGE)
        out = np.empty(flow.shape, dtype=np.float32)
        good = count >= p.background_min_px
        for comp in range(2):  # two flow components, not a loop over pixels
            coef = _fill_bands(beta[:, :, comp].T, good)  # (K, bands)
            out[..., comp] = self._phi_rows @ (coef @ self._A_cols_T)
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
        mask = ((residual > limit) & textured & self._tested_rows[:, None]).astype(np.uint8)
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
