"""Moving-people detection scores, paper eq. 15, exactly as FORMATS.md defines them."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from probdet.geometry import wrap_angle_rad

__all__ = ["DetectionScore", "score_detections", "prf"]


@dataclass(frozen=True, slots=True)
class DetectionScore:
    """N_A, N_O, N_C and R, P, F of eq. 15 (NaN where a ratio has a zero denominator).

    ``projected_range_m`` (N_A,) and ``projected_hit`` (N_A,) give, for each (frame, projected
    object) pair, the object's distance from the mirror axis and whether a detection matched it,
    for recall-against-range plots. For loss accounting, ``projected_row`` (N_A,) gives those
    pairs' ground-truth row indices and ``det_matched_row`` (K,), for each detection in the order
    given, the ground-truth row it was matched to (-1: none; matched to an unprojected object: ignored).
    """

    N_A: int
    N_O: int
    N_C: int
    R: float
    P: float
    F: float
    projected_range_m: np.ndarray
    projected_hit: np.ndarray
    projected_row: np.ndarray | None = None
    det_matched_row: np.ndarray | None = None

    def as_dict(self) -> dict[str, float | int | None]:
        """Plain mapping (NaN as None, for JSON)."""

        def clean(v: float) -> float | None:
            return None if math.isnan(v) else round(v, 6)

        return {
            "N_A": self.N_A,
            "N_O": self.N_O,
            "N_C": self.N_C,
            "R": clean(self.R),
            "P": clean(self.P),
            "F": clean(self.F),
        }


def prf(N_A: int, N_O: int, N_C: int) -> tuple[float, float, float]:
    """R = N_C / N_A, P = N_C / N_O, F = 2 R P / (R + P) (eq. 15); NaN where undefined.

    Examples
    --------
    >>> [round(v, 2) for v in prf(18, 22, 17)]   # the paper's Table 2, "Ours"
    [0.94, 0.77, 0.85]
    """
    R = N_C / N_A if N_A else math.nan
    P = N_C / N_O if N_O else math.nan
    F = 2 * R * P / (R + P) if (N_A and N_O and R + P > 0) else (0.0 if (N_A and N_O) else math.nan)
    return R, P, F


def score_detections(
    *,
    gt_frame: np.ndarray,
    gt_moving: np.ndarray,
    gt_x_m: np.ndarray,
    gt_y_m: np.ndarray,
    det_frame: np.ndarray,
    det_bearing_rad: np.ndarray,
    ring_m: tuple[float, float],
    mount_m: tuple[float, float] = (0.0, 0.0),
    max_range_m: float = 5.0,
    match_deg: float = 10.0,
) -> DetectionScore:
    """Score detections against ground truth (FORMATS.md "Scoring moving-people detection").

    An object is *visible* in a frame when it is moving and its centre's distance from the mirror
    axis lies in the floor ring ``ring_m`` (inner, outer) [m] that the usable annulus sees; it is
    *projected* when visible and at most ``max_range_m`` from the mirror axis. Detections and
    visible objects of the same frame within ``match_deg`` in bearing (from the robot origin) are
    matched one-to-one, greedily, smallest bearing error first. A detection matched to a visible
    but not projected object is ignored.

    Parameters
    ----------
    gt_frame, gt_moving, gt_x_m, gt_y_m : ndarray, shape (M,)
        Ground truth rows: frame, moving flag, centre in the robot frame [m].
    det_frame, det_bearing_rad : ndarray, shape (K,)
        Detections: frame, bearing [rad].
    ring_m : (float, float)
    mount_m : (float, float)
        Mirror axis in the robot frame [m].
    """
    gt_frame = np.asarray(gt_frame, dtype=np.int64)
    det_frame = np.asarray(det_frame, dtype=np.int64)
    dist = np.hypot(np.asarray(gt_x_m) - mount_m[0], np.asarray(gt_y_m) - mount_m[1])
    visible = np.asarray(gt_moving, dtype=bool) & (dist >= ring_m[0]) & (dist <= ring_m[1])
    projected = visible & (dist <= max_range_m)
    vis_idx = np.flatnonzero(visible)
    gt_bearing = np.arctan2(np.asarray(gt_y_m)[vis_idx], np.asarray(gt_x_m)[vis_idx])
    # all (detection, visible object) pairs of the same frame within match_deg
    order_d = np.argsort(det_frame, kind="stable")
    fd = det_frame[order_d]
    lo = np.searchsorted(fd, gt_frame[vis_idx], side="left")
    hi = np.searchsorted(fd, gt_frame[vis_idx], side="right")
    counts = hi - lo
    obj_rep = np.repeat(np.arange(len(vis_idx)), counts)
    det_rep = order_d[
        np.concatenate([np.arange(a, b) for a, b in zip(lo, hi, strict=True)])
        if len(vis_idx)
        else np.zeros(0, dtype=np.int64)
    ].astype(np.int64)
    err = np.abs(wrap_angle_rad(np.asarray(det_bearing_rad)[det_rep] - gt_bearing[obj_rep]))
    close = err <= np.radians(match_deg)
    obj_rep, det_rep, err = obj_rep[close], det_rep[close], err[close]
    pick = np.lexsort((obj_rep, det_rep, err))  # smallest error first, ties deterministic
    det_used = np.zeros(len(det_frame), dtype=bool)
    obj_used = np.zeros(len(vis_idx), dtype=bool)
    det_match = np.full(len(det_frame), -1)
    for k in pick:  # greedy one-to-one matching over candidate pairs (scoring, not a frame loop)
        d, o = det_rep[k], obj_rep[k]
        if not det_used[d] and not obj_used[o]:
            det_used[d] = obj_used[o] = True
            det_match[d] = vis_idx[o]
    matched = det_match >= 0
    ignored = np.zeros(len(det_frame), dtype=bool)  # (no ground truth at all: nothing to index)
    ignored[matched] = ~projected[det_match[matched]]
    N_A = int(projected.sum())
    N_O = int(len(det_frame) - ignored.sum())
    N_C = int((matched & ~ignored).sum())
    hit = np.zeros(len(gt_frame), dtype=bool)
    hit[det_match[matched & ~ignored]] = True
    R, P, F = prf(N_A, N_O, N_C)
    return DetectionScore(
        N_A=N_A,
        N_O=N_O,
        N_C=N_C,
        R=R,
        P=P,
        F=F,
        projected_range_m=dist[projected],
        projected_hit=hit[projected],
        projected_row=np.flatnonzero(projected),
        det_matched_row=det_match,
    )
