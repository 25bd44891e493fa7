"""Procedural textures of the simulated room: the floor (fixed in world coordinates) and the walls.

The floor is what the detectors learn and track, so its texture is built the way real tiles and
carpets look through a small omnidirectional camera: one or two similar base colours, a per-tile
brightness jitter, thin grout lines, low-frequency blotches and a fine speckle. The speckle lets
pyramidal Lucas-Kanade lock onto floor points near the robot; the blotches and grout keep points
trackable farther out, where a pixel covers several centimetres of floor. A coarse (blurred) copy
of the texture stands in for a mip level where the floor is seen at low resolution.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import cv2
import numpy as np

from probdet.errors import InputError

__all__ = ["FloorSpec", "FloorTexture", "make_floor_texture", "WallTexture", "make_wall_texture", "grey_texture"]

FloorPattern = Literal["tiles", "carpet", "checker", "planks"]


def _colour(value: tuple[float, float, float], name: str) -> None:
    if len(value) != 3 or not all(0.0 <= float(v) <= 255.0 for v in value):
        raise InputError(f"must be three BGR values in [0, 255], got {value!r}", where=f"field '{name}'")


@dataclass(frozen=True, slots=True)
class FloorSpec:
    """How the floor looks.

    ``tiles``: square tiles of ``tile_m`` with grout lines, each tile one of ``colours_bgr`` (one or
    two similar colours) with a brightness jitter. ``carpet``: no grout, the colours mixed by
    low-frequency noise. ``checker``: tiles alternating between two distinct colours (the
    two-colour floor the paper's Ward clustering must learn as two representative colours).
    ``planks``: boards ``tile_m`` wide running along world x, 4-8 widths long with staggered ends,
    each with its own brightness and a wood grain streaked along the board, and dark seams.
    """

    pattern: FloorPattern = "tiles"
    colours_bgr: tuple[tuple[float, float, float], ...] = ((150.0, 160.0, 170.0),)  # base colours
    tile_m: float = 0.45  # tile edge [m]
    grout_bgr: tuple[float, float, float] = (120.0, 128.0, 135.0)  # grout colour
    grout_m: float = 0.012  # grout line width [m]
    tile_jitter: float = 0.05  # per-tile brightness jitter, relative 1-sigma [1]
    blotch: float = 0.06  # low-frequency brightness variation, relative amplitude [1]
    speckle: float = 6.0  # fine texture noise, 1-sigma [grey levels]
    resolution_m: float = 0.01  # texture cell size [m]

    def __post_init__(self) -> None:
        if self.pattern not in ("tiles", "carpet", "checker", "planks"):
            raise InputError(
                f"unknown floor pattern {self.pattern!r}; expected tiles, carpet, checker or planks",
                where="field 'pattern'",
            )
        if not 1 <= len(self.colours_bgr) <= 2:
            raise InputError("needs one or two colours", where="field 'colours_bgr'")
        if self.pattern == "checker" and len(self.colours_bgr) != 2:
            raise InputError("a checker floor needs two colours", where="field 'colours_bgr'")
        for c in self.colours_bgr:
            _colour(c, "colours_bgr")
        _colour(self.grout_bgr, "grout_bgr")
        for name in ("tile_m", "resolution_m"):
            if not getattr(self, name) > 0.0:
                raise InputError(f"must be > 0, got {getattr(self, name)}", where=f"field '{name}'")
        for name in ("grout_m", "tile_jitter", "blotch", "speckle"):
            if not getattr(self, name) >= 0.0:
                raise InputError(f"must be >= 0, got {getattr(self, name)}", where=f"field '{name}'")


@dataclass(frozen=True, slots=True, eq=False)
class FloorTexture:
    """A floor texture in world coordinates.

    Attributes
    ----------
    fine : ndarray, shape (H, W, 3), uint8
        BGR texture; cell (row j, column i) covers world
        ``[x0 + i res, x0 + (i + 1) res] x [y0 + j res, y0 + (j + 1) res]``.
    coarse : ndarray, shape (H, W, 3), uint8
        The same blurred, sampled where the floor is seen at low resolution.
    origin_m : tuple of float
        World (x0, y0) of the texture's corner [m].
    resolution_m : float
        Cell size [m].
    """

    fine: np.ndarray
    coarse: np.ndarray
    origin_m: tuple[float, float]
    resolution_m: float


def _value_noise(shape: tuple[int, int], cell_px: float, rng: np.random.Generator) -> np.ndarray:
    """Smooth noise of unit standard deviation with features of about ``cell_px`` pixels."""
    gh = max(2, int(np.ceil(shape[0] / cell_px)) + 2)
    gw = max(2, int(np.ceil(shape[1] / cell_px)) + 2)
    grid = rng.standard_normal((gh, gw)).astype(np.float32)
    big = cv2.resize(grid, (int(gw * cell_px), int(gh * cell_px)), interpolation=cv2.INTER_CUBIC)
    out = big[: shape[0], : shape[1]]
    return (out - out.mean()) / max(float(out.std()), 1e-6)


def make_floor_texture(
    spec: FloorSpec, bounds_m: tuple[float, float, float, float], rng: np.random.Generator
) -> FloorTexture:
    """Build the floor texture over the world rectangle ``bounds_m = (x0, x1, y0, y1)`` [m].

    Examples
    --------
    >>> tex = make_floor_texture(FloorSpec(), (0.0, 1.0, 0.0, 0.5), np.random.default_rng(1))
    >>> tex.fine.shape, tex.fine.dtype.name
    ((50, 100, 3), 'uint8')
    """
    x0, x1, y0, y1 = bounds_m
    res = spec.resolution_m
    w = int(np.ceil((x1 - x0) / res))
    h = int(np.ceil((y1 - y0) / res))
    xs = x0 + (np.arange(w) + 0.5) * res
    ys = y0 + (np.arange(h) + 0.5) * res
    ti = np.floor(xs / spec.tile_m).astype(np.int64)
    tj = np.floor(ys / spec.tile_m).astype(np.int64)
    ti_rel = ti - ti.min()
    tj_rel = tj - tj.min()
    n_ti, n_tj = int(ti_rel.max()) + 1, int(tj_rel.max()) + 1
    cols = np.asarray(spec.colours_bgr, dtype=np.float32)
    if spec.pattern == "planks":
        return _finish(spec, _planks(spec, xs, ys, cols, rng), xs, ys, rng, (x0, y0))

    if spec.pattern == "checker":
        which = (ti[None, :] + tj[:, None]) % 2
    elif len(cols) == 2 and spec.pattern == "tiles":
        which = rng.integers(0, 2, size=(n_tj, n_ti))[tj_rel[:, None], ti_rel[None, :]]
    elif len(cols) == 2:  # carpet of two similar colours mixed by smooth noise
        which = None
    else:
        which = np.zeros((h, w), dtype=np.int64)

    if which is None:
        mix = np.clip(0.5 + 0.35 * _value_noise((h, w), 0.25 / res, rng), 0.0, 1.0)[..., None]
        base = cols[0] * (1.0 - mix) + cols[1] * mix
    else:
        base = cols[which]
    img = base.astype(np.float32)

    if spec.pattern != "carpet":
        jitter = 1.0 + spec.tile_jitter * rng.standard_normal((n_tj, n_ti)).astype(np.float32)
        img *= jitter[tj_rel[:, None], ti_rel[None, :]][..., None]
    blotch = 0.6 * _value_noise((h, w), 0.6 / res, rng) + 0.4 * _value_noise((h, w), 0.15 / res, rng)
    img *= (1.0 + spec.blotch * blotch)[..., None]
    if spec.pattern != "carpet" and spec.grout_m > 0:
        fx = xs / spec.tile_m - ti
        fy = ys / spec.tile_m - tj
        g = spec.grout_m / spec.tile_m / 2.0
        gx = (fx < g) | (fx > 1.0 - g)
        gy = (fy < g) | (fy > 1.0 - g)
        grout = gy[:, None] | gx[None, :]
        img[grout] = np.asarray(spec.grout_bgr, dtype=np.float32)
    return _finish(spec, img, xs, ys, rng, (x0, y0))


def _finish(
    spec: FloorSpec, img: np.ndarray, xs: np.ndarray, ys: np.ndarray, rng: np.random.Generator, origin: tuple
) -> FloorTexture:
    """Add the fine speckle to the (h, w, 3) float texture and make its fine and coarse levels."""
    h, w = len(ys), len(xs)
    # fine speckle: mostly luminance with a little chroma, a 2-3 cm grain plus cell noise
    grain = 0.6 * _value_noise((h, w), 2.5, rng) + 0.4 * rng.standard_normal((h, w)).astype(np.float32)
    img += (spec.speckle * grain)[..., None]
    img += (0.3 * spec.speckle) * rng.standard_normal((h, w, 3)).astype(np.float32)
    fine = np.clip(img + 0.5, 0, 255).astype(np.uint8)
    coarse = cv2.GaussianBlur(fine, (0, 0), sigmaX=2.5, borderType=cv2.BORDER_REFLECT)
    return FloorTexture(
        fine=fine, coarse=coarse, origin_m=(float(origin[0]), float(origin[1])), resolution_m=spec.resolution_m
    )


def _planks(spec: FloorSpec, xs: np.ndarray, ys: np.ndarray, cols: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Boards of width ``tile_m`` along x (float (h, w, 3)): per-board brightness, streaked grain, seams."""
    h, w = len(ys), len(xs)
    width = spec.tile_m
    row = np.floor(ys / width).astype(np.int64)
    row_rel = row - row.min()
    n_rows = int(row_rel.max()) + 1
    length = width * rng.uniform(4.0, 8.0, size=n_rows)  # each row's board length [m]
    offset = rng.uniform(0.0, 1.0, size=n_rows) * length  # staggered board ends
    along = (xs[None, :] + offset[row_rel][:, None]) / length[row_rel][:, None]  # (h, w) in board lengths
    board = np.floor(along).astype(np.int64)
    board_rel = board - board.min()
    tone = 1.0 + spec.tile_jitter * rng.standard_normal((n_rows, int(board_rel.max()) + 1)).astype(np.float32)
    which = rng.integers(0, len(cols), size=tone.shape)
    r_idx = np.broadcast_to(row_rel[:, None], board_rel.shape)
    img = cols[which[r_idx, board_rel]] * tone[r_idx, board_rel][..., None]
    # wood grain: noise stretched about 12 times along the boards
    streak = cv2.resize(_value_noise((h, max(2, w // 12)), 1.5, rng), (w, h), interpolation=cv2.INTER_CUBIC)
    blotch = _value_noise((h, w), 0.6 / spec.resolution_m, rng)
    img *= (1.0 + 0.06 * streak + spec.blotch * blotch)[..., None]
    if spec.grout_m > 0:
        g = spec.grout_m / 2.0
        across = ys / width - row
        seam = ((across < g / width) | (across > 1.0 - g / width))[:, None] | (
            (along - board) * length[row_rel][:, None] < spec.grout_m
        )
        img[seam] = np.asarray(spec.grout_bgr, dtype=np.float32)
    return img.astype(np.float32)


@dataclass(frozen=True, slots=True, eq=False)
class WallTexture:
    """A wall's face: ``image`` (H, W, 3) uint8 BGR, row 0 at the floor, ``resolution_m`` per cell;
    its lowest ``floor_lit_m`` [m] (a skirting board) is lit as the floor, the rest as a wall."""

    image: np.ndarray
    resolution_m: float
    floor_lit_m: float = 0.0


def make_wall_texture(
    length_m: float,
    height_m: float,
    colour_bgr: tuple[float, float, float],
    rng: np.random.Generator,
    *,
    resolution_m: float = 0.02,
) -> WallTexture:
    """A painted wall with a dark skirting board, a few doors / posters and mild noise.

    Examples
    --------
    >>> wt = make_wall_texture(4.0, 2.5, (90.0, 140.0, 180.0), np.random.default_rng(2))
    >>> wt.image.shape
    (125, 200, 3)
    """
    w = max(2, int(np.ceil(length_m / resolution_m)))
    h = max(2, int(np.ceil(height_m / resolution_m)))
    col = np.asarray(colour_bgr, dtype=np.float32)
    img = np.broadcast_to(col, (h, w, 3)).astype(np.float32)
    img *= (1.0 + 0.05 * _value_noise((h, w), 0.5 / resolution_m, rng))[..., None]
    skirting = int(round(0.1 / resolution_m))
    img[:skirting] = 0.45 * col
    # doors and posters: a few rectangles of other colours
    n_items = int(rng.integers(1, 4))
    for _ in range(n_items):
        door = rng.random() < 0.5
        iw = int((0.9 if door else rng.uniform(0.4, 1.0)) / resolution_m)
        z0 = skirting if door else int(rng.uniform(1.0, 1.4) / resolution_m)
        z1 = min(h, int((2.05 if door else rng.uniform(1.6, 2.0)) / resolution_m))
        if iw >= w - 2:
            continue
        i0 = int(rng.integers(0, w - iw))
        item_col = rng.uniform(40, 200, size=3).astype(np.float32)
        img[z0:z1, i0 : i0 + iw] = item_col
    img += 2.0 * rng.standard_normal((h, w, 1)).astype(np.float32)
    return WallTexture(image=np.clip(img + 0.5, 0, 255).astype(np.uint8), resolution_m=resolution_m)


def grey_texture(rng: np.random.Generator, h: int, w: int, cell_px: float) -> np.ndarray:
    """Smooth random grey texture (h, w) uint8 in [40, 215]: cubic-upsampled value noise with
    features of about ``cell_px`` pixels (synthetic panoramas of tests and benchmarks)."""
    a = rng.random((int(h / cell_px) + 3, int(w / cell_px) + 3)).astype(np.float32)
    a = cv2.resize(a, (int(a.shape[1] * cell_px), int(a.shape[0] * cell_px)), interpolation=cv2.INTER_CUBIC)[:h, :w]
    a = (a - a.min()) / (a.max() - a.min())
    return (40.0 + 175.0 * a).astype(np.uint8)
