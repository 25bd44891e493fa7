"""The floor under other light: eq. 9's distance to the floor colours as they look in shadow and under highlights.

Eq. 9 measures how far a pixel is from a learned floor colour mu. The same floor in the shadow of an
object or a person keeps only part of its light: its colour is ``alpha mu`` with ``alpha < 1`` (down to
the ambient share of the light), its chromaticity unchanged. Under a lamp's specular highlight on a
glossy floor, it is ``alpha mu + w white`` with ``w >= 0``: the lamp's white is added and the colour
desaturates. Both are floor; eq. 9 reads them as boundaries, and since a shadow moves with whoever
casts it and a highlight slides with the viewer, they make false moving points.

Following the background-subtraction literature (Horprasert, Harwood and Davis 1999: a brightness
distortion alpha with ``pixel ~ alpha mu`` and a chromaticity distortion, the distance left once
alpha is fitted), :func:`lit_floor_distance` is eq. 9's Mahalanobis distance from the pixel to the
nearest colour the floor can take under such light:

- *shade*: ``alpha mu`` with ``alpha`` in ``[shade_min, light_max]`` (the Horprasert fit, the
  brightness band of a shadow below 1 and of a brighter pool of light or a gain change above 1);
- *highlight*: ``alpha mu + w (1, 1, 1)`` with ``alpha`` in ``[highlight_shade_min, light_max]`` and
  ``w >= 0``: light is only added, so a pixel darker than the floor in any channel is no highlight.

Each is a convex least-squares fit in the whitened colour space of ``Sigma_o^-1`` with a box on the
coefficients, solved in closed form (the interior solution and the optimum on each edge of the box),
vectorised over pixels. ``alpha = 1, w = 0`` is in both sets, so the distance never exceeds eq. 9's:
what eq. 9 calls floor stays floor. A floor-coloured object base stays non-floor where it differs
from every lit floor colour by more than the threshold: a darker base of another chromaticity (its
colour is off the line ``alpha mu``), or darker than the shade band allows. Eq. 9's covariance is
kept for every alpha (the texture of a shaded floor is weaker, so this errs toward floor there).

The sensor clips: a channel at ``saturation_level`` or above (254 and 255 by default) says only that the
light there was at least that bright. The core of a lamp's highlight on a bright floor is clipped in every
channel, or in the channels the floor is brightest in, and is then no longer ``alpha mu + w white`` (white
added to a coloured floor saturates its channels one after the other). For a pixel with clipped channels
the highlight fit therefore takes each clipped channel's value as unknown, at least the level
(:func:`_fit_highlight_clipped`: the same least squares with those channels as bounded unknowns). A
clipped pixel is never farther from the floor than the same pixel taken at its face value.

A pixel clipped in every channel has no colour left: a highlight's core and a white wall under a light
that clips it look alike. What tells them apart is where they lie: a lamp's reflection lies on the floor,
so along the ray from the robot floor follows it, while a clipped wall or object reaches the rim or meets
another surface. :func:`clipped_within_floor` keeps the floor reading of a run of colourless ray samples
only where floor follows the run (a sample clipped in some channels keeps the colour of the others: a
floor whose brightest channel is clipped everywhere stays floor). A frame divided by the light's gain
since the floor was learnt (the front end's ``follow_gain``) has its clipped channels divided too: they
are then read at face value, as before (forcing them back to the clip would claim them brighter than the
sensor says, which turned a clipped floor under a brighter light into a boundary on design seed 3).
"""

from __future__ import annotations

import functools
import itertools
from dataclasses import dataclass

import numpy as np

from probdet._jit import twin
from probdet.errors import InputError
from probdet.floor import _lighting_compiled
from probdet.floor.colours import FloorColours, floor_distance

__all__ = ["FloorLight", "lit_floor_distance", "clipped_samples", "clipped_within_floor", "clipped_runs_off_floor"]


