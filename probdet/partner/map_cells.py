"""Cells of the friendliness space map (paper Sections 2.1.1 and 2.2.1; FORMATS.md).

The map is polar around the robot: proxemic *bands* by distance (intimate, personal, social,
public) times *sectors* of ``sector_deg`` degrees. Sector ``k`` is centred on the bearing
``k * sector_deg`` and covers ``[k * sector_deg - sector_deg / 2, k * sector_deg + sector_deg / 2)``,
``k = -n/2 .. n/2 - 1`` (``-12 .. 11`` for the paper's 15 degrees). Array index ``j = k + n/2``,
so every per-cell array has shape ``(n_bands, n_sectors)`` with ``[band, j]`` indexing.
Bands are half-open ``[lo, hi)`` except the outermost, which includes its far limit.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from functools import lru_cache

import numpy as np
from scipy.special import ndtr

from probdet.errors import InputError
from probdet.geometry import wrap_angle_rad

__all__ = ["Cells", "DEFAULT_BANDS_M", "DEFAULT_SECTOR_DEG"]

DEFAULT_BANDS_M: dict[str, tuple[float, float]] = {
    "intimate": (0.0, 0.5),
    "personal": (0.5, 1.2),
    "social": (1.2, 3.6),
    "public": (3.6, 5.0),
}
DEFAULT_SECTOR_DEG = 15.0
_ROUND_DEG = 9  # bearings are rounded to 1e-9 deg before binning, so 7.5 in a file lands in sector 1


_TURNS = np.array([-2.0 * math.pi, 0.0, 2.0 * math.pi])


@lru_cache(maxsize=16)
def _sector_edges(sector_deg: float) -> tuple[np.ndarray, float]:
    """(1, S) lower edge of each sector [rad] and the sector width [rad], as :meth:`Cells.sector_mass` uses them."""
    n = int(round(360.0 / sector_deg))
    half = 0.5 * math.radians(sector_deg)
    centres = np.deg2rad((np.arange(n) - n // 2) * float(sector_deg))
    lo = centres[None, :] - half
    lo.setflags(write=False)
    return lo, 2.0 * half


@dataclass(frozen=True, slots=True)
class Cells:
    """Geometry of the map: band names and edges [m], sector width [deg].

    Attributes
    ----------
    band_names : tuple of str, length B
        Nearest band first.
    band_edges_m : tuple of float, length B + 1
        Strictly increasing distances from the robot [m]; band ``i`` is
        ``[band_edges_m[i], band_edges_m[i + 1])`` (the last one closed).
    sector_deg : float
        Sector width [deg]; ``360 / sector_deg`` must be an even integer.

    Examples
    --------
    >>> cells = Cells.default()
    >>> cells.shape
    (4, 24)
    >>> cells.sector_centres_deg[[0, 12, 23]].tolist()
    [-180.0, 0.0, 165.0]
    """

    band_names: tuple[str, ...] = tuple(DEFAULT_BANDS_M)
    band_edges_m: tuple[float, ...] = (0.0, 0.5, 1.2, 3.6, 5.0)
    sector_deg: float = DEFAULT_SECTOR_DEG

    def __post_init__(self) -> None:
        if len(self.band_names) < 1 or len(self.band_edges_m) != len(self.band_names) + 1:
            raise InputError(
                f"need B band names and B + 1 edges, got {len(self.band_names)} names "
                f"and {len(self.band_edges_m)} edges",
                where="field 'bands_m'",
            )
        if len(set(self.band_names)) != len(self.band_names) or not all(self.band_names):
            raise InputError(
                f"band names must be distinct and non-empty, got {list(self.band_names)}", where="field 'bands_m'"
            )
        e = np.asarray(self.band_edges_m, dtype=float)
        if not np.all(np.isfinite(e)) or e[0] < 0 or np.any(np.diff(e) <= 0):
            raise InputError(
                f"band edges must be finite, >= 0 and strictly increasing, got {e.tolist()}", where="field 'bands_m'"
            )
        s = self.sector_deg
        if isinstance(s, bool) or not isinstance(s, int | float) or not 0 < s <= 180:
            raise InputError(f"must be a number in (0, 180], got {s!r}", where="field 'sector_deg'")
        n = 360.0 / s
        if abs(n - round(n)) > 1e-9 or round(n) % 2:
            raise InputError(
                f"360 / sector_deg must be an even integer, got 360 / {s} = {n:g}", where="field 'sector_deg'"
            )

    # ---- construction ---------------------------------------------------------------------
    @classmethod
    def default(cls) -> Cells:
        """The paper's cells: 4 proxemic bands to 5 m, 24 sectors of 15 degrees."""
        return cls()

    @classmethod
    def from_spec(cls, bands_m: Mapping[str, object] | None = None, sector_deg: object = None) -> Cells:
        """Cells from the optional ``bands_m`` mapping and ``sector_deg`` of ``interaction.yaml``.

        ``bands_m`` maps each band name to ``[lo, hi]`` [m], in any order (a YAML writer may sort
        the keys); sorted by distance, consecutive bands must touch (``hi`` of one equals ``lo`` of
        the next).
        """
        if bands_m is None:
            names, edges = tuple(DEFAULT_BANDS_M), (0.0, 0.5, 1.2, 3.6, 5.0)
        else:
            if not isinstance(bands_m, Mapping) or not bands_m:
                raise InputError("must be a mapping {name: [lo, hi]} in metres", where="field 'bands_m'")
            bands: list[tuple[float, float, str]] = []
            for name, pair in bands_m.items():
                if (
                    not isinstance(pair, list | tuple)
                    or len(pair) != 2
                    or not all(isinstance(v, int | float) and not isinstance(v, bool) for v in pair)
                ):
                    raise InputError(f"must be [lo, hi] in metres, got {pair!r}", where=f"field 'bands_m.{name}'")
                bands.append((float(pair[0]), float(pair[1]), str(name)))
            bands.sort(key=lambda b: (b[0], b[1]))  # nearest first, whatever the file's order
            names_l: list[str] = []
            edges_l: list[float] = []
            for lo, hi, name in bands:
                if edges_l and abs(lo - edges_l[-1]) > 1e-9:
                    raise InputError(
                        f"starts at {lo} m but the next nearer band ({names_l[-1]}) ends at {edges_l[-1]} m "
                        "(bands must touch)",
                        where=f"field 'bands_m.{name}'",
                    )
                if not edges_l:
                    edges_l.append(lo)
                edges_l.append(hi)
                names_l.append(name)
            names, edges = tuple(names_l), tuple(edges_l)
        s = DEFAULT_SECTOR_DEG if sector_deg is None else sector_deg
        if isinstance(s, bool) or not isinstance(s, int | float):
            raise InputError(f"must be a number of degrees, got {s!r}", where="field 'sector_deg'")
        return cls(band_names=names, band_edges_m=edges, sector_deg=float(s))

    def to_spec(self) -> dict[str, object]:
        """The ``bands_m`` and ``sector_deg`` fields of ``interaction.yaml``."""
        e = self.band_edges_m
        return {
            "bands_m": {n: [float(e[i]), float(e[i + 1])] for i, n in enumerate(self.band_names)},
            "sector_deg": float(self.sector_deg),
        }

    # ---- sizes and centres ----------------------------------------------------------------
    @property
    def n_bands(self) -> int:
        return len(self.band_names)

    @property
    def n_sectors(self) -> int:
        return int(round(360.0 / self.sector_deg))

    @property
    def shape(self) -> tuple[int, int]:
        """``(n_bands, n_sectors)``: the shape of every per-cell array."""
        return self.n_bands, self.n_sectors

    @property
    def max_range_m(self) -> float:
        return float(self.band_edges_m[-1])

    @property
    def sector_k(self) -> np.ndarray:
        """(S,) sector numbers ``k = -S/2 .. S/2 - 1`` (index ``j = k + S/2``)."""
        return np.arange(self.n_sectors) - self.n_sectors // 2

    @property
    def sector_centres_deg(self) -> np.ndarray:
        """(S,) centre bearing of each sector [deg], ``k * sector_deg``."""
        return self.sector_k * float(self.sector_deg)

    @property
    def sector_centres_rad(self) -> np.ndarray:
        """(S,) centre bearing of each sector [rad]."""
        return np.deg2rad(self.sector_centres_deg)

    @property
    def band_mid_m(self) -> np.ndarray:
        """(B,) middle distance of each band [m]."""
        e = np.asarray(self.band_edges_m)
        return 0.5 * (e[:-1] + e[1:])

    def band_index(self, name: str) -> int:
        """Index of band ``name``; :class:`InputError` lists the valid names."""
        try:
            return self.band_names.index(name)
        except ValueError:
            raise InputError(f"unknown band {name!r}; bands are {', '.join(self.band_names)}") from None

    def sector_index_of_centre(self, centre_deg: np.ndarray) -> np.ndarray:
        """(N,) sector index of sector-centre bearings [deg]; -1 where a value is not a centre.

        Examples
        --------
        >>> Cells.default().sector_index_of_centre(np.array([0.0, 15.0, -180.0, 7.5])).tolist()
        [12, 13, 0, -1]
        """
        c = np.asarray(centre_deg, dtype=float)
        k = np.round(c / self.sector_deg)
        ok = np.isfinite(c) & (np.abs(c - k * self.sector_deg) < 1e-6)
        k = np.where(k >= self.n_sectors // 2, k - self.n_sectors, k)  # 180 -> -180
        j = np.where(ok, k + self.n_sectors // 2, -1)
        ok &= (j >= 0) & (j < self.n_sectors)
        return np.where(ok, j, -1).astype(int)

    # ---- binning --------------------------------------------------------------------------
    def sector_of(self, bearing_rad: np.ndarray) -> np.ndarray:
        """Sector index (shape of the input) of bearings [rad]; -1 for NaN.

        Examples
        --------
        >>> c = Cells.default()
        >>> c.sector_of(np.deg2rad([0.0, 7.5, -7.5, 172.5, -180.0, 179.9])).tolist()
        [12, 13, 12, 0, 0, 0]
        """
        b = np.asarray(bearing_rad, dtype=float)
        deg = np.round(np.rad2deg(wrap_angle_rad(b)), _ROUND_DEG)
        k = np.floor((deg + 0.5 * self.sector_deg) / self.sector_deg)
        n = self.n_sectors
        j = (k + n // 2) % n
        return np.where(np.isfinite(b), j, -1).astype(int)

    def band_of(self, range_m: np.ndarray) -> np.ndarray:
        """Band index (shape of the input) of distances [m]; -1 outside the map or NaN.

        Examples
        --------
        >>> Cells.default().band_of(np.array([0.0, 0.5, 1.19, 3.6, 5.0, 5.01, -0.1])).tolist()
        [0, 1, 1, 3, 3, -1, -1]
        """
        r = np.asarray(range_m, dtype=float)
        e = np.asarray(self.band_edges_m)
        rr = np.round(np.where(np.isfinite(r), r, -1.0), 12)
        i = np.searchsorted(e, rr, side="right") - 1
        i = np.where(rr == e[-1], self.n_bands - 1, i)
        ok = (rr >= e[0]) & (rr <= e[-1])
        return np.where(ok, i, -1).astype(int)

    def cell_of(self, bearing_rad: np.ndarray, range_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(band, sector) indices of points given by bearing [rad] and range [m]; (-1, -1) outside."""
        band = self.band_of(range_m)
        sector = self.sector_of(bearing_rad)
        out = (band < 0) | (sector < 0)
        return np.where(out, -1, band), np.where(out, -1, sector)

    # ---- spreading a localisation error over the cells -------------------------------------
    def sector_mass(self, bearing_rad: np.ndarray, sigma_rad: np.ndarray | float) -> np.ndarray:
        """(N, S) probability mass that a wrapped Gaussian bearing puts in each sector.

        Parameters
        ----------
        bearing_rad : ndarray, shape (N,)
            Mean bearings [rad].
        sigma_rad : float or ndarray, shape (N,)
            1-sigma bearing errors [rad], > 0. Each row sums to 1 (three windings are summed,
            exact for sigma up to about 60 degrees).
        """
        mu = np.atleast_1d(np.asarray(bearing_rad, dtype=float))
        sig = np.broadcast_to(np.asarray(sigma_rad, dtype=float), mu.shape)[:, None]
        lo, width = _sector_edges(self.sector_deg)
        d = wrap_angle_rad(lo - mu[:, None])  # lower edge relative to the mean, in [-pi, pi)
        # the three windings at once: rows (lower edges, upper edges) x turns (-2 pi, 0, 2 pi)
        start = d[None] + _TURNS[:, None, None]
        edges = np.stack([start + width, start])
        cdf = ndtr(edges / sig)
        step = cdf[0] - cdf[1]
        mass = np.zeros((mu.size, self.n_sectors)) + step[0] + step[1] + step[2]
        return mass / mass.sum(axis=1, keepdims=True)

    def band_mass(self, range_m: np.ndarray, sigma_m: np.ndarray | float) -> np.ndarray:
        """(N, B) probability mass of a Gaussian range in each band; rows sum to <= 1.

        Mass below 0 m is folded into the first band (a range cannot be negative); mass beyond
        the outermost edge is outside the map and lost.
        """
        mu = np.atleast_1d(np.asarray(range_m, dtype=float))[:, None]
        sig = np.broadcast_to(np.asarray(sigma_m, dtype=float), mu.shape[:1])[:, None]
        e = np.asarray(self.band_edges_m, dtype=float)[None, :]
        cdf = ndtr((e - mu) / sig)
        cdf[:, 0] = np.where(e[0, 0] <= 0.0, 0.0, cdf[:, 0])
        return np.diff(cdf, axis=1)

    def band_coverage(self, max_range_m: float, min_range_m: float = 0.0) -> np.ndarray:
        """(B,) fraction of each band's floor area that lies between ``min_range_m`` and ``max_range_m``.

        Examples
        --------
        >>> np.round(Cells.default().band_coverage(3.0), 3).tolist()
        [1.0, 1.0, 0.656, 0.0]
        """
        e = np.asarray(self.band_edges_m, dtype=float)
        lo, hi = e[:-1], e[1:]
        a = np.clip(min_range_m, lo, hi)
        b = np.clip(max_range_m, lo, hi)
        return np.clip((b * b - a * a) / (hi * hi - lo * lo), 0.0, 1.0)

    def band_radial_coverage(self, max_range_m: float, min_range_m: float = 0.0) -> np.ndarray:
        """(B,) fraction of each band's radial extent between ``min_range_m`` and ``max_range_m``.

        Examples
        --------
        >>> np.round(Cells.default().band_radial_coverage(1.5), 3).tolist()
        [1.0, 1.0, 0.125, 0.0]
        """
        e = np.asarray(self.band_edges_m, dtype=float)
        lo, hi = e[:-1], e[1:]
        return np.clip((np.clip(max_range_m, lo, hi) - np.clip(min_range_m, lo, hi)) / (hi - lo), 0.0, 1.0)

    def label(self, band: int, sector: int) -> str:
        """Readable name of a cell, e.g. ``"personal 30 deg"``."""
        return f"{self.band_names[band]} {self.sector_centres_deg[sector]:g} deg"
