"""The floor's own reading of the odometry's translation: the step's scale from the texture painted on the floor.

A static edge above the floor moves in the image like a floor point with the robot's translation scaled up by
``H / (H - h)`` (mirror focus at ``H``, edge at ``h``), so the tracked boundary points read the translation
long (docs/probabilistic.md, "Where the translation factor's bias comes from"). The floor samples before each
ray's boundary lie at height 0 by construction: their grey levels between two frames, predicted as the
floor-motion test predicts them (:mod:`probdet.floor.parallax`), measure the wheels' scale wherever the floor
has texture. :func:`floor_translation_error` is that fit for one pair of frames, :func:`span_translation_error`
over the shortest span of kept frames long enough to read.
"""

from __future__ import annotations

from collections.abc import Sequence

import cv2
import numpy as np

from probdet.camera import HyperbolicMirror
from probdet.floor.boundary import RayGrid
from probdet.floor.parallax import FloorMotion, bilinear, floor_residuals, image_noise_variance
from probdet.odometry import relative_motion

__all__ = ["floor_translation_error", "span_translation_error"]


def floor_translation_error(
    fm: FloorMotion,
    camera: HyperbolicMirror,
    grid: RayGrid,
    prev_gray: np.ndarray,
    gray: np.ndarray,
    motion: np.ndarray,
    floor_until: np.ndarray,
    *,
    threshold: float,
    align_px: float = 0.3,
    align_frac: float = 0.05,
    gain: float = 1.0,
    ray_step: int = 1,
    sample_step: int = 1,
    huber: float = 2.0,
    rel_step: float = 0.05,
    n_sectors: int = 12,
    iterations: int = 3,
    blur_px: float = 0.0,
) -> tuple[float, float] | None:
    """The step's translation error read from the floor's own texture: ``delta`` with the true translation
    ``(1 + delta)`` times ``motion``'s, and its variance [1, 1^2]; None where the floor says nothing.

    The floor samples before ``floor_until`` (R,) (every ``sample_step``-th of every ``ray_step``-th ray)
    lie on the floor by construction, at height 0, so unlike tracked edges (which read a translation
    ``H / (H - h)`` times too long) they measure the wheels' scale. Each sample's grey residual
    ``e(s) = g_t(u) - k g_{t-1}(u'(s))`` (:func:`probdet.floor.floor_motion_nonfloor`'s, with the previous pixel ``u'``
    predicted with the translation scaled by ``s``) is fitted by Gauss-Newton in ``s``: at each iterate
    ``e`` is linearised by a finite difference over ``rel_step`` of the translation, over the samples that
    pass the floor-motion test there (``threshold``, its chi-square gate: what moved is no floor to
    calibrate on; re-gating at each iterate keeps the gate from biasing ``s`` toward 1) and whose slope is
    the texture's, not the noise's (beyond five of its own sigma; the slope is the mean of the two
    images', whose noise biases cancel), with Huber weights (``huber``
    [sigma]). A plain floor has no slope and gives None; a textured one (tiles, planks, carpet) a reading
    per frame. The variance is the jackknife's over ``n_sectors`` sectors of rays: neighbouring samples
    share the texture's interpolation error and the light, so their own variances would claim too much.
    ``blur_px`` [px] smooths both images by a Gaussian first (0, the default: none). On a synthetic tiled
    floor rendered with area-integrated pixels, a 3.2 cm step reads within 0.2 % without noise and within
    about 0.8 % with 1.5 grey levels of it; a 1 px blur costs 1 % more there, since it spreads the
    annulus's rims, which stay where they are in the image, into the floor samples beside them.

    Parameters are :func:`probdet.floor.floor_motion_nonfloor`'s (``motion`` (3,) [m, m, rad] the odometry's step).
    """
    motion = np.asarray(motion, dtype=float)
    if not np.hypot(motion[0], motion[1]) > 0.0:
        return None
    if blur_px > 0:
        gray = cv2.GaussianBlur(gray, (0, 0), blur_px)
        prev_gray = cv2.GaussianBlur(prev_gray, (0, 0), blur_px)
    R, S = grid.map_u.shape
    rays = np.arange(0, R, max(int(ray_step), 1))

    def residuals(scale: float) -> tuple[np.ndarray, ...]:
        m = motion.copy()
        m[:2] *= scale
        return floor_residuals(fm, camera, grid, prev_gray, gray, m, floor_until, rays, sample_step=sample_step,
                               gain=gain, align_px=align_px, align_frac=align_frac)  # fmt: skip

    scale, var_rel = 1.0, np.inf
    for _ in range(max(int(iterations), 1)):
        (r0, c0, uv0, e0, spread0), (r1, c1, uv1, e1, _) = residuals(scale), residuals(scale * (1.0 + rel_step))
        if e0.size == 0:
            return None
        _, i0, i1 = np.intersect1d(r0 * S + c0, r1 * S + c1, assume_unique=True, return_indices=True)
        noise2 = image_noise_variance(e0, spread0)
        var = 2.0 * noise2 + spread0[i0]
        # the slope, symmetric (as in efficient second-order minimisation): half from the previous image
        # along the prediction's shift d, half from the current one along the same shift at the sample.
        # Either half alone shares its image's noise with the residual and biases the fit (by -1.6 % on a
        # synthetic floor with the previous image's); the two biases are opposite and cancel
        d = uv1[i1] - uv0[i0]
        here = np.stack([grid.map_u[r0[i0], c0[i0]], grid.map_v[r0[i0], c0[i0]]], axis=1).astype(float)
        e, a = e0[i0], 0.5 * ((e1[i1] - e0[i0]) - (bilinear(gray, here + d) - bilinear(gray, here))) / rel_step
        # the slope's own noise: the bilinear gradient differences pixels of variance noise2, over the
        # prediction's shift per unit of the scale; a slope within 5 of it is the noise's (the fit has
        # thousands of samples: at 3 a plain floor's noise would pass tens of them)
        shift = np.hypot(*d.T) / rel_step
        keep = (e * e < threshold * var) & (a * a > 25.0 * 2.0 * noise2 * shift * shift)
        e, a, var = e[keep], a[keep], var[keep]
        sector = (r0[i0][keep] * n_sectors) // R
        if e.size < 10 or np.unique(sector).size < n_sectors // 2:
            return None
        step = 0.0
        for _ in range(3):  # Huber reweighting on each sample's normalised residual
            r = (e + a * step) / np.sqrt(var)
            w = np.where(np.abs(r) > huber, huber / np.maximum(np.abs(r), 1e-12), 1.0) / var
            step = -float(np.sum(w * a * e) / np.sum(w * a * a))
        num = np.bincount(sector, weights=w * a * e, minlength=n_sectors)
        den = np.bincount(sector, weights=w * a * a, minlength=n_sectors)
        has = den > 0
        loo = -(num.sum() - num[has]) / np.maximum(den.sum() - den[has], 1e-300)  # each sector left out
        k = int(has.sum())
        var_rel = float((k - 1) / k * np.sum((loo - loo.mean()) ** 2))
        scale *= 1.0 + step
    return scale - 1.0, var_rel * scale * scale