@dataclass(frozen=True, slots=True)
class FloorLight:
    """How the floor may look under other light (:func:`lit_floor_distance`)."""

    lit_floor: bool = False  # test pixels against the floor in shadow and under highlights, not eq. 9 alone
    shade_min: float = 0.55  # darkest floor in a shadow, as a factor of its learned brightness: the ambient share [1]
    light_max: float = 1.0  # brightest floor without a highlight (pools of light, gain changes), as a factor [1]
    highlight: bool = True  # also the floor plus a white specular highlight (glossy floors)
    highlight_shade_min: float = 0.85  # darkest floor under a highlight, as a factor (highlights meet lit floor) [1]
    chroma_sigma: float = 2.0  # largest chromaticity distortion of lit floor, Mahalanobis, at the start threshold [1]
    noise_sigma: float = 2.0  # the sensor's 1-sigma noise, which shade does not scale [grey levels]
    saturation_level: float = 254.0  # a channel this bright or brighter is clipped [grey levels]; above 255: none

    def __post_init__(self) -> None:
        if not 0 < self.shade_min <= 1.0 <= self.light_max:
            raise InputError(f"need 0 < shade_min={self.shade_min} <= 1 <= light_max={self.light_max}")
        if not self.shade_min <= self.highlight_shade_min <= 1.0:
            raise InputError(f"highlight_shade_min={self.highlight_shade_min} must be in [shade_min, 1]")
        if not (self.chroma_sigma > 0 and self.noise_sigma >= 0):
            raise InputError(f"need chroma_sigma={self.chroma_sigma} > 0 and noise_sigma={self.noise_sigma} >= 0")
        if not self.saturation_level > 128.0:
            raise InputError(f"saturation_level={self.saturation_level} must be > 128 grey levels (the sensor's clip)")


def _fit_shade(P: np.ndarray, M: np.ndarray, lam: np.ndarray, n2: float, lo: float, hi: float) -> np.ndarray:
    """Squared distance (N, K) of colours to the shaded floor colours ``a mu_k``, a in [lo, hi].

    ``P`` (N, K, 3) and ``M`` (K, 3) are the colours and mu_k in the eigenbasis of colour k's texture
    covariance, ``lam`` (K, 3) its eigenvalues [8-bit units^2] and ``n2`` the sensor noise variance: the
    floor's texture scales with its light, the noise does not, so the shaded floor's covariance is
    ``a^2 T_k + n2 I``. ``a`` is Horprasert's brightness distortion, the least-squares fit in the lit
    floor's metric ``T_k + n2 I``, clipped to the band; the distance is taken in the shaded metric.
    """
    w_lit = 1.0 / np.maximum(lam + n2, 1e-6)
    a = np.einsum("nkj,kj->nk", P, M * w_lit) / np.einsum("kj,kj->k", M * M, w_lit)
    a = np.clip(a, lo, hi)
    r = P - a[..., None] * M
    return np.einsum("nkj,nkj->nk", r * r, 1.0 / np.maximum(a[..., None] ** 2 * lam + n2, 1e-6))


def _fit_highlight(y: np.ndarray, m: np.ndarray, e: np.ndarray, lo: float, hi: float) -> np.ndarray:
    """Squared distance (N, K) of y (N, K, 3) to ``a m_k + w e_k``, a in [lo, hi], w >= 0.

    The least-squares problem is convex; its optimum is the unconstrained one when that lies in the
    box, else on an edge: a = lo or a = hi with w fitted and clipped at 0, or w = 0 (the caller's
    shade fit covers that edge, since [lo, hi] lies within its band).
    """
    mm = np.einsum("kj,kj->k", m, m)
    ee = np.einsum("kj,kj->k", e, e)
    me = np.einsum("kj,kj->k", m, e)
    ym = np.einsum("nkj,kj->nk", y, m)
    ye = np.einsum("nkj,kj->nk", y, e)
    det = mm * ee - me**2  # > 0: the floor colour is not white's direction in whitened space
    with np.errstate(divide="ignore", invalid="ignore"):
        a = (ee * ym - me * ye) / det
        w = (mm * ye - me * ym) / det
    inside = (a >= lo) & (a <= hi) & (w >= 0) & np.isfinite(a) & np.isfinite(w)
    r = y - np.where(inside, a, 1.0)[..., None] * m - np.where(inside, w, 0.0)[..., None] * e
    best = np.where(inside, np.einsum("nkj,nkj->nk", r, r), np.inf)
    for edge in (lo, hi):  # the two edges of the box in a
        w_e = np.maximum((ye - edge * me) / ee, 0.0)
        r = y - edge * m - w_e[..., None] * e
        best = np.minimum(best, np.einsum("nkj,nkj->nk", r, r))
    return best


