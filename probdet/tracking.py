"""Pyramidal Lucas-Kanade tracking of boundary points (paper Section 3.2.1, ref. [23]).

OpenCV is wrapped at the edge: ``cv2.calcOpticalFlowPyrLK`` takes and returns (N, 1, 2) float32
and a status column; :func:`track_points` converts to (N, 2) float64 and one boolean ``valid``.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.lib.stride_tricks import sliding_window_view

from probdet import _tracking_compiled
from probdet._jit import twin
from probdet.errors import InputError, check_shape
from probdet.mat2 import det2, eigh2, inv2, outer2

__all__ = [
    "LKParams",
    "Track",
    "track_points",
    "to_gray",
    "window_tensor",
    "window_moments",
    "affine_bias",
    "lk_covariance",
    "aperture",
]

_MAX_INFLATION = 1e6  # largest variance inflation of lk_covariance's weak direction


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
    fb_levels: int = -1  # -1: the backward pass searches like the forward one, from the tracked
    # point (Kalal et al.); k >= 0: it starts at the original point with k pyramid levels, a local
    # check of whether the tracked window leads back there (converged tracks cost a few iterations)

    def __post_init__(self) -> None:
        if not 3 <= self.window_px <= 101 or self.window_px % 2 == 0:
            raise InputError(f"window_px={self.window_px} must be an odd integer in 3 .. 101")
        if not 0 <= self.levels <= 8:
            raise InputError(f"levels={self.levels} must be in 0..8")
        if not 1 <= self.max_iter <= 1000 or self.eps_px <= 0 or self.min_eig < 0:
            raise InputError(
                f"need max_iter in 1 .. 1000, eps_px > 0 and min_eig >= 0, got {self.max_iter}, {self.eps_px}, "
                f"{self.min_eig}"
            )
        if self.fb_levels < -1:
            raise InputError(f"fb_levels={self.fb_levels} must be -1 or a number of levels >= 0")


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


def track_points(
    gray0: np.ndarray, gray1: np.ndarray, pixels_uv: np.ndarray, params: LKParams, guess_uv: np.ndarray | None = None
) -> Track:
    """Track (N, 2) pixels from grey image ``gray0`` to ``gray1`` with pyramidal LK.

    Points with NaN coordinates are skipped (invalid on output). Each call builds both
    pyramids (OpenCV's Python binding takes images here, not prebuilt pyramids).

    ``guess_uv`` (N, 2) [px], optional, is where each point is expected in ``gray1`` (a motion
    model's prediction; NaN rows: no motion): the search starts there, so the pyramid only has to
    bridge the error of the prediction, not the whole motion. The backward pass of the
    forward-backward check then starts at the tracked point minus the guessed displacement
    (unless ``params.fb_levels`` makes it start at the original point).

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
    kw = dict(winSize=win, maxLevel=params.levels, criteria=crit, minEigThreshold=params.min_eig)
    shift = None
    if guess_uv is None:
        p1, st, _ = cv2.calcOpticalFlowPyrLK(gray0, gray1, p0, None, **kw)
    else:
        g = np.asarray(guess_uv, dtype=float)
        check_shape(g, f"({n}, 2)", name="guess_uv")
        shift = np.nan_to_num(g[ok_in] - p[ok_in]).astype(np.float32).reshape(-1, 1, 2)
        p1, st, _ = cv2.calcOpticalFlowPyrLK(gray0, gray1, p0, p0 + shift, flags=cv2.OPTFLOW_USE_INITIAL_FLOW, **kw)
    p1f = p1.reshape(-1, 2).astype(float)
    good = st.ravel().astype(bool) & np.all(np.isfinite(p1f), axis=1)
    if params.fb_max_px > 0:
        if params.fb_levels >= 0:  # a local check: start back at the original point, a shallow pyramid
            kb = dict(kw, maxLevel=min(params.fb_levels, params.levels))
            p0r, st_r, _ = cv2.calcOpticalFlowPyrLK(
                gray1, gray0, p1, p0.copy(), flags=cv2.OPTFLOW_USE_INITIAL_FLOW, **kb
            )
        elif shift is None:
            p0r, st_r, _ = cv2.calcOpticalFlowPyrLK(gray1, gray0, p1, None, **kw)
        else:
            p0r, st_r, _ = cv2.calcOpticalFlowPyrLK(
                gray1, gray0, p1, p1 - shift, flags=cv2.OPTFLOW_USE_INITIAL_FLOW, **kw
            )
        err = np.abs(p0r.reshape(-1, 2).astype(float) - p[ok_in]).max(axis=1)
        good &= st_r.ravel().astype(bool) & (err <= params.fb_max_px)
        fb[ok_in] = err
    h, w = gray1.shape[:2]
    good &= (p1f[:, 0] >= 0) & (p1f[:, 0] <= w - 1) & (p1f[:, 1] >= 0) & (p1f[:, 1] <= h - 1)
    idx = np.flatnonzero(ok_in)
    valid[idx] = good
    out[idx[good]] = p1f[good]
    return Track(out, valid, fb)


def lk_covariance(tensor: np.ndarray, *, pixel_sigma: float, aperture_power: float = 2.0) -> np.ndarray:
    """Pixel covariance of Lucas-Kanade estimates from the window's gradient matrix G.

    Along G's strong eigenvector the error is ``pixel_sigma``; along the weak one it grows as
    ``(lambda_max / lambda_min) ** (aperture_power / 2)``: the aperture problem. A window on a
    straight edge (the base of a wall, the rim of a box) pins the motion across the edge only;
    along it the least-squares solution follows whatever dominates the window, which for a
    contact edge is the obstacle's own, motion-invariant edge. ``aperture_power = 1`` is the
    shape of the Cramer-Rao bound ``G^-1`` normalised to ``pixel_sigma``; 2 (default) also
    discounts the along-edge direction for that model error. The variance inflation is capped
    at ``1e6`` (a direction that uncertain carries no information, and the covariance stays
    well conditioned for the filters' factorisations).

    Parameters
    ----------
    tensor : ndarray, shape (N, 3)
        Per-point gradient matrices from :func:`window_tensor`.
    pixel_sigma : float
        Error along the best-constrained direction [px].
    aperture_power : float
        Exponent of the anisotropy inflation (0: isotropic ``pixel_sigma^2 I``).

    Returns
    -------
    ndarray, shape (N, 2, 2)
        Covariance of (u, v) [px^2].
    """
    lam, vec = eigh2(_tensor_at(tensor))  # ascending
    lam = np.maximum(lam, 1e-9 + 1e-6 * lam[:, 1:2])
    scale = np.minimum((lam[:, 1:2] / lam) ** aperture_power, _MAX_INFLATION)  # (N, 2): >= 1
    w = vec[:, :, 0]  # the weak direction, where the scale is; the strong one keeps scale 1
    out = outer2(w * np.sqrt(np.maximum(scale[:, 0] - 1.0, 0.0))[:, None])
    out[:, 0, 0] += 1.0
    out[:, 1, 1] += 1.0
    return pixel_sigma**2 * out


def window_tensor(gray: np.ndarray, pixels_uv: np.ndarray, window_px: int | np.ndarray) -> np.ndarray:
    """Lucas-Kanade's gradient matrix ``G = sum_window grad(I) grad(I)^T`` at each point.

    Parameters
    ----------
    gray : ndarray, shape (H, W), uint8
    pixels_uv : ndarray, shape (N, 2)
        Window centres (u, v) [px] (rounded and clamped to the image; NaN rows give the
        window at (0, 0)).
    window_px : int or ndarray of int, shape (N,)
        Side of the tracking window [px], shared or per point.

    Returns
    -------
    ndarray, shape (N, 3)
        ``(Gxx, Gxy, Gyy)`` [grey levels^2 / px^2, summed over the window]; x is u (columns),
        y is v (rows). Central differences inside each (window + 2)-pixel patch, the image's
        edges replicated.
    """
    return _window_tensor(gray, pixels_uv, window_px)


def _window_tensor_numpy(gray: np.ndarray, pixels_uv: np.ndarray, window_px: int | np.ndarray) -> np.ndarray:
    """:func:`window_tensor` in numpy: patches gathered by a strided view, one window size at a time."""
    n = pixels_uv.shape[0]
    u, v = _as_pixels_numpy(pixels_uv, gray.shape)
    if np.ndim(window_px):
        sizes = np.asarray(window_px, dtype=np.intp)
        out = np.empty((n, 3))
        for size in np.unique(sizes):
            out[sizes == size] = _window_tensor_numpy(gray, pixels_uv[sizes == size], int(size))
        return out
    side = window_px + 2
    pad = window_px // 2 + 1
    padded = cv2.copyMakeBorder(gray, pad, pad, pad, pad, cv2.BORDER_REPLICATE)
    # the window centred at image pixel (u, v) starts at padded pixel (u, v)
    patch = sliding_window_view(padded, (side, side))[v, u].astype(np.int16)  # (N, W + 2, W + 2)
    area = window_px * window_px
    ix = (patch[:, 1:-1, 2:] - patch[:, 1:-1, :-2]).reshape(n, area).astype(np.float32)  # 2 x dI/du
    iy = (patch[:, 2:, 1:-1] - patch[:, :-2, 1:-1]).reshape(n, area).astype(np.float32)
    return 0.25 * np.stack(
        [np.einsum("ni,ni->n", ix, ix), np.einsum("ni,ni->n", ix, iy), np.einsum("ni,ni->n", iy, iy)], axis=1
    )


def window_moments(gray: np.ndarray, pixels_uv: np.ndarray, window_px: int | np.ndarray) -> np.ndarray:
    """First moments of Lucas-Kanade's gradient matrix over each window, about the window's centre.

    ``M[n, k] = sum_window grad(I) grad(I)^T (x - x_n)_k``: where in the window the gradient energy
    lies, per component. A window whose texture is stronger on one side (the object above a floor
    boundary) has its moments there. The gradients are those of :func:`window_tensor` (central
    differences over the same integer window); the offsets are from the sub-pixel centre.

    Parameters
    ----------
    gray : ndarray, shape (H, W), uint8
    pixels_uv : ndarray, shape (N, 2)
        Window centres (u, v) [px] (NaN rows give the window at (0, 0)).
    window_px : int or ndarray of int, shape (N,)
        Side of the tracking window [px], shared or per point.

    Returns
    -------
    ndarray, shape (N, 2, 3)
        ``M[n, k] = (Gxx, Gxy, Gyy)`` weighted by the offset along u (k = 0) and v (k = 1)
        [grey levels^2 / px, summed over the window].
    """
    return _window_moments(gray, pixels_uv, window_px)


def _window_moments_numpy(gray: np.ndarray, pixels_uv: np.ndarray, window_px: int | np.ndarray) -> np.ndarray:
    """:func:`window_moments` in numpy: patches gathered by a strided view, one window size at a time."""
    n = pixels_uv.shape[0]
    if np.ndim(window_px):
        sizes = np.asarray(window_px, dtype=np.intp)
        out = np.empty((n, 2, 3))
        for size in np.unique(sizes):  # one or two window sizes
            out[sizes == size] = _window_moments_numpy(gray, pixels_uv[sizes == size], int(size))
        return out
    u, v = _as_pixels_numpy(pixels_uv, gray.shape)
    side, pad = window_px + 2, window_px // 2 + 1
    padded = cv2.copyMakeBorder(gray, pad, pad, pad, pad, cv2.BORDER_REPLICATE)
    patch = sliding_window_view(padded, (side, side))[v, u].astype(np.int16)
    area = window_px * window_px
    ix = 0.5 * (patch[:, 1:-1, 2:] - patch[:, 1:-1, :-2]).reshape(n, area).astype(np.float64)
    iy = 0.5 * (patch[:, 2:, 1:-1] - patch[:, :-2, 1:-1]).reshape(n, area).astype(np.float64)
    g = np.stack([ix * ix, ix * iy, iy * iy], axis=1)  # (N, 3, A)
    r = np.arange(window_px) - window_px // 2
    dv, du = np.meshgrid(r, r, indexing="ij")
    centre = np.nan_to_num(pixels_uv)
    off_u = du.ravel()[None, :] + (u - centre[:, 0])[:, None]  # (N, A) [px]
    off_v = dv.ravel()[None, :] + (v - centre[:, 1])[:, None]
    return np.stack([np.einsum("nca,na->nc", g, off_u), np.einsum("nca,na->nc", g, off_v)], axis=1)


def affine_bias(tensor: np.ndarray, moments: np.ndarray, field: np.ndarray, half_px: float | np.ndarray) -> np.ndarray:
    """What translation-only Lucas-Kanade adds to a window centre's displacement in an affine motion field.

    Lucas-Kanade fits one translation to the window. Where the image motion varies across it,
    ``d(x) = d_c + A (x - x_c)`` (a turn rotates the whole image about the mirror axis: ``A = R - I``),
    the least-squares translation is, to first order, ``d_c + G^-1 sum grad grad^T A (x - x_c)``: the
    motion of the window's gradient-weighted centroid, not of its centre. At a floor boundary the
    gradient energy is mostly on one side of the centre (the object's texture and the edge), so the
    tracked point is read as displaced by that side's extra motion, along the motion: a turn is read
    too large where the stronger texture lies outward. Subtracting this term gives the centre's motion.

    Parameters
    ----------
    tensor : ndarray, shape (N, 3)
        Gradient matrices from :func:`window_tensor`.
    moments : ndarray, shape (N, 2, 3)
        Their first moments from :func:`window_moments` (same windows).
    field : ndarray, shape (N, 2, 2)
        ``A = d(displacement)/d(u, v)`` of the expected motion at each centre [1].
    half_px : float or ndarray, shape (N,)
        Half the window's side [px]: the term is bounded by ``|A| sqrt(2) half_px``, the largest
        motion difference inside the window (Frobenius norm; a near-singular ``G`` cannot amplify it further).

    Returns
    -------
    ndarray, shape (N, 2)
        The term [px] (zero where ``G`` is singular or anything is not finite).
    """
    M = np.empty((moments.shape[0], 2, 2, 2))  # M[n, k] as a symmetric 2 x 2
    M[:, :, 0, 0] = moments[:, :, 0]
    M[:, :, 0, 1] = M[:, :, 1, 0] = moments[:, :, 1]
    M[:, :, 1, 1] = moments[:, :, 2]
    rhs = np.einsum("nkij,njk->ni", M, field)  # sum_x gg^T A (x - x_c)
    G = _tensor_at(tensor)
    with np.errstate(invalid="ignore", over="ignore"):
        b = np.einsum("nij,nj->ni", inv2(G), rhs)
    b[~np.all(np.isfinite(b), axis=1) | ~(det2(G) > 0)] = 0.0
    bound = np.sqrt(2.0) * np.asarray(half_px, dtype=float) * np.linalg.norm(np.nan_to_num(field), axis=(1, 2))
    size = np.hypot(b[:, 0], b[:, 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        shrink = np.where(size > bound, bound / size, 1.0)
    return b * np.nan_to_num(shrink)[:, None]


def _as_pixels_numpy(pixels_uv: np.ndarray, shape: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    """Rounded (half to even), clamped integer window centres (u, v), each (N,) intp, of pixels (N, 2)
    in an image of ``shape`` (H, W) (NaN rows give the window at (0, 0))."""
    h, w = shape
    u = np.clip(np.rint(np.nan_to_num(pixels_uv[:, 0])), 0, w - 1).astype(np.intp)
    v = np.clip(np.rint(np.nan_to_num(pixels_uv[:, 1])), 0, h - 1).astype(np.intp)
    return u, v


# the kernel's one dispatch point (probdet._jit): the compiled twin with Numba, else the numpy form
_window_tensor = twin(_tracking_compiled.window_tensor, _window_tensor_numpy)
_window_moments = twin(_tracking_compiled.window_moments, _window_moments_numpy)


def _tensor_at(tensor: np.ndarray) -> np.ndarray:
    """(N, 2, 2) gradient matrices from per-point (N, 3) values ``(Gxx, Gxy, Gyy)``."""
    G = np.empty((tensor.shape[0], 2, 2))
    G[:, 0, 0] = tensor[:, 0]
    G[:, 0, 1] = G[:, 1, 0] = tensor[:, 1]
    G[:, 1, 1] = tensor[:, 2]
    return G


def aperture(tensor: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The weak direction of each tracking window and how edge-like the window is.

    Parameters
    ----------
    tensor : ndarray, shape (N, 3)
        Per-point gradient matrices from :func:`window_tensor`.

    Returns
    -------
    weak_uv : ndarray, shape (N, 2)
        Unit vector (u, v) of G's smaller eigenvalue: the direction along an edge.
    edginess : ndarray, shape (N,)
        ``1 - lambda_min / lambda_max`` in [0, 1]: 0 for isotropic texture (a corner, a blob),
        1 for a straight edge, where the motion along the edge is not seen.
    """
    lam, vec = eigh2(_tensor_at(tensor))
    edginess = 1.0 - lam[:, 0] / np.maximum(lam[:, 1], 1e-12)
    return vec[:, :, 0], np.clip(edginess, 0.0, 1.0)
