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
covariances ``S_k``, so their sum over a window has covariance ``sum S_k``. A constant drift ``v``
gives innovations of about ``v / K`` every frame (``K`` the filter's gain), whose sum grows with the
number of frames while its spread grows with its square root. The errors the static model's noise
holds for are not all white: the tracker's error on a displacement and the calibration's (the
motion-proportional term, a fraction ``motion_jitter`` of each step's predicted image motion ``du``,
in any direction) and a window's slide along its edge (``edge_slide``, along the edge) are
systematic over a window of frames, so they enter the sum's covariance fully correlated: the
motion-proportional one as ``j^2 J^-1 J^-T`` with ``j = sum motion_jitter |du_k|`` [px], the slide as
the outer product of its summed signed floor vectors ``b``. The test statistic is

    T = s^T (sum S_k + j^2 J^-1 J^-T + b b^T)^-1 s,   s = sum y_k,

chi-square with 2 degrees of freedom under the static model, or with ``drift_radial`` its component
along the line of sight alone, chi-square with 1: a turn moves every static point across its line of
sight, and the tracker's errors on that motion (its lag, the odometry's rotation scale) are
systematic there, while a person walking towards or away from the robot moves along it. The sums forget with the time constant
``drift_tau_s`` (a person keeps a velocity for about a second) and are carried in the robot frame,
rotated with each odometry step like the track's state. A track is called moving when ``T`` reaches
the chi-square quantile of ``drift_confidence`` after at least ``drift_min_s`` of history.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from probdet.mat2 import mahalanobis2, outer2, sandwich2_t

__all__ = ["DriftSums", "empty_drift", "drift_step"]


@dataclass(frozen=True, slots=True)
class DriftSums:
    """The forgetting sums of every slot of the track bank, C of them."""

    s: np.ndarray  # (C, 2) sum of the static model's innovations, robot frame [m]
    cov: np.ndarray  # (C, 2, 2) sum of their covariances [m^2]
    bias: np.ndarray  # (C, 2) sum of the edge slides the static model allows, signed [m]
    jitter_px: np.ndarray  # (C,) sum of the motion-proportional errors it allows, in any direction [px]
    time_s: np.ndarray  # (C,) time the sums cover [s]
    ids: np.ndarray  # (C,) int64: the track id the row belongs to (-1: none); another id restarts it


def empty_drift(capacity: int) -> DriftSums:
    """Rows for ``capacity`` slots, none belonging to a track."""
    z = np.zeros(capacity)
    return DriftSums(np.zeros((capacity, 2)), np.zeros((capacity, 2, 2)), np.zeros((capacity, 2)), z, z.copy(),
                     np.full(capacity, -1, dtype=np.int64))  # fmt: skip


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
        This step's motion-proportional error it allows, ``motion_jitter |du|`` [px].
    Jinv : ndarray, shape (L, 2, 2)
        The inverse mirror Jacobian at each point [m/px].
    rotation : ndarray, shape (2, 2)
        The odometry step's rotation of robot-frame vectors (eq. 12's ``R``).
    dt, tau_s : float
        The step and the time constant of the forgetting [s].
    los : ndarray, shape (L, 2), optional
        Unit lines of sight: test only the sums' component along them (1 dof).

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
    m = ok & np.all(np.isfinite(y), axis=1)
    keep = np.where(fresh, 0.0, lam)
    s = keep[:, None] * (sums.s[live] @ rotation.T) + np.where(m[:, None], y, 0.0)
    cov = (keep * keep)[:, None, None] * (rotation @ sums.cov[live] @ rotation.T) + np.where(m[:, None, None], S, 0.0)
    bias = keep[:, None] * (sums.bias[live] @ rotation.T) + np.where(m[:, None], bias_m, 0.0)
    jit = keep * sums.jitter_px[live] + np.where(m, jitter_px, 0.0)
    t = np.where(fresh, 0.0, sums.time_s[live]) + np.where(m, dt, 0.0)
    total = cov + (jit * jit)[:, None, None] * sandwich2_t(Jinv) + outer2(bias)
    T = np.zeros(live.size)
    if los is None:
        has = np.linalg.det(total) > 0
        if has.any():
            T[has] = mahalanobis2(total[has], s[has])
    else:
        var = np.einsum("ni,nij,nj->n", los, total, los)
        has = var > 0
        T[has] = np.einsum("ni,ni->n", los[has], s[has]) ** 2 / var[has]
    out = [a.copy() for a in (sums.s, sums.cov, sums.bias, sums.jitter_px, sums.time_s, sums.ids)]
    for a, v in zip(out, (s, cov, bias, jit, t, ids), strict=True):
        a[live] = v
    return DriftSums(*out), T, t