def span_translation_error(
    fm: FloorMotion,
    camera: HyperbolicMirror,
    grid: RayGrid,
    frames: Sequence[tuple[np.ndarray, np.ndarray, float]],
    boundary_uv: np.ndarray,
    found: np.ndarray,
    *,
    baseline_m: float,
    threshold: float,
    align_px: float = 0.3,
    align_frac: float = 0.05,
    margin: int = 4,
    sample_step: int = 2,
) -> tuple[float, float] | None:
    """The odometry's translation error up to the last of ``frames``, read from the floor's own texture.

    ``frames`` are the kept frames, oldest first, each ``(pose (3,) [m, m, rad], grey image (H, W) uint8,
    step gain from the one before [1] (NaN: unknown))``; ``boundary_uv`` (R, 2) [px] and ``found`` (R,) are
    the last frame's boundaries. Over the shortest span ending at the last frame whose odometry translation
    is at least ``baseline_m`` [m] (shorter spans move the floor by a fraction of a pixel and read short),
    the floor samples before each ray's boundary, ``margin`` samples clear of it (a sample beside the
    boundary interpolates the object's edge, which stands above the floor), are fitted by
    :func:`floor_translation_error`. Returns ``(delta, var)``: the true translation is ``1 + delta`` times
    the odometry's, ``var`` [1^2] its variance times the span's number of steps (consecutive readings share
    all but one); None when no span is long enough or the floor has no texture to read.
    """
    if len(frames) < 2:
        return None
    pose, gray, _ = frames[-1]
    for k in range(2, len(frames) + 1):
        motion = relative_motion(frames[-k][0], pose)
        if np.hypot(motion[0], motion[1]) >= baseline_m:
            break
    else:
        return None
    gain = float(np.prod([g if np.isfinite(g) and g > 0 else 1.0 for _, _, g in frames[-k + 1 :]]))
    radius = np.hypot(boundary_uv[:, 0] - camera.cx, boundary_uv[:, 1] - camera.cy)
    S = grid.radius_px.size
    until = np.where(found, np.searchsorted(grid.radius_px, np.nan_to_num(radius, nan=np.inf)) - margin, S)
    read = floor_translation_error(
        fm, camera, grid, frames[-k][1], gray, motion, np.maximum(until, 0), threshold=threshold,
        align_px=align_px, align_frac=align_frac, gain=gain, sample_step=sample_step,
    )  # fmt: skip
    return None if read is None else (read[0], read[1] * (k - 1))
