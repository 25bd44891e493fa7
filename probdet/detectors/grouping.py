"""Grouping of moving boundary points into detections (paper Section 4.1: within 10 degrees)."""

from __future__ import annotations

import numpy as np

from probdet.detectors.base import Detection
from probdet.geometry import wrap_angle_rad

__all__ = ["group_points"]


def group_points(points_robot_m: np.ndarray, scores: np.ndarray, *, max_gap_rad: float,
                 min_points: int = 1, max_gap_m: float = 0.0) -> list[Detection]:
    """Single-linkage grouping of moving points by bearing around the robot origin.

    Points whose bearings are within ``max_gap_rad`` of their neighbour in bearing join one
    group (chains across the -180/180 degree seam too); with ``max_gap_m > 0`` neighbours also
    join when their floor points are at most that far apart (one person seen close, whose two
    legs are more than ``max_gap_rad`` apart in bearing). A group's bearing is the circular mean of its
    points' bearings, its range that of its nearest point, its foot point ``range * (cos, sin)``
    of the bearing, and its score the largest point score.

    Parameters
    ----------
    points_robot_m : ndarray, shape (N, 2)
        Moving points on the floor, robot frame [m].
    scores : ndarray, shape (N,)
        Per-point score in [0, 1].
    max_gap_rad : float
        Largest bearing gap inside a group [rad] (paper: 10 degrees).
    min_points : int
        Groups with fewer points are dropped.

    Returns
    -------
    list of Detection
        Sorted by bearing.

    Examples
    --------
    >>> pts = np.array([[1.0, 0.0], [1.0, 0.1], [0.0, 2.0]])
    >>> [round(np.degrees(d.bearing_rad)) for d in group_points(pts, np.ones(3), max_gap_rad=np.radians(10))]
    [3, 90]
    """
    p = np.asarray(points_robot_m, dtype=float)
    s = np.asarray(scores, dtype=float)
    n = p.shape[0]
    if n == 0:
        return []
    bearing = np.arctan2(p[:, 1], p[:, 0])
    rng = np.hypot(p[:, 0], p[:, 1])
    order = np.argsort(bearing)
    b = bearing[order]
    gaps = np.diff(np.concatenate([b, b[:1] + 2.0 * np.pi]))  # gap after each point, seam last
    linked = gaps <= max_gap_rad
    if max_gap_m > 0:
        ps = p[order]
        linked |= np.linalg.norm(np.roll(ps, -1, axis=0) - ps, axis=1) <= max_gap_m
    if n == 1:
        linked[:] = False
    # a group starts where the link before a point is missing (for the first point: the seam)
    starts = ~np.roll(linked, 1)
    label_sorted = np.cumsum(starts) - 1  # -1: points before the first start chain over the seam
    label_sorted[label_sorted < 0] = max(int(label_sorted.max()), 0)
    lab = np.empty(n, dtype=int)
    lab[order] = label_sorted
    uniq, inv, counts = np.unique(lab, return_inverse=True, return_counts=True)
    k = len(uniq)
    sin_sum = np.bincount(inv, weights=np.sin(bearing), minlength=k)
    cos_sum = np.bincount(inv, weights=np.cos(bearing), minlength=k)
    mean_b = wrap_angle_rad(np.arctan2(sin_sum, cos_sum))
    near = np.full(k, np.inf)
    np.minimum.at(near, inv, rng)
    best = np.zeros(k)
    np.maximum.at(best, inv, s)
    dets = [Detection(bearing_rad=float(mean_b[g]), range_m=float(near[g]),
                      x_m=float(near[g] * np.cos(mean_b[g])), y_m=float(near[g] * np.sin(mean_b[g])),
                      score=float(best[g]))
            for g in range(k) if counts[g] >= min_points]
    return sorted(dets, key=lambda d: d.bearing_rad)
