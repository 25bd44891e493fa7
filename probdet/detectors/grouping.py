"""Grouping of moving boundary points into detections (paper Section 4.1: within 10 degrees)."""

from __future__ import annotations

import numpy as np

from probdet.detectors.base import Detection
from probdet.geometry import wrap_angle_rad

__all__ = ["group_points"]


def group_points(
    points_robot_m: np.ndarray, scores: np.ndarray, *, max_gap_rad: float, min_points: int = 1, max_gap_m: float = 0.0
) -> list[Detection]:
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
    gaps = np.empty(n)  # gap after each sorted point, the seam last
    gaps[:-1] = b[1:] - b[:-1]
    gaps[-1] = b[0] + 2.0 * np.pi - b[-1]
    linked = gaps <= max_gap_rad
    if max_gap_m > 0:
        ps = p[order]
        step = np.empty_like(ps)
        step[:-1] = ps[1:] - ps[:-1]
        step[-1] = ps[0] - ps[-1]
        linked |= np.hypot(step[:, 0], step[:, 1]) <= max_gap_m
    # a group starts where the link before a point is missing (for the first point: the seam);
    # rotate the sorted points so that a start comes first: groups are then contiguous runs
    starts = np.empty(n, dtype=bool)
    starts[0] = n == 1 or not linked[-1]
    starts[1:] = ~linked[:-1]
    first = int(np.argmax(starts))  # 0 when no point starts a group: one ring of points
    if first:
        order = np.concatenate([order[first:], order[:first]])
        starts = np.concatenate([starts[first:], starts[:first]])
    starts[0] = True
    at = np.flatnonzero(starts)
    counts = np.diff(at, append=n)
    bo = bearing[order]
    mean_b = wrap_angle_rad(np.arctan2(np.add.reduceat(np.sin(bo), at), np.add.reduceat(np.cos(bo), at)))
    near = np.minimum.reduceat(rng[order], at)
    best = np.maximum.reduceat(s[order], at)
    xs, ys = near * np.cos(mean_b), near * np.sin(mean_b)
    dets = [
        Detection(bearing_rad=float(mb), range_m=float(r), x_m=float(x), y_m=float(y), score=float(sc))
        for mb, r, x, y, sc, c in zip(mean_b, near, xs, ys, best, counts, strict=True)
        if c >= min_points
    ]
    return sorted(dets, key=lambda d: d.bearing_rad)