def _fit_highlight_clipped(
    pixels: np.ndarray, mean: np.ndarray, cov_inv: np.ndarray, lo: float, hi: float, level: float
) -> np.ndarray:
    """Squared distance (N, K) of clipped colours to the floor under a highlight, ``a mu_k + w (1, 1, 1)``.

    ``pixels`` (N, 3) [grey levels] each have at least one channel at ``level`` or above: the sensor clipped
    those, so each is an unknown ``z_c >= level``. The distance is
    ``min (x - a mu_k - w 1)^T Sigma_k^-1 (x - a mu_k - w 1)`` over ``a`` in [lo, hi], ``w >= 0`` and the
    clipped channels' ``z_c >= level`` (``x`` the pixel with ``z`` in its clipped channels), in the lit floor's
    metric ``Sigma_k^-1 = cov_inv[k]`` (K, 3, 3), ``mean`` (K, 3) the floor colours ``mu_k``.

    A convex quadratic programme in at most five unknowns with bounds: its optimum is the unconstrained
    optimum on the affine hull of one face of the box (some bounds held, the other unknowns free) whose
    reduced problem has a unique optimum, and which is feasible. That optimum is affine in the pixel
    (:func:`_clipped_faces`), so every face is tried at once, vectorised over the pixels that share a set of
    clipped channels (at most 3 x 2 x 8 = 48 faces for each of the seven sets).
    """
    x = np.asarray(pixels, dtype=float)
    code = (x >= level) @ np.array([1, 2, 4])
    out = np.full((x.shape[0], mean.shape[0]), np.inf)
    for c in np.unique(code):
        rows = np.flatnonzero(code == c)
        chans = [j for j in range(3) if (int(c) >> j) & 1]
        base = x[rows].copy()
        base[:, chans] = 0.0  # the clipped channels' values are unknowns, columns of M
        lower = np.array([lo, 0.0] + [level] * len(chans)) - 1e-9
        for k in range(mean.shape[0]):
            Q = np.asarray(cov_inv[k], dtype=float)
            P, q, M = _clipped_faces(int(c), tuple(mean[k]), tuple(Q.ravel()), lo, hi, level)
            theta = base @ P.transpose(0, 2, 1) + q[:, None, :]  # (faces, n, unknowns)
            ok = np.all(theta >= lower, axis=2) & (theta[..., 0] <= hi + 1e-9)
            r = base + theta @ M.T
            obj = np.sum((r @ Q) * r, axis=2)
            out[rows, k] = np.where(ok, obj, np.inf).min(axis=0)
    return out


