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
from typing import Any

import cv2
import numpy as np

from probdet.camera import HyperbolicMirror
from probdet.detectors.background_motion import RIDGE, fill_bands, interp_matrix, robust_band_fit
from probdet.detectors.base import Detection, Frame
from probdet.detectors.grouping import group_points
from probdet.detectors.panorama import PanoramaMap, panorama_map
from probdet.detectors.previous_params import PreviousParams
from probdet.errors import InputError
from probdet.params_from_mapping import build_params

__all__ = ["PreviousParams", "PanoramaMap", "panorama_map", "PreviousDetector", "make_previous"]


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
            preset = {
                "ultrafast": cv2.DISOPTICAL_FLOW_PRESET_ULTRAFAST,
                "fast": cv2.DISOPTICAL_FLOW_PRESET_FAST,
                "medium": cv2.DISOPTICAL_FLOW_PRESET_MEDIUM,
            }[p.dis_preset]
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
        self._A_cols_T = np.ascontiguousarray(interp_matrix((cols_all + 0.5) * nb / pm.width - 0.5, nb).T)
        k = max(p.close_px, 1)
        self._kernel = cv2.getStructuringElement(cv2.MORPH_RECT, (k, k))

    # ------------------------------------------------------------------ stages
    def panorama(self, image: np.ndarray) -> np.ndarray:
        """(H, W, 3) BGR or (H, W) grey uint8 image -> (rows, width + 2 pad) grey uint8 panorama."""
        img = np.asarray(image)
        if img.dtype != np.uint8 or img.ndim not in (2, 3) or (img.ndim == 3 and img.shape[2] != 3):
            raise InputError(f"frame image must be (H, W, 3) or (H, W) uint8, got {img.shape} {img.dtype}")
        grey = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY) if img.ndim == 3 else img
        return cv2.remap(
            grey, self._maps[0], self._maps[1], cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0
        )

    def flow(self, pano: np.ndarray, earlier: np.ndarray) -> np.ndarray:
        """Dense flow (rows, width + 2 pad, 2) [px] from ``pano`` to ``earlier``: (d_col, d_row)."""
        p = self.params
        if p.flow_method == "dis":
            return self._dis.calc(np.ascontiguousarray(pano), np.ascontiguousarray(earlier), None)
        return cv2.calcOpticalFlowFarneback(
            pano, earlier, None, 0.5, p.farneback_levels, p.farneback_winsize, p.farneback_iterations, 5, 1.1, 0
        )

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
        robustly (:func:`~probdet.detectors.background_motion.robust_band_fit`) to the flow of
        the textured pixels, sampled every ``background_stride`` px; a band with fewer than
        ``background_min_px`` samples takes the coefficients of the bands beside it
        (:func:`~probdet.detectors.background_motion.fill_bands`). The band models are interpolated
        linearly in bearing between band centres. Without texture: zero.
        """
        p = self.params
        ok = textured[self._fit_row, self._fit_col]
        row, band = self._fit_row[ok], self._fit_band[ok]
        if row.size == 0:
            return np.zeros(flow.shape, dtype=np.float32)
        samples = flow[row, self._fit_col[ok]].astype(np.float64)  # (M, 2)
        beta, count = robust_band_fit(
            row,
            band,
            samples,
            self._phi_rows,
            p.background_bands,
            iterations=p.background_iterations,
            tukey=p.background_tukey,
            ridge=RIDGE,
        )
        out = np.empty(flow.shape, dtype=np.float32)
        good = count >= p.background_min_px
        for comp in range(2):  # two flow components, not a loop over pixels
            coef = fill_bands(beta[:, :, comp].T, good)  # (K, bands)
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
            raise InputError(
                f"frame {frame.index}: image shape {img.shape} differs from the first frame's {self._image_shape}"
            )
        t = float(frame.t)
        if not math.isfinite(t) or (self._history and t < self._history[-1][0]):
            raise InputError(f"frame {frame.index}: time stamp {t} is not finite or goes backwards")
        pano = self.panorama(img)
        old = [k for k, (t_k, _) in enumerate(self._history) if t - t_k >= self.params.interval_s - 1e-6]
        self._history.append((t, pano))  # a handful of panoramas: interval_s times the frame rate
        if not old:
            return []
        earlier = self._history[old[-1]][1]
        del self._history[: old[-1]]  # older ones will never be the newest old-enough frame again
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
        core = mask[:, pm.pad : pm.pad + pm.width]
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
