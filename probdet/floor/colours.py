"""Floor colours (paper Section 3.1.1, eqs. 6-9): Ward clustering of free-floor pixels and eq. 9's distance.

:func:`ward_floor_colours` learns representative floor colours from pixels of a patch of floor known to be
free, by the paper's Ward-style agglomeration (eq. 6, with the *norm* of each datum's deviation, not its square
as in textbook Ward) and its stopping rule (eqs. 7, 8); :func:`floor_distance` and :class:`FloorDistanceTable`
give eq. 9's Mahalanobis distance to the nearest representative colour.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from probdet.errors import InputError, check_shape
from probdet.floor.robust_stats import mcd_mean_cov, support_covariance

__all__ = ["FloorColours", "ward_floor_colours", "floor_distance", "FloorDistanceTable"]


@dataclass(frozen=True, slots=True)
class FloorColours:
    """Representative floor colours of eq. 9.

    Attributes
    ----------
    mean : ndarray, shape (K, 3)
        Mean colour mu_o of each representative cluster (image channel order) [8-bit units].
    cov_inv : ndarray, shape (K, 3, 3)
        Inverse covariance Sigma_o^-1 of each cluster (regularised) [1 / 8-bit units^2].
    size : ndarray of int, shape (K,)
        Number of colour data in each cluster.
    """

    mean: np.ndarray
    cov_inv: np.ndarray
    size: np.ndarray


def _spread(points: np.ndarray, labels: np.ndarray, centres: np.ndarray) -> np.ndarray:
    """Per-datum ``|| x - c_label ||`` (eq. 6's summand)."""
    return np.linalg.norm(points - centres[labels], axis=1)


def ward_floor_colours(
    colours: np.ndarray,
    *,
    T_D: float,
    T_N: int,
    max_initial: int = 160,
    cov_floor: float = 4.0,
    robust_h: float = 1.0,
    support: float = 0.0,
    sigma_ref: float = 8.0,
    noise_var: float = 4.0,
) -> FloorColours:
    """Representative floor colours by the paper's clustering (eqs. 6-8).

    ``D(C1, C2) = d(C1 u C2) - d(C1) - d(C2)`` with ``d(C) = sum_{x in C} ||x - c||``; the pair
    with the smallest D merges into C_k. When ``min_i D(C_k, C_i) > T_D`` (eq. 7), C_k leaves
    the merging; it is a representative colour if also ``|C_k| > T_N`` (eq. 8). This repeats
    until no data remain.

    To handle thousands of pixels in milliseconds, identical and near-identical colours are
    first pooled on a colour grid (the finest grid with at most ``max_initial`` occupied
    cells): those merges have D near zero and are the ones exact agglomeration makes first.
    D is then evaluated exactly on the member data.

    Parameters
    ----------
    colours : ndarray, shape (N, 3)
        Colour data [8-bit units], e.g. BGR pixels of the free floor.
    T_D : float
        Merge-cost threshold of eq. 7 [8-bit units x data]; it scales with the number of data.
    T_N : int
        Minimum cluster size of eq. 8 [data].
    max_initial : int
        Largest number of initial clusters after pooling.
    cov_floor : float
        Added to the diagonal of every cluster covariance [8-bit units^2], so a uniform colour
        keeps a finite Mahalanobis distance (about one grey level of sensor noise, squared x 4).
    robust_h : float
        Share of each cluster's data its mean and covariance are estimated from (minimum covariance
        determinant, :func:`probdet.floor.robust_stats.mcd_mean_cov`); 1 (default): the classical ones.
    support : float
        With ``support > 0``, each covariance becomes :func:`probdet.floor.robust_stats.support_covariance`'s
        (the texture's support, of Mahalanobis radius ``support``, meets the threshold ``sigma_ref``,
        the noise ``noise_var`` [8-bit units^2] keeps eq. 9's metric); 0 (default): eq. 9's covariance.

    Returns
    -------
    FloorColours
        Raises :class:`InputError` when no cluster passes eq. 8 (no representative colour).

    References
    ----------
    Paper eqs. 6, 7, 8.

    Examples
    --------
    >>> rng = np.random.default_rng(5)
    >>> data = np.vstack([rng.normal(60, 2, (300, 3)), rng.normal(200, 2, (300, 3))])
    >>> fc = ward_floor_colours(data, T_D=2000.0, T_N=10)
    >>> np.round(np.sort(fc.mean[:, 0]), -1)
    array([ 60., 200.])
    """
    x = np.asarray(colours, dtype=float)
    check_shape(x, "(N, 3)", name="colours")
    if x.shape[0] == 0:
        raise InputError("no colour data to learn the floor from (empty free-space region)")
    if not 0.5 < robust_h <= 1.0 or support < 0:
        raise InputError(f"need 0.5 < robust_h={robust_h} <= 1 and support={support} >= 0")
    # --- pool near-identical colours on the finest grid with <= max_initial cells
    step = 1.0
    while True:
        keys = np.floor(x / step).astype(np.int64)
        _, labels = np.unique(keys, axis=0, return_inverse=True)
        labels = labels.ravel()
        if labels.max() + 1 <= max_initial:
            break
        step *= 1.25
    n_cl = int(labels.max()) + 1
    alive = np.ones(n_cl, dtype=bool)
    counts = np.bincount(labels, minlength=n_cl).astype(float)
    sums = np.zeros((n_cl, 3))
    np.add.at(sums, labels, x)
    centres = sums / counts[:, None]
    d_self = np.bincount(labels, weights=_spread(x, labels, centres), minlength=n_cl)

    def merge_cost(k: int, others: np.ndarray) -> np.ndarray:
        """D(C_k, C_i) for every i in ``others``, exact on the member data."""
        nk = counts[k]
        c_union = (centres[k] * nk + centres[others] * counts[others, None]) / (nk + counts[others, None])
        # distances of C_k's data to each union centre, and of each C_i's data to its own
        xk = x[labels == k]
        dk = np.linalg.norm(xk[:, None, :] - c_union[None, :, :], axis=2).sum(axis=0)
        pos = np.full(n_cl, -1)
        pos[others] = np.arange(len(others))
        member = pos[labels] >= 0
        di = np.bincount(
            pos[labels[member]],
            weights=np.linalg.norm(x[member] - c_union[pos[labels[member]]], axis=1),
            minlength=len(others),
        )
        return dk + di - d_self[k] - d_self[others]

    # pairwise D for the initial clusters (symmetric; inf on the diagonal)
    D = np.full((n_cl, n_cl), np.inf)
    for k in range(n_cl - 1):  # loop over clusters (<= max_initial), vectorised over partners
        others = np.arange(k + 1, n_cl)
        D[k, others] = D[others, k] = merge_cost(k, others)

    reps: list[int] = []

    def retire(k: int) -> None:
        alive[k] = False
        D[k, :] = D[:, k] = np.inf
        if counts[k] > T_N:
            reps.append(k)

    while alive.any():
        if alive.sum() == 1:
            retire(int(np.flatnonzero(alive)[0]))
            break
        flat = int(np.argmin(D))
        i, j = divmod(flat, n_cl)
        if not np.isfinite(D[i, j]) or D[i, j] > T_D:
            # every remaining cluster satisfies eq. 7
            for k in np.flatnonzero(alive):
                retire(int(k))
            break
        # merge j into i -> C_k (kept in slot i)
        labels[labels == j] = i
        sums[i] += sums[j]
        counts[i] += counts[j]
        centres[i] = sums[i] / counts[i]
        alive[j] = False
        D[j, :] = D[:, j] = np.inf
        members = labels == i
        d_self[i] = np.linalg.norm(x[members] - centres[i], axis=1).sum()
        others = np.flatnonzero(alive & (np.arange(n_cl) != i))
        if others.size == 0:
            retire(i)
            break
        cost = merge_cost(i, others)
        D[i, others] = D[others, i] = cost
        if cost.min() > T_D:  # eq. 7 holds for the merged cluster
            retire(i)
    if not reps:
        raise InputError(
            f"floor learning found no representative colour (no cluster larger than "
            f"T_N={T_N}); the free-space region may be too small or T_D too low"
        )
    reps_arr = np.array(sorted(reps))
    means, cov_invs = [], []
    for k in reps_arr:  # loop over the few representative colours
        xs = x[labels == k]
        if robust_h < 1.0 and xs.shape[0] >= 5:
            mean, cov = mcd_mean_cov(xs, h=robust_h)
        else:
            mean = xs.mean(axis=0)
            cov = np.cov(xs, rowvar=False) if xs.shape[0] > 1 else np.zeros((3, 3))
        if support > 0:
            cov = support_covariance(cov, support=support, sigma_ref=sigma_ref, noise_var=noise_var)
        cov = cov + cov_floor * np.eye(3)
        means.append(mean)
        cov_invs.append(np.linalg.inv(cov))
    return FloorColours(mean=np.array(means), cov_inv=np.array(cov_invs), size=counts[reps_arr].astype(int))


def floor_distance(pixels: np.ndarray, colours: FloorColours) -> np.ndarray:
    """Eq. 9's Mahalanobis distance of each colour to its nearest representative floor colour.

    Parameters
    ----------
    pixels : ndarray, shape (..., 3)
        Colours [8-bit units], any leading shape.
    colours : FloorColours

    Returns
    -------
    ndarray, shape (...)
        ``min_o sqrt((I - mu_o)^T Sigma_o^-1 (I - mu_o))`` [1]; the pixel is floor where this is
        below the threshold sigma.
    """
    I = np.asarray(pixels, dtype=np.float32)
    flat = I.reshape(-1, 3)
    # whiten once for all colours: with L_o L_o^T = Sigma_o^-1, the distance is |L_o^T (I - mu_o)|
    W, b = _whitening(colours)
    y = flat @ W - b  # (N, 3K)
    d2 = np.einsum("nkj,nkj->nk", *(y.reshape(-1, len(colours.mean), 3),) * 2)
    return np.sqrt(d2.min(axis=1)).reshape(I.shape[:-1])


def _whitening(colours: FloorColours) -> tuple[np.ndarray, np.ndarray]:
    """(3, 3K) matrix of the stacked L_o (Cholesky factors of Sigma_o^-1) and its (3K,) offset."""
    L = np.linalg.cholesky(colours.cov_inv)  # (K, 3, 3), L L^T = Sigma^-1
    W = np.concatenate(list(L), axis=1).astype(np.float32)  # x^T L_o for every o at once
    b = np.einsum("ki,kij->kj", colours.mean, L).reshape(-1).astype(np.float32)
    return W, b


_BLOCK_BITS = 3  # a lazily filled table computes blocks of 8 x 8 x 8 cells at once


@dataclass(slots=True)
class FloorDistanceTable:
    """Eq. 9's distance tabulated over the 8-bit colour cube, for per-frame lookup.

    The cube is sampled every ``2 ** shift`` grey levels per channel (default 2: 128^3 cells);
    a pixel's distance is that of its cell's centre, within one grey level per channel of the
    exact value (:func:`floor_distance`). Two tables are kept: ``table`` (float16, for
    :meth:`lookup`) and ``codes`` (uint8, for the per-frame scan): the distance in steps of
    ``1 / code_scale``, rounded down and saturated at 255. A code compared with
    :meth:`threshold_codes` of a threshold sigma says "distance >= sigma" to within one step
    (default 1/16 for distances up to 16; everything beyond the largest code is non-floor for
    every threshold below it).

    :meth:`build` fills every cell; with ``lazy=True`` it fills a block of 8^3 cells the first time a
    lookup meets one of its colours (a frame's colours occupy a few percent of the cube, and the
    distance under other light costs some microseconds a cell per floor colour). Each cell holds
    the same value either way: the distance of its centre.
    """

    table: np.ndarray  # (2 ** (3 * (8 - shift)),) float16
    shift: int
    codes: np.ndarray  # same cells, uint8 codes of the distance
    code_scale: float  # codes per unit of eq. 9's distance
    known: np.ndarray | None = None  # (cells,) bool: which cells are filled (None: all, the eager build)
    fill: Callable[[np.ndarray], np.ndarray] | None = None  # the cells' centres (N, 3) float32 to distances (N,)

    @classmethod
    def build(
        cls,
        colours: FloorColours,
        *,
        shift: int = 1,
        d_max: float = 16.0,
        distance: Callable[[np.ndarray, FloorColours], np.ndarray] = floor_distance,
        lazy: bool = False,
    ) -> FloorDistanceTable:
        """Tabulate :func:`floor_distance` of ``colours`` at the cell centres.

        ``d_max`` is the distance of the largest code (255) [1]: make it at least the largest
        threshold the scan will use. ``distance`` replaces eq. 9's distance (the same signature:
        colours (N, 3) and the floor colours to distances (N,)), e.g. that of the floor under
        other light (:func:`probdet.floor.lit_floor_distance`). ``lazy``: fill nothing now, each block
        of cells the first time a lookup meets it (:meth:`complete` fills the rest).
        """
        if not 0 <= shift <= 4:
            raise InputError(f"shift={shift} must be in 0..4")
        if not (np.isfinite(d_max) and d_max > 0):
            raise InputError(f"d_max={d_max} must be a positive number")
        if lazy:
            cells = 1 << (3 * (8 - shift))
            return cls(
                table=np.zeros(cells, dtype=np.float16),
                shift=shift,
                codes=np.zeros(cells, dtype=np.uint8),
                code_scale=255.0 / d_max,
                known=np.zeros(cells, dtype=bool),
                fill=lambda centres: distance(centres, colours),
            )
        n = 256 >> shift
        centres = np.arange(n, dtype=np.float32) * (1 << shift) + 0.5 * ((1 << shift) - 1)
        b, c = np.meshgrid(centres, centres, indexing="ij")
        plane = np.stack([b.ravel(), c.ravel()], axis=1)  # (n^2, 2): the last two channels
        table = np.empty((n, n * n), dtype=np.float16)
        codes = np.empty((n, n * n), dtype=np.uint8)
        scale = 255.0 / d_max
        for i, a in enumerate(centres):  # one slab of the cube at a time (bounded memory)
            slab = np.concatenate([np.full((plane.shape[0], 1), a, dtype=np.float32), plane], axis=1)
            d = distance(slab, colours)
            table[i] = d
            codes[i] = np.minimum(np.floor(d * scale), 255.0)
        return cls(table=table.ravel(), shift=shift, codes=codes.ravel(), code_scale=scale)

    def complete(self) -> FloorDistanceTable:
        """This table with every cell filled (``table`` and ``codes`` whole); returns ``self``."""
        if self.known is not None:
            step = 1 << 14  # a slab of cells at a time, as build() goes: bounded memory
            for start in range(0, self.known.size, step):
                self._ensure(np.arange(start, min(start + step, self.known.size)))
        return self

    def _ensure(self, idx: np.ndarray) -> None:
        """Fill the blocks of the cells ``idx`` (any shape, int) that are not filled yet."""
        known = self.known
        if known is None or self.fill is None:
            return
        met = np.take(known, idx)
        if met.all():  # after the first frames, nearly every frame
            return
        missing = idx[~met]
        bits = 8 - self.shift
        mask = (1 << bits) - 1
        q = np.stack([missing >> (2 * bits), (missing >> bits) & mask, missing & mask], axis=-1).astype(np.int64)
        origin = np.unique(q >> _BLOCK_BITS, axis=0)  # (B, 3) the blocks met, in block coordinates
        o = np.arange(1 << _BLOCK_BITS)
        offsets = np.stack(np.meshgrid(o, o, o, indexing="ij"), axis=-1).reshape(-1, 3)  # (512, 3)
        qc = ((origin[:, None, :] << _BLOCK_BITS) + offsets[None]).reshape(-1, 3)  # (B * 512, 3) cell coordinates
        cells = (qc[:, 0] << (2 * bits)) | (qc[:, 1] << bits) | qc[:, 2]
        centres = qc.astype(np.float32) * (1 << self.shift) + 0.5 * ((1 << self.shift) - 1)  # as build()'s
        d = self.fill(centres)
        self.table[cells] = d
        self.codes[cells] = np.minimum(np.floor(d * self.code_scale), 255.0)
        known[cells] = True

    def index(self, pixels: np.ndarray) -> np.ndarray:
        """Cell index (...,) int32 of uint8 colours of shape (..., 3)."""
        q = np.asarray(pixels, dtype=np.uint8) >> self.shift
        bits = 8 - self.shift
        return (q[..., 0].astype(np.int32) << (2 * bits)) | (q[..., 1].astype(np.int32) << bits) | q[..., 2]

    def index_packed(self, packed: np.ndarray) -> np.ndarray:
        """Cell index of colours packed four bytes to a uint32: channel k in byte k (little-endian).

        This is a 4-channel uint8 image viewed as ``'<u4'`` (the fourth byte is ignored); it
        avoids splitting the channels, which costs more than the arithmetic here.
        """
        v = np.asarray(packed, dtype="<u4")
        s, bits = self.shift, 8 - self.shift
        mask = (1 << bits) - 1
        idx = (v >> s) & mask
        idx <<= 2 * bits
        idx |= ((v >> (8 + s)) & mask) << bits
        idx |= (v >> (16 + s)) & mask
        return idx

    def lookup(self, pixels: np.ndarray) -> np.ndarray:
        """Distance of uint8 colours of shape (..., 3), same leading shape, float32."""
        idx = self.index(pixels)
        self._ensure(idx)
        return np.take(self.table, idx).astype(np.float32)

    def code_lookup_packed(self, packed: np.ndarray) -> np.ndarray:
        """uint8 distance codes of packed colours (see :meth:`index_packed`), same shape."""
        idx = self.index_packed(packed)
        self._ensure(idx)
        return np.take(self.codes, idx)

    def threshold_codes(self, sigma: np.ndarray | float) -> np.ndarray:
        """uint8 codes c with ``code >= c`` equivalent to ``distance >= sigma`` to one code step.

        Thresholds at or beyond the largest code saturate at 255.
        """
        c = np.ceil(np.asarray(sigma, dtype=float) * self.code_scale)
        if not np.isfinite(c).all():
            raise InputError("floor thresholds sigma must be finite")
        return np.clip(c, 0.0, 255.0).astype(np.uint8)
