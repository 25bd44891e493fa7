"""Compiled twin of the global gain of ``gain.py``: one loop over the sampled pixels.

It takes and returns what ``gain._median_gain_numpy`` does (see :mod:`probdet._jit`).
"""

from __future__ import annotations

import numpy as np

from probdet._jit import jit

__all__ = ["median_gain"]


@jit
def median_gain(prev, cur, sample, min_level, min_count):  # pragma: no cover - compiled
    """Median of ``cur / prev`` over the flat pixel indices ``sample`` (K,) where ``prev >= min_level``
    (images uint8, any shape); NaN when fewer than ``min_count`` pixels qualify."""
    a = prev.ravel()
    b = cur.ravel()
    ratio = np.empty(sample.shape[0])
    k = 0
    for i in range(sample.shape[0]):
        g0 = float(a[sample[i]])
        if g0 >= min_level:
            ratio[k] = float(b[sample[i]]) / g0
            k += 1
    if k < min_count:
        return np.nan
    return np.median(ratio[:k])
