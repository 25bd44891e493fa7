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
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from probdet.errors import InputError
from probdet.floor.colours import FloorColours, floor_distance

__all__ = ["FloorLight", "lit_floor_distance"]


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

    def __post_init__(self) -> None:
        if not 0 < self.shade_min <= 1.0 <= self.light_max:
            raise InputError(f"need 0 < shade_min={self.shade_min} <= 1 <= light_max={self.light_max}")
        if not self.shade_min <= self.highlight_shade_min <= 1.0:
            raise InputError(f"highlight_shade_min={self.highlight_shade_min} must be in [shade_min, 1]")
        if not (self.chroma_sigma > 0 and self.noise_sigma >= 0):
            raise InputError(f"need chroma_sigma={self.chroma_sigma} > 0 and noise_sigma={self.noise_sigma} >= 0")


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
    d_lit = np.sqrt((d2 * (sigma_start / light.chroma_sigma) ** 2).min(axis=1)).astype(np.float32)
    return np.minimum(floor_distance(I, colours), d_lit.reshape(I.shape[:-1]))  # eq. 9's own distance
