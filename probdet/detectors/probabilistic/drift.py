"""A longer-baseline test of the static model: the sum of a track's static innovations over its history.

The IMM judges a track one frame at a time: each frame's likelihood of the static model against the
moving one. A slow or radial mover far away moves by less than one sigma of the static model's
one-step prediction per frame (at 30 frames/s a person walking 0.5 m/s along the line of sight at
2.5 m moves about 0.1 px a frame, where a pixel is 0.1 m of floor and the static prediction's spread
is 0.07-0.2 px); every frame the static model fits within a sigma, and the moving model, whose
velocity and acceleration spread its prediction wider, pays about as much for that spread as it
gains. The static model's random walk (the tracker's drift, the motion-proportional error) follows
the drift indefinitely. What such a track shows is not a large innovation but innovations of the
same sign frame after frame.

Under the static model the innovations ``y_k`` of a consistent Kalman filter are white with
covariances ``S_k``. A constant drift gives innovations of about the same mean ``b`` every frame;
the generalised likelihood-ratio test of such a mean against none is

    T = u^T C^-1 u,   u = sum S_k^-1 y_k,   C = sum S_k^-1,

chi-square with 2 degrees of freedom under the static model (``u`` has covariance ``C``). Each
frame is weighted by its own precision, so a new track's first innovation, which its prior (where
along the ray the scan found it) dominates, counts for little. The errors the static model's noise
holds for are not all white: the tracker's error on a displacement and the calibration's (the
motion-proportional term, a fraction ``motion_jitter`` of each step's predicted image motion ``du``)
and a window's slide along its edge (``edge_slide``) are systematic over a window of frames, so they
enter ``C`` fully correlated: a signed error ``b_k`` as the outer product of ``sum S_k^-1 b_k``, an
error of ``j_k = motion_jitter |du_k|`` pixels in any direction as ``M M^T``, ``M = sum j_k S_k^-1
J_k^-1``. Without ``centre_motion`` the tracker's reading of a window's gradient-weighted centroid
(docs/probabilistic.md "Turning") can put that error in any direction; with it, only along the
motion (signed). With ``drift_radial`` only the component along the line of sight is tested
(chi-square with 1): a turn moves every static point across its line of sight, and the tracker's
errors on that motion are systematic there, while a person walking towards or away from the robot
moves along it.

The sums forget with the time constant ``drift_tau_s`` (a person keeps a velocity for about a
second) and are carried in the robot frame, rotated with each odometry step like the track's
state; a track born this frame that continues an old one (the measured track nearest it in the
gate, as the IMM's evidence is passed on) continues its sums. A track is called moving when ``T``
reaches the chi-square quantile of ``drift_confidence`` after at least ``drift_min_s`` of history.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from probdet.mat2 import inv2, mahalanobis2, outer2

__all__ = ["DriftSums", "empty_drift", "drift_step"]


@dataclass(frozen=True, slots=True)
class DriftSums:
    """The forgetting sums of every slot of the track bank, C of them (robot frame)."""

    u: np.ndarray  # (C, 2) sum of the static model's precision-weighted innovations S^-1 y [1/m]
    info: np.ndarray  # (C, 2, 2) sum of the precisions S^-1 [1/m^2]
    bias: np.ndarray  # (C, 2) sum of S^-1 b of the signed systematic errors b the static model allows [1/m]
    jitter: np.ndarray  # (C, 2, 2) sum of j S^-1 J^-1 of the errors of j px in any direction it allows [1/m]
    time_s: np.ndarray  # (C,) time the sums cover [s]
    ids: np.ndarray  # (C,) int64: the track id the row belongs to (-1: none); another id restarts it


def empty_drift(capacity: int) -> DriftSums:
    """Rows for ``capacity`` slots, none belonging to a track."""
    v, m = np.zeros((capacity, 2)), np.zeros((capacity, 2, 2))
    return DriftSums(v, m, v.copy(), m.copy(), np.zeros(capacity), np.full(capacity, -1, dtype=np.int64))


def drift_step(
    sums: DriftSums,
    live: np.ndarray,
    ids: np.ndarray,
    y: np.ndarray,
    S: np.ndarray,
    ok: np.ndarray,
    *,
    bias_m: np.ndarray,
    jitter_px: np.ndarray,
    Jinv: np.ndarray,
    rotation: np.ndarray,
    dt: float,
    tau_s: float,
    los: np.ndarray | None = None,
) -> tuple[DriftSums, np.ndarray, np.ndarray]:
    """One frame of the sums of the live slots, and their test statistics.

    Parameters
    ----------
    sums : DriftSums
        All C slots, as they stood after the previous frame.
    live : ndarray, shape (L,)
        The live slots this frame; ``ids`` (L,) their track ids (a slot whose id changed starts afresh).
    y : ndarray, shape (L, 2)
        The static model's innovations [m] (ignored where not ``ok`` (L,), not measured this frame:
        their sums are only rotated and forgotten).
    S : ndarray, shape (L, 2, 2)
        Their covariances [m^2].
    bias_m : ndarray, shape (L, 2)
        This step's signed systematic error the static model allows (the edge slide; with the
        window's centroid term taken out, also the motion-proportional error) [m].
    jitter_px : ndarray, shape (L,)
        This step's error it allows in any direction, ``motion_jitter |du|`` [px].
    Jinv : ndarray, shape (L, 2, 2)
        The inverse mirror Jacobian at each point [m/px].
    rotation : ndarray, shape (2, 2)
        The odometry step's rotation of robot-frame vectors (eq. 12's ``R``).
    dt, tau_s : float
        The step and the time constant of the forgetting [s].
    los : ndarray, shape (L, 2), optional
        Unit lines of sight: test only the component along them (1 dof).

    Returns
    -------
    sums : DriftSums
        The updated rows (all C slots; others unchanged).
    T : ndarray, shape (L,)
        The test statistic [1] (0 where nothing is summed yet).
    time_s : ndarray, shape (L,)
        The time the sums of each live slot cover [s].
    """
    fresh = sums.ids[live] != ids
    lam = float(np.exp(-dt / tau_s))
    m = ok & np.all(np.isfinite(y), axis=1) & (np.linalg.det(S) > 0)
    keep = np.where(fresh, 0.0, lam)
    W = np.zeros_like(S)
    W[m] = inv2(S[m])  # each frame's precision
    Wy = (W @ np.where(m[:, None], y, 0.0)[:, :, None])[:, :, 0]
    Wb = (W @ bias_m[:, :, None])[:, :, 0]
    u = keep[:, None] * (sums.u[live] @ rotation.T) + Wy
    info = (keep * keep)[:, None, None] * (rotation @ sums.info[live] @ rotation.T) + W
    bias = keep[:, None] * (sums.bias[live] @ rotation.T) + Wb
    jit = keep[:, None, None] * (rotation @ sums.jitter[live]) + jitter_px[:, None, None] * (W @ Jinv)
    t = np.where(fresh, 0.0, sums.time_s[live]) + np.where(m, dt, 0.0)
    total = info + outer2(bias) + jit @ jit.transpose(0, 2, 1)
    T = np.zeros(live.size)
    if los is None:
        has = np.linalg.det(info) > 0
        if has.any():
            T[has] = mahalanobis2(total[has], u[has])
    else:
        var = np.einsum("ni,nij,nj->n", los, total, los)
        has = var > 0
        T[has] = np.einsum("ni,ni->n", los[has], u[has]) ** 2 / var[has]
    out = [a.copy() for a in (sums.u, sums.info, sums.bias, sums.jitter, sums.time_s, sums.ids)]
    for a, v in zip(out, (u, info, bias, jit, t, ids), strict=True):
        a[live] = v
    return DriftSums(*out), T, t
