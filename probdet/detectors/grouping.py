"""Grouping of moving boundary points into detections (paper Section 4.1: within 10 degrees)."""

from __future__ import annotations

from typing import Any

import numpy as np

from probdet.detectors.base import Detection
from probdet.geometry import wrap_angle_rad

__all__ = ["group_points", "group_points_labelled"]


def group_points(points_robot_m: np.ndarray, scores: np.ndarray, **kwargs: Any) -> list[Detection]:
    """The detections of :func:`group_points_labelled` (the same keywords), without the point labels."""
    return group_points_labelled(points_robot_m, scores, **kwargs)[0]


def _group_ids(linked: np.ndarray) -> np.ndarray:
    """Group (N,) of each point in bearing order from the links (N,) to the next (the last to the first)."""
    starts = ~np.roll(linked, 1)  # a point starts a group when the link before it is missing
    n_groups = max(int(np.count_nonzero(starts)), 1)
    return (np.cumsum(starts) - 1) % n_groups  # points before the first start close the last group


def _split_wide(ps: np.ndarray, dist: np.ndarray, linked: np.ndarray, max_extent_m: float) -> np.ndarray:
    """``linked`` (N,) with the longest link of every group wider than ``max_extent_m`` cut, until none is.

    ``ps`` (N, 2) are the points in bearing order [m], ``dist`` (N,) and ``linked`` (N,) the floor
    distance and the link from each to the next (the last to the first). A pass cuts one link in
    every wide group at once; a group wider than one person holds at least two people.
    """
    linked = linked.copy()
    n = ps.shape[0]
    span = np.hypot(ps[:, None, 0] - ps[None, :, 0], ps[:, None, 1] - ps[None, :, 1])  # (N, N) [m]
    for _ in range(n):
        gid = _group_ids(linked)
        n_groups = int(gid.max()) + 1
        row = np.where(gid[:, None] == gid[None, :], span, 0.0).max(axis=1)
        extent = np.zeros(n_groups)
        np.maximum.at(extent, gid, row)
        cut = linked & (extent[gid] > max_extent_m)  # links inside a wide group
        if not cut.any():
            break
        k = np.flatnonzero(cut)
        k = k[np.lexsort((dist[k], gid[k]))]  # by group, the longest link last
        last = np.ones(k.size, dtype=bool)
        last[:-1] = gid[k][1:] != gid[k][:-1]
        linked[k[last]] = False
    return linked