@functools.lru_cache(maxsize=64)
def _clipped_faces(
    code: int, mu: tuple[float, ...], q_flat: tuple[float, ...], lo: float, hi: float, level: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The faces of :func:`_fit_highlight_clipped`'s box for the clipped channels ``code`` (bit c: channel c),
    floor colour ``mu`` (3,) and metric ``q_flat`` (9,): per face whose reduced problem has a unique optimum,
    that optimum as ``theta = P x + q`` of the pixel ``x`` (its clipped channels 0): ``P`` (F, V, 3),
    ``q`` (F, V), and ``M`` (3, V) with the residual ``x + M theta``; unknowns ``theta = (a, w, z_c...)``."""
    chans = [j for j in range(3) if (code >> j) & 1]
    n_var = 2 + len(chans)
    Q = np.array(q_flat).reshape(3, 3)
    M = np.zeros((3, n_var))
    M[:, 0], M[:, 1] = -np.array(mu), -1.0
    for i, j in enumerate(chans):
        M[j, 2 + i] = 1.0
    Ps, qs = [], []
    for state in itertools.product((None, lo, hi), (None, 0.0), *[(None, level)] * len(chans)):
        free = [i for i, v in enumerate(state) if v is None]
        fixed = np.array([0.0 if v is None else v for v in state])
        P, q = np.zeros((n_var, 3)), fixed.copy()
        if free:
            Mf = M[:, free]
            H = Mf.T @ Q @ Mf
            if np.linalg.cond(H) > 1e10:  # no unique optimum on this face's hull: a smaller face holds it
                continue
            G = -np.linalg.solve(H, Mf.T @ Q)  # (free, 3): theta_free = G (x + M fixed)
            P[free] = G
            q[free] = G @ (M @ fixed)
        Ps.append(P)
        qs.append(q)
    return np.array(Ps), np.array(qs), M


def lit_floor_distance(
    pixels: np.ndarray, colours: FloorColours, light: FloorLight, *, sigma_start: float
) -> np.ndarray:
    """Eq. 9's distance of each colour to the nearest floor colour under shade or a highlight.

    Parameters
    ----------
    pixels : ndarray, shape (..., 3)
        Colours [8-bit units], any leading shape.
    colours : FloorColours
        The learned floor colours (mu_o, Sigma_o^-1).
    light : FloorLight
        The bands of brightness factor and whether highlights are allowed.
    sigma_start : float
        The scan's threshold of eq. 9 that ``light.chroma_sigma`` corresponds to [1].

    Returns
    -------
    ndarray, shape (...)
        The smaller of eq. 9's distance and the chromaticity distortion
        ``min_o min_{alpha, w} |I - alpha mu_o - w 1|`` (Mahalanobis, in the lit floor's spread) times
        ``sigma_start / chroma_sigma`` [1] (float32): a pixel within ``chroma_sigma`` of a lit floor
        colour passes the threshold ``sigma_start``, and a lower threshold tightens both tests alike.
    """
    I = np.asarray(pixels, dtype=np.float32)
    if I.shape[-1:] != (3,):
        raise InputError(f"pixels must have shape (..., 3), got {I.shape}")
    n2 = float(light.noise_sigma) ** 2
    lam_lit, V = np.linalg.eigh(np.linalg.inv(colours.cov_inv))  # Sigma_k: the texture plus the sensor noise
    lam = np.maximum(lam_lit - n2, 0.0).astype(np.float32)  # (K, 3), the texture's variances
    V = V.astype(np.float32)  # (K, 3, 3), columns the eigenvectors
    P = np.einsum("ni,kij->nkj", I.reshape(-1, 3), V)  # (N, K, 3) in each colour's eigenbasis
    M = np.einsum("ki,kij->kj", colours.mean.astype(np.float32), V)
    d2 = _fit_shade(P, M, lam, n2, light.shade_min, light.light_max)
    s_lit = (1.0 / np.sqrt(lam_lit)).astype(np.float32)  # whitening of the lit floor's metric Sigma_k (eq. 9's)
    y, m = P * s_lit, M * s_lit
    if light.highlight:
        e = V.sum(axis=1) * s_lit  # white (1, 1, 1), whitened: (K, 3)
        d2 = np.minimum(d2, _fit_highlight(y, m, e, light.highlight_shade_min, light.light_max))
        flat = I.reshape(-1, 3)
        clipped = np.flatnonzero(np.any(flat >= light.saturation_level, axis=1))
        if clipped.size:  # what the sensor clipped may be any brighter light: the highlight's core
            fit = _fit_highlight_clipped(
                flat[clipped],
                colours.mean,
                colours.cov_inv,
                light.highlight_shade_min,
                light.light_max,
                light.saturation_level,
            )
            d2[clipped] = np.minimum(d2[clipped], fit.astype(d2.dtype))
    d_lit = np.sqrt((d2 * (sigma_start / light.chroma_sigma) ** 2).min(axis=1)).astype(np.float32)
    return np.minimum(floor_distance(I, colours), d_lit.reshape(I.shape[:-1]))  # eq. 9's own distance


def clipped_samples(packed: np.ndarray, level: float) -> np.ndarray:
    """(R, S) bool: colourless ray samples, every channel at ``level`` [grey levels] or above (clipped).

    ``packed`` (R, S) uint32 holds each sample's three channels in its low three bytes
    (:meth:`probdet.floor.RayGrid.sample_packed`). A sample clipped in some channels only keeps the colour
    of the others, which the highlight fit weighs; one clipped in all has none.
    """
    v = np.asarray(packed, dtype="<u4")
    lvl = np.uint32(min(int(np.ceil(level)), 256))
    return ((v & 0xFF) >= lvl) & (((v >> 8) & 0xFF) >= lvl) & (((v >> 16) & 0xFF) >= lvl)


def clipped_within_floor(codes: np.ndarray, clipped: np.ndarray, thresholds: np.ndarray) -> np.ndarray:
    """``codes`` (R, S) uint8 with each clipped sample set to the largest code unless floor follows its run.

    A run of clipped samples on a ray (``clipped`` (R, S) bool, :func:`clipped_samples`) is read as the floor
    under a highlight only where the first unclipped sample after it is floor at the ray's threshold (its code below
    ``thresholds`` (R,) uint8, :meth:`probdet.floor.FloorDistanceTable.threshold_codes`); a run that reaches
    the end of the ray, or meets a surface that is not floor, is not (see the module's note). Returns a new
    array; ``codes`` is not changed.

    Examples
    --------
    >>> codes = np.array([[0, 0, 0, 0, 200, 0, 0]], dtype=np.uint8)
    >>> clipped = np.array([[0, 1, 1, 0, 0, 1, 1]], dtype=bool)
    >>> clipped_within_floor(codes, clipped, np.array([128], dtype=np.uint8)).tolist()
    [[0, 0, 0, 0, 200, 255, 255]]
    >>> codes[0, 3] = 200                                  # the first run now meets a surface
    >>> clipped_within_floor(codes, clipped, np.array([128], dtype=np.uint8)).tolist()
    [[0, 255, 255, 200, 200, 255, 255]]
    """
    R, S = codes.shape
    index = np.where(clipped, S, np.arange(S))
    after = np.minimum.accumulate(index[:, ::-1], axis=1)[:, ::-1]  # first unclipped sample at or after each
    floor = np.zeros((R, S + 1), dtype=bool)  # past the ray's end: no floor follows
    floor[:, :S] = codes < np.asarray(thresholds)[:, None]
    off = clipped & ~np.take_along_axis(floor, after, axis=1)
    return np.where(off, np.uint8(255), codes)


def clipped_runs_off_floor(codes: np.ndarray, packed: np.ndarray, thresholds: np.ndarray, level: float) -> np.ndarray:
    """:func:`clipped_within_floor` of the colourless samples :func:`clipped_samples` finds in ``packed``
    (R, S) at ``level`` [grey levels]: ``codes`` (R, S) uint8 with the clipped runs that no floor follows set
    to 255, ``thresholds`` (R,) uint8 the rays' threshold codes; a new array. One compiled pass with Numba,
    else the numpy form."""
    return _clipped_runs(
        np.ascontiguousarray(codes, dtype=np.uint8),
        np.ascontiguousarray(packed, dtype=np.uint32),
        np.ascontiguousarray(thresholds, dtype=np.uint8),
        min(int(np.ceil(level)), 256),
    )


def _clipped_runs_numpy(codes: np.ndarray, packed: np.ndarray, thresholds: np.ndarray, level: int) -> np.ndarray:
    """The numpy form of :func:`clipped_runs_off_floor` (``level`` an int)."""
    return clipped_within_floor(codes, clipped_samples(packed, level), thresholds)


# the kernel's one dispatch point (probdet._jit): the compiled twin with Numba, else the numpy form
_clipped_runs = twin(_lighting_compiled.clipped_runs, _clipped_runs_numpy)
