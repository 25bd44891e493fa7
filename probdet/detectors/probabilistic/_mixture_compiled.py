"""Compiled twin of the depth-mixture variance of ``mixture.py``: one loop over the windows and their rays.

It takes and returns what ``mixture._mixture_variance_numpy`` does (see :mod:`probdet._jit`).
"""

from __future__ import annotations

import numpy as np

from probdet._jit import jit

__all__ = ["mixture_variance"]


@jit
def mixture_variance(rho, k0, reach, r_own, d_own, usable, has, r_c, d_c):  # pragma: no cover - compiled
    """Mean (N,) [px^2] over each window's rays of the squared across-ray parallax of the nearer contacts."""
    n = rho.shape[0]
    n_rays = r_c.shape[0]
    out = np.zeros(n)
    two_pi = 2.0 * np.pi
    for i in range(n):
        if not usable[i]:
            continue
        limit = r_own[i] * (1.0 - 1e-9)
        acc = 0.0
        for o in range(-reach[i], reach[i] + 1):
            k = (k0[i] + o) % n_rays
            if has[k] and r_c[k] < limit:
                d = d_c[k] - d_own[i] + np.pi
                d = d - two_pi * np.floor(d / two_pi) - np.pi
                e = rho[i] * d
                acc += e * e
        out[i] = acc / (2 * reach[i] + 1)
    return out
