"""Floor boundary points (paper Section 3.1.1): the ray grid over the usable annulus and the boundary scan.

:class:`RayGrid` samples the usable annulus along 360 rays (one per degree) with one precomputed ``cv2.remap``;
:func:`scan_boundary` finds, per ray, the first of ``p`` consecutive non-floor samples (eq. 9 failing at that
ray's threshold sigma).
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from probdet.camera import HyperbolicMirror
from probdet.errors import InputError

__all__ = ["RayGrid", "Boundary", "first_runs", "scan_boundary", "window_rays"]


@dataclass(frozen=True, slots=True)
class RayGrid:
    """360 rays around the mirror axis, sampled every ``step_px`` from ``r_min_px`` to the floor's end
    (``floor_r_max_px``: the rim, or a wide mirror's last rays below the horizon).

    Ray k points along the image angle ``angle_rad[k]`` = ``atan2(v - cy, u - cx)``, which equals
    the floor bearing around the mirror axis (FORMATS.md: x and y carry the signs of X and Y).

    Attributes
    ----------
    angle_rad : ndarray, shape (R,)
    radius_px : ndarray, shape (S,)
        Sample radii [px], increasing.
    map_u, map_v : ndarray, shape (R, S), float32
        Pixel coordinates of each sample, for ``cv2.remap``.
    centre_uv : tuple of float
        The mirror centre (cx, cy) [px].
    direction : ndarray, shape (R, 2)
        (cos, sin) of each ray's angle.
    """

    angle_rad: np.ndarray
    radius_px: np.ndarray
    map_u: np.ndarray
    map_v: np.ndarray
    centre_uv: tuple[float, float]
    direction: np.ndarray

    @classmethod
    def build(cls, camera: HyperbolicMirror, *, n_rays: int = 360, step_px: float = 1.0) -> RayGrid:
        """Rays one degree apart (for ``n_rays=360``), first ray at bearing 0 (forward)."""
        angle = np.arange(n_rays) * (2.0 * np.pi / n_rays)
        angle = (angle + np.pi) % (2.0 * np.pi) - np.pi
        radius = np.arange(camera.r_min_px, camera.floor_r_max_px + 1e-9, step_px)  # the floor's part
        mu = (camera.cx + np.cos(angle)[:, None] * radius[None, :]).astype(np.float32)
        mv = (camera.cy + np.sin(angle)[:, None] * radius[None, :]).astype(np.float32)
        return cls(
            angle_rad=angle,
            radius_px=radius,
            map_u=mu,
            map_v=mv,
            centre_uv=(float(camera.cx), float(camera.cy)),
            direction=np.stack([np.cos(angle), np.sin(angle)], axis=1),
        )

    def sample(self, image: np.ndarray) -> np.ndarray:
        """Polar image (R, S, C) of ``image`` along the rays (bilinear, border black)."""
        return cv2.remap(
            image, self.map_u, self.map_v, interpolation=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0
        )

    def sample_packed(self, image: np.ndarray) -> np.ndarray:
        """Polar samples (R, S) of a uint8 (H, W, 3) image, each pixel's channels packed in a uint32.

        Channel k is byte k (:meth:`FloorDistanceTable.index_packed`); bilinear, border black.
        One 4-channel remap is cheaper than splitting the three channels afterwards.
        """
        four = cv2.cvtColor(image, cv2.COLOR_BGR2BGRA)  # appends a constant byte, keeps the order
        polar = cv2.remap(
            four, self.map_u, self.map_v, interpolation=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=0
        )
        return polar.view("<u4")[..., 0]

    def pixel(self, ray: np.ndarray, radius_px: np.ndarray) -> np.ndarray:
        """Pixels (N, 2) (u, v) at ``radius_px`` (N,) along rays ``ray`` (N,) [px] (NaN radius: NaN pixel)."""
        return self.direction[ray] * np.asarray(radius_px, dtype=float)[:, None] + self.centre_uv


def window_rays(radius_px: np.ndarray | float, window_px: np.ndarray | float, n_rays: int) -> np.ndarray:
    """Rays (N,) on each side of its own ray that a tracking window at image radius ``radius_px`` reaches.

    A square window of side ``window_px`` [px] centred at image radius ``r`` [px] (at least 1 px)
    spans the image bearings within ``(window_px / 2) / r`` [rad] of its centre: its pixels fill the
    annular sector of that half-width over the radii ``r -+ window_px / 2`` with the same area, and
    their bearings spread as evenly over it (``atan((window_px / 2) / r)``, the bearing of the
    window's side on its middle row alone, is smaller by ``(window_px / 2r)^3 / 3``). On the grid of
    ``n_rays`` rays equally spaced in bearing (:class:`RayGrid`), the window reaches ray ``k + j``
    when the gap between rays ``k + j - 1`` and ``k + j``, where a silhouette between them may lie,
    starts inside that half-width: ``j`` up to ``ceil(half-width / ray step)``, clipped to
    ``1 .. n_rays - 1``.

    Parameters
    ----------
    radius_px : float or ndarray, shape (N,)
        Image radius of each window's centre from the mirror centre [px].
    window_px : float or ndarray, shape (N,)
        Side of each tracking window [px].
    n_rays : int
        Rays of the grid, one every ``360 / n_rays`` degrees.

    Returns
    -------
    ndarray of intp, shape (N,)
        The reach on each side [rays], in ``1 .. n_rays - 1`` (a radius that is not finite: 1).

    Examples
    --------
    >>> window_rays(np.array([100.0, 30.0]), 15.0, 360).tolist()  # 4.3 and 14.3 degrees
    [5, 15]
    """
    r = np.maximum(np.asarray(radius_px, dtype=float), 1.0)
    with np.errstate(invalid="ignore"):
        half = np.ceil(np.degrees((np.asarray(window_px, dtype=float) / 2.0) / r) * n_rays / 360.0)
    return np.clip(np.where(np.isfinite(half), half, 1.0), 1, n_rays - 1).astype(np.intp)


@dataclass(frozen=True, slots=True)
class Boundary:
    """Floor boundary points found on a set of rays.

    Attributes
    ----------
    rays : ndarray of int, shape (N,)
        Ray index of each point.
    radius_px : ndarray, shape (N,)
        Image radius of the boundary [px]; NaN where the ray meets no obstacle in the annulus.
    found : ndarray of bool, shape (N,)
        True where a boundary was found.
    pixels_uv : ndarray, shape (N, 2)
        Boundary pixel (u, v) [px]; NaN where not found.
    """

    rays: np.ndarray
    radius_px: np.ndarray
    found: np.ndarray
    pixels_uv: np.ndarray


def first_runs(nonfloor: np.ndarray, p: int) -> tuple[np.ndarray, np.ndarray]:
    """The first sample (K,) of the first run of ``p`` True along each row of ``nonfloor`` (K, S) bool
    (0 where there is none), and whether there is one (K,): the rule of :func:`scan_boundary`."""
    K, S = nonfloor.shape
    if S < p or K == 0:
        return np.zeros(K, dtype=np.intp), np.zeros(K, dtype=bool)
    run = nonfloor[:, : S - p + 1].copy()
    for k in range(1, p):  # run[:, s]: samples s .. s+p-1 all True (shifted ANDs)
        run &= nonfloor[:, k : S - p + 1 + k]
    first = np.argmax(run, axis=1)
    return first, run[np.arange(K), first]


def scan_boundary(
    distance: np.ndarray, sigma: np.ndarray, grid: RayGrid, *, p: int, rays: np.ndarray | None = None
) -> Boundary:
    """First run of ``p`` consecutive non-floor samples along each ray (paper Section 3.1.1).

    Parameters
    ----------
    distance : ndarray, shape (R, S)
        Eq. 9 distance of every ray sample (:func:`floor_distance` of :meth:`RayGrid.sample`),
        or its uint8 codes (:meth:`FloorDistanceTable.code_lookup_packed`).
    sigma : ndarray, shape (R,) or scalar
        Threshold of eq. 9 per ray [1], or its codes (:meth:`FloorDistanceTable.threshold_codes`)
        when ``distance`` holds codes.
    grid : RayGrid
    p : int
        Run length [samples]: the boundary is at the first sample of the first run of ``p``.
    rays : ndarray of int, optional
        Scan only these rays (``distance`` and ``sigma`` still indexed by all rays).

    Returns
    -------
    Boundary
    """
    if p < 1:
        raise InputError(f"p={p} must be >= 1")
    if rays is None:
        idx = np.arange(distance.shape[0])
        rows = distance
    else:
        idx = np.asarray(rays, dtype=int)
        rows = distance[idx]
    sig = np.asarray(sigma)
    if sig.dtype.kind not in "fu":
        sig = sig.astype(float)
    sig = np.broadcast_to(sig, (distance.shape[0],))[idx]
    S = rows.shape[1]
    first, found = first_runs(rows >= sig[:, None], p)
    radius = np.where(found, grid.radius_px[np.minimum(first, S - 1)], np.nan)
    pix = grid.pixel(idx, radius)
    return Boundary(rays=idx, radius_px=radius, found=found, pixels_uv=pix)
