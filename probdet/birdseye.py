"""Bird's-eye view of the floor (paper Fig. 3b): a precomputed remap through eq. 10.

Output pixel (column j, row i) shows the floor point, in the robot frame,

    X = mount_x + (j - (W - 1) / 2) scale,   Y = mount_y + (i - (H - 1) / 2) scale

so the output keeps the camera picture's orientation (FORMATS.md: forward +X to the right,
left +Y down) with the mirror axis at the centre, and a straight line on the floor is a
straight line in the output when the camera model is right: the paper's check of a
calibration ("the lines that make cross-stripes on the floor are not distorted").
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from probdet.camera import HyperbolicMirror
from probdet.errors import InputError

__all__ = ["BirdseyeMap", "birdseye_map", "render_birdseye"]

MAX_SIDE_PX = 8192


@dataclass(frozen=True, slots=True)
class BirdseyeMap:
    """Precomputed remap from a camera image to the bird's-eye view.

    Attributes
    ----------
    map_u, map_v : ndarray, shape (H, W), float32
        Camera pixel (u, v) [px] seen by each output pixel; -1 where ``valid`` is False.
    valid : ndarray of bool, shape (H, W)
        True where the floor point lies in the camera's usable annulus.
    scale_m : float
        Floor metres per output pixel [m/px].
    range_m : float
        Half-width of the square floor area shown [m], around the mirror axis.
    """

    map_u: np.ndarray
    map_v: np.ndarray
    valid: np.ndarray
    scale_m: float
    range_m: float

    def __post_init__(self) -> None:
        if not (self.map_u.shape == self.map_v.shape == self.valid.shape and self.map_u.ndim == 2):
            raise ValueError("map_u, map_v and valid must have the same (H, W) shape")
        for a in (self.map_u, self.map_v, self.valid):
            a.setflags(write=False)

    @property
    def shape(self) -> tuple[int, int]:
        """Output (H, W) [px]."""
        return self.map_u.shape  # type: ignore[return-value]

    def floor_points(self) -> np.ndarray:
        """(H, W, 2) robot-frame floor point (X, Y) [m] at each output pixel centre."""
        H, W = self.shape
        j = (np.arange(W) - (W - 1) / 2.0) * self.scale_m
        i = (np.arange(H) - (H - 1) / 2.0) * self.scale_m
        X, Y = np.meshgrid(j, i)
        return np.stack([X, Y], axis=-1)


def birdseye_map(camera: HyperbolicMirror, *, scale_m: float, range_m: float | None = None) -> BirdseyeMap:
    """Build the remap of the floor square ``[-range_m, range_m]^2`` around the mirror axis.

    Parameters
    ----------
    camera : HyperbolicMirror
    scale_m : float
        Floor metres per output pixel [m/px] (the paper's Fig. 3b: about 0.05).
    range_m : float, optional
        Half-width of the shown area [m]; default the outer edge of the floor ring.

    Returns
    -------
    BirdseyeMap
        A square output of side ``2 ceil(range_m / scale_m)`` px.

    Examples
    --------
    >>> cam = HyperbolicMirror(b=0.0234, c=0.0365, f=320.0, Z=-1.0, cx=160.0, cy=120.0,
    ...                        r_min_px=20.0, r_max_px=115.0)
    >>> bm = birdseye_map(cam, scale_m=0.05, range_m=2.0)
    >>> bm.shape, bool(bm.valid[40, 60]), bool(bm.valid[40, 40])  # 1 m forward; the robot itself
    ((80, 80), True, False)
    """
    if not (isinstance(scale_m, int | float) and math.isfinite(scale_m) and scale_m > 0):
        raise InputError(f"scale must be a positive number of metres per pixel, got {scale_m!r}")
    if range_m is None:
        range_m = camera.floor_ring_m()[1]
        if not math.isfinite(range_m) or camera.floor_r_max_px < camera.r_max_px:  # floor to 100 m and more
            raise InputError("the camera's annulus reaches the horizon: give the range to show")
    if not (isinstance(range_m, int | float) and math.isfinite(range_m) and range_m > 0):
        raise InputError(f"range must be a positive number of metres, got {range_m!r}")
    half = int(math.ceil(range_m / scale_m))
    if 2 * half > MAX_SIDE_PX:
        raise InputError(
            f"the output would be {2 * half} px wide (over {MAX_SIDE_PX}): use a larger scale or a smaller range"
        )
    side = 2 * half
    offs = (np.arange(side) - (side - 1) / 2.0) * scale_m
    X, Y = np.meshgrid(offs, offs)
    pts = np.stack([X.ravel() + camera.mount_x, Y.ravel() + camera.mount_y], axis=1)
    uv = camera.project(pts)
    r = np.hypot(uv[:, 0] - camera.cx, uv[:, 1] - camera.cy)
    with np.errstate(invalid="ignore"):
        valid = (r >= camera.r_min_px) & (r <= camera.r_max_px)
    uv[~valid] = -1.0
    return BirdseyeMap(
        map_u=uv[:, 0].reshape(side, side).astype(np.float32),
        map_v=uv[:, 1].reshape(side, side).astype(np.float32),
        valid=valid.reshape(side, side),
        scale_m=float(scale_m),
        range_m=float(range_m),
    )


def render_birdseye(image: np.ndarray, bmap: BirdseyeMap, *, fill: int = 0) -> np.ndarray:
    """Remap a camera image to the bird's-eye view (bilinear).

    Parameters
    ----------
    image : ndarray, shape (h, w) or (h, w, C)
        Camera image, indexed ``image[v, u]``, any dtype OpenCV remaps (uint8, float32, ...).
    bmap : BirdseyeMap
    fill : int
        Value of output pixels outside the usable annulus.

    Returns
    -------
    ndarray, shape (H, W) or (H, W, C)
        Same dtype as ``image``.
    """
    img = np.asarray(image)
    if img.ndim not in (2, 3) or img.size == 0:
        raise InputError(f"image must have shape (h, w) or (h, w, C), got {img.shape}")
    out = cv2.remap(
        img, bmap.map_u, bmap.map_v, interpolation=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT, borderValue=fill
    )
    out[~bmap.valid] = fill
    return out
