"""Compiled twin of the donor search of ``tracks.py``: one loop over new points and donor tracks.

The wrapper takes and returns what ``tracks._nearest_donor_numpy`` does (see :mod:`probdet._jit`).
"""

from __future__ import annotations

import numpy as np

from probdet._jit import jit

__all__ = ["nearest_donor"]


@jit
def nearest_donor_into(z, Rz, x, P, mu, donors, j_out, d2_out):  # pragma: no cover - compiled
    """For each point ``z`` (n, 2) with covariance ``Rz`` (n, 2, 2), the donor track of least
    ``(z - d)^T (Rz + C_d)^-1 (z - d)``, ``d`` and ``C_d`` the model-probability-weighted position
    and position covariance of track ``donors[k]`` (D,) of the two-model states ``x`` (S, 2, 4),
    ``P`` (S, 2, 4, 4), ``mu`` (S, 2): its position k in ``donors`` in ``j_out`` (n,) and that
    distance in ``d2_out`` (n,) (-1 and inf when there is no donor or every sum is singular)."""
    D = donors.shape[0]
    dpos = np.empty((D, 2))
    dcov = np.empty((D, 3))
    for k in range(D):
        s = donors[k]
        w0, w1 = mu[s, 0], mu[s, 1]
        dpos[k, 0] = w0 * x[s, 0, 0] + w1 * x[s, 1, 0]
        dpos[k, 1] = w0 * x[s, 0, 1] + w1 * x[s, 1, 1]
        dcov[k, 0] = w0 * P[s, 0, 0, 0] + w1 * P[s, 1, 0, 0]
        dcov[k, 1] = w0 * P[s, 0, 0, 1] + w1 * P[s, 1, 0, 1]
        dcov[k, 2] = w0 * P[s, 0, 1, 1] + w1 * P[s, 1, 1, 1]
    for i in range(z.shape[0]):
        best = np.inf
        arg = -1
        for j in range(D):
            a = z[i, 0] - dpos[j, 0]
            b = z[i, 1] - dpos[j, 1]
            s00 = Rz[i, 0, 0] + dcov[j, 0]
            s01 = Rz[i, 0, 1] + dcov[j, 1]
            s11 = Rz[i, 1, 1] + dcov[j, 2]
            det = s00 * s11 - s01 * s01
            if det > 0.0:
                d2 = (s11 * a * a - 2.0 * s01 * a * b + s00 * b * b) / det
                if d2 < best:
                    best = d2
                    arg = j
        j_out[i] = arg
        d2_out[i] = best


def nearest_donor(
    z: np.ndarray, Rz: np.ndarray, x: np.ndarray, P: np.ndarray, mu: np.ndarray, donors: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Index into ``donors`` (n,) of each point's nearest donor and its squared Mahalanobis distance (n,)."""
    n = z.shape[0]
    j, d2 = np.empty(n, dtype=np.intp), np.empty(n)
    nearest_donor_into(z, Rz, x, P, mu, donors, j, d2)
    return j, d2