def group_points_labelled(
    points_robot_m: np.ndarray,
    scores: np.ndarray,
    *,
    max_gap_rad: float,
    min_points: int = 1,
    max_gap_m: float = 0.0,
    max_link_m: float = 0.0,
    max_extent_m: float = 0.0,
    contact_m: float = 0.0,
    flank_reach_m: float = 0.0,
    flank_m: float = 0.5,
) -> tuple[list[Detection], np.ndarray]:
    """Single-linkage grouping of moving points by bearing around the robot origin.

    Points whose bearings are within ``max_gap_rad`` of their neighbour in bearing join one
    group (chains across the -180/180 degree seam too); with ``max_gap_m > 0`` neighbours also
    join when their floor points are at most that far apart (one person seen close, whose two
    legs are more than ``max_gap_rad`` apart in bearing). A group's bearing is the circular mean of its
    points' bearings, its range that of its nearest point, its foot point ``range * (cos, sin)``
    of the bearing, and its score the largest point score.

    Options for a person's footprint (measured on the randomised scenes: none helps, all off by
    default; docs/probabilistic.md "Grouping at movers"). With ``max_link_m > 0`` two neighbours in
    bearing join only when their floor points are also at most that far apart (a person and the
    farther background on the next rays, or two people side by side, are then separate groups).
    With ``max_extent_m > 0`` a group wider than that on the floor (more than one person's stride)
    is cut at its longest link until none is. With ``contact_m > 0`` a group's bearing is the
    circular mean of its contact only: the points at most ``contact_m`` farther than its nearest
    point (the background beside a person lies farther along the rays). With ``flank_reach_m > 0``
    a group is dropped when one of its points lies within ``flank_reach_m`` across the line of
    sight (bearing difference times the nearer range) of a point of another group whose contact is
    more than ``flank_m`` nearer: the boundary beside a nearer moving person (its arms and body,
    wider than its legs, or the background they cover and uncover), not a mover itself.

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
    max_gap_m : float
        Neighbours in bearing this close on the floor also join [m]; 0: off.
    max_link_m : float
        Neighbours farther apart than this on the floor never join [m]; 0: off.
    max_extent_m : float
        A group wider than this on the floor is split at its longest link, until none is [m]; 0: off.
    contact_m : float
        Depth band behind a group's nearest point that gives its bearing [m]; 0: all its points.
    flank_reach_m : float
        Reach of a nearer group's points across the line of sight over a farther group [m]; 0: off.
    flank_m : float
        How much nearer that group's contact must be [m].

    Returns
    -------
    list of Detection
        Sorted by bearing.
    ndarray of int, shape (N,)
        Each point's detection in that list, -1 where its group was dropped.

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
        return [], np.zeros(0, dtype=int)
    bearing = np.arctan2(p[:, 1], p[:, 0])
    rng = np.hypot(p[:, 0], p[:, 1])
    order = np.argsort(bearing)
    b = bearing[order]
    gaps = np.empty(n)  # gap after each sorted point, the seam last
    gaps[:-1] = b[1:] - b[:-1]
    gaps[-1] = b[0] + 2.0 * np.pi - b[-1]
    linked = gaps <= max_gap_rad
    if max_gap_m > 0 or max_link_m > 0 or max_extent_m > 0:
        ps = p[order]
        step = np.empty_like(ps)
        step[:-1] = ps[1:] - ps[:-1]
        step[-1] = ps[0] - ps[-1]
        dist = np.hypot(step[:, 0], step[:, 1])  # floor distance to the next point in bearing [m]
        if max_gap_m > 0:
            linked |= dist <= max_gap_m
        if max_link_m > 0:
            linked &= dist <= max_link_m
        if max_extent_m > 0 and n > 1:
            linked = _split_wide(ps, dist, linked, max_extent_m)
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
    near = np.minimum.reduceat(rng[order], at)
    weight = np.ones(n)
    if contact_m > 0:  # only the contact: the points within contact_m of the group's nearest one
        weight = (rng[order] <= np.repeat(near, counts) + contact_m).astype(float)
    mean_b = wrap_angle_rad(
        np.arctan2(np.add.reduceat(weight * np.sin(bo), at), np.add.reduceat(weight * np.cos(bo), at))
    )
    best = np.maximum.reduceat(s[order], at)
    keep = counts >= min_points
    gid = np.repeat(np.arange(at.size), counts)  # group of each point, in the rotated order
    if flank_reach_m > 0 and at.size > 1:
        apart = np.abs(wrap_angle_rad(bo[:, None] - bo[None, :])) * near[gid][None, :] <= flank_reach_m
        nearer = near[gid][None, :] < near[gid][:, None] - flank_m  # (i, j): j's group is nearer than i's
        behind = np.zeros(at.size, dtype=bool)
        np.logical_or.at(behind, gid, (apart & nearer).any(1))
        keep &= ~behind
    xs, ys = near * np.cos(mean_b), near * np.sin(mean_b)
    kept = np.flatnonzero(keep)
    kept = kept[np.argsort(mean_b[kept], kind="stable")]
    dets = [
        Detection(
            bearing_rad=float(mean_b[q]),
            range_m=float(near[q]),
            x_m=float(xs[q]),
            y_m=float(ys[q]),
            score=float(best[q]),
        )
        for q in kept
    ]
    to_det = np.full(at.size, -1)
    to_det[kept] = np.arange(kept.size)
    labels = np.empty(n, dtype=int)
    labels[order] = to_det[gid]
    return dets, labels
