"""Whether the mirror sees a mover's floor contact: a line-of-sight trace over the scene's solids.

Used only by the experiments' loss accounting (experiments/detection_losses.py); nothing here is
written into a sequence directory, so no detector can read it. A floor-boundary detector can only
find a mover whose floor contact (the foot of a leg, a robot's bumper) it sees: the segment from
the mirror's single viewpoint (the focus, ``camera.h`` above the floor on the mirror axis) to the
contact must pass no other solid, and the contact must image inside the usable annulus (outside
the robot's own body, below the rim). The trace is analytic (segment against vertical cylinder
and rotated box), a route independent of the renderer's per-pixel rays
(:mod:`probdet.sim.truth_boundary`), so each can check the other.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from probdet.camera import HyperbolicMirror
from probdet.sim.scene import Box, Cylinder, Primitive, Scene

__all__ = ["ContactView", "CAUSES", "first_blocker", "contact_points", "mover_contact_view"]

CAUSES = ("seen", "annulus", "static", "mover", "self")
_ARC_RAD = (-1.2, -0.6, 0.0, 0.6, 1.2)  # samples on the near half of a contact circle, from its nearest point
_END = 1.0 - 1e-6  # a segment ends just short of its sample (which lies on its own solid's surface)


@dataclass(frozen=True, slots=True)
class ContactView:
    """How much of one mover's floor contact the mirror sees.

    ``n_samples`` contact samples were traced, ``n_seen`` of them are seen; ``cause`` is ``seen``
    when any is, else the commonest reason among the rest: ``annulus`` (images inside the robot's
    body or beyond the rim), ``static`` (a static object's solid cuts the line of sight), ``mover``
    (another mover's) or ``self`` (the mover's own other leg or body).
    """

    n_samples: int
    n_seen: int
    cause: str


def _cylinder_span(a: np.ndarray, d: np.ndarray, prim: Cylinder) -> tuple[np.ndarray, np.ndarray]:
    """Parameter interval (lo, hi), each (K,), of segments ``a + s d`` inside ``prim`` (empty: lo >= hi)."""
    px, py = a[:, 0] - prim.x, a[:, 1] - prim.y
    qa = d[:, 0] ** 2 + d[:, 1] ** 2
    qb = 2.0 * (px * d[:, 0] + py * d[:, 1])
    qc = px**2 + py**2 - prim.radius**2
    disc = qb**2 - 4.0 * qa * qc
    root = np.sqrt(np.maximum(disc, 0.0))
    with np.errstate(divide="ignore", invalid="ignore"):
        s1 = np.where(qa > 0, (-qb - root) / (2.0 * qa), np.where(qc <= 0, -np.inf, np.inf))
        s2 = np.where(qa > 0, (-qb + root) / (2.0 * qa), np.where(qc <= 0, np.inf, -np.inf))
    s1 = np.where(disc < 0, np.inf, s1)
    s2 = np.where(disc < 0, -np.inf, s2)
    z_lo, z_hi = _slab(a[:, 2], d[:, 2], prim.z0, prim.z1)
    return np.maximum(s1, z_lo), np.minimum(s2, z_hi)


def _slab(a: np.ndarray, d: np.ndarray, lo: float, hi: float) -> tuple[np.ndarray, np.ndarray]:
    """Parameter interval (K,), (K,) where ``a + s d`` lies in [lo, hi] along one axis."""
    with np.errstate(divide="ignore", invalid="ignore"):
        t1, t2 = (lo - a) / d, (hi - a) / d
    inside = (a >= lo) & (a <= hi)
    flat = d == 0
    s_lo = np.where(flat, np.where(inside, -np.inf, np.inf), np.minimum(t1, t2))
    s_hi = np.where(flat, np.where(inside, np.inf, -np.inf), np.maximum(t1, t2))
    return s_lo, s_hi


def _box_span(a: np.ndarray, d: np.ndarray, prim: Box) -> tuple[np.ndarray, np.ndarray]:
    """Parameter interval (lo, hi), each (K,), of segments ``a + s d`` inside the rotated box ``prim``."""
    c, s = math.cos(prim.yaw), math.sin(prim.yaw)
    ax, ay = a[:, 0] - prim.x, a[:, 1] - prim.y
    lx, ly = c * ax + s * ay, -s * ax + c * ay  # into the box's own axes
    dx, dy = c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]
    x_lo, x_hi = _slab(lx, dx, -prim.half_x, prim.half_x)
    y_lo, y_hi = _slab(ly, dy, -prim.half_y, prim.half_y)
    z_lo, z_hi = _slab(a[:, 2], d[:, 2], prim.z0, prim.z1)
    return np.maximum(np.maximum(x_lo, y_lo), z_lo), np.minimum(np.minimum(x_hi, y_hi), z_hi)


def first_blocker(
    start_m: np.ndarray, ends_m: np.ndarray, prims: Sequence[Primitive], *, skip: np.ndarray | None = None
) -> np.ndarray:
    """Index (K,) into ``prims`` of the solid nearest the start that cuts each segment; -1 where none does.

    Parameters
    ----------
    start_m : ndarray, shape (3,)
        The viewpoint, world frame [m] (z up).
    ends_m : ndarray, shape (K, 3)
        Segment ends, world frame [m]; a segment is traced from the start to just short of its end,
        so a solid whose surface holds the end does not block it.
    prims : sequence of Cylinder or Box
        Solids, world frame.
    skip : ndarray, shape (K,), int, optional
        Per segment, the index of a solid it ignores (its own); -1 for none.

    Examples
    --------
    >>> wall = Box(x=1.0, y=0.0, yaw=0.0, half_x=0.05, half_y=1.0, z0=0.0, z1=2.0, colour_bgr=(0, 0, 0))
    >>> first_blocker(np.array([0.0, 0.0, 1.0]), np.array([[2.0, 0.0, 0.0], [0.5, 0.0, 0.0]]), [wall]).tolist()
    [0, -1]
    """
    a = np.broadcast_to(np.asarray(start_m, dtype=float), np.shape(ends_m)).copy()
    d = np.asarray(ends_m, dtype=float) - a
    best = np.full(len(d), np.inf)
    who = np.full(len(d), -1)
    skip = np.full(len(d), -1) if skip is None else np.asarray(skip)
    for i, prim in enumerate(prims):  # over the scene's solids (each batched over all segments)
        lo, hi = _cylinder_span(a, d, prim) if isinstance(prim, Cylinder) else _box_span(a, d, prim)
        lo = np.maximum(lo, 0.0)
        cut = (lo < np.minimum(hi, _END)) & (lo < best) & (skip != i)
        best[cut] = lo[cut]
        who[cut] = i
    return who


def contact_points(
    prims: Sequence[Primitive], focus_xy_m: np.ndarray, *, max_lift_m: float = 0.25
) -> tuple[np.ndarray, np.ndarray]:
    """Samples (K, 3) [m, world] of the floor contacts among ``prims`` that face ``focus_xy_m`` (2,),
    and the index (K,) into ``prims`` of the cylinder each lies on.

    A contact is the foot of every cylinder whose bottom is at most ``max_lift_m`` above the floor
    (a leg, a lifted foot in mid-swing, a bumper); its samples lie on the half of the bottom circle
    that faces the viewpoint, at the bottom height. Boxes carry no contact (movers are cylinders).
    """
    out, owner = [], []
    for i, prim in enumerate(prims):  # over a mover's few solids
        if not isinstance(prim, Cylinder) or prim.z0 > max_lift_m:
            continue
        face = math.atan2(focus_xy_m[1] - prim.y, focus_xy_m[0] - prim.x) + np.asarray(_ARC_RAD)
        out.append(
            np.stack(
                [prim.x + prim.radius * np.cos(face), prim.y + prim.radius * np.sin(face), np.full(face.size, prim.z0)],
                axis=1,
            )
        )
        owner.append(np.full(face.size, i))
    if not out:
        return np.zeros((0, 3)), np.zeros(0, dtype=int)
    return np.concatenate(out), np.concatenate(owner)


def mover_contact_view(
    scene: Scene, camera: HyperbolicMirror, pose_world: np.ndarray, t_s: float, actor_index: int
) -> ContactView:
    """Whether the mirror, on the robot at ``pose_world`` (3,) [m, m, rad], sees the floor contact of
    ``scene.actors[actor_index]`` at time ``t_s`` [s] (see :class:`ContactView`).

    A sample is in the annulus when the floor point under it images between ``camera.r_min_px``
    and ``camera.r_max_px``; it is seen when it is in the annulus and no other solid of the scene
    (static objects, other movers, the mover's own other parts) cuts its line of sight.
    """
    pose = np.asarray(pose_world, dtype=float)
    focus_xy = camera.mount_world(pose)
    static = [p for o in scene.obstacles for p in o.primitives]
    own = list(scene.actors[actor_index].primitives(t_s))
    others = [p for k, a in enumerate(scene.actors) if k != actor_index for p in a.primitives(t_s)]
    pts, owner = contact_points(own, focus_xy)
    if len(pts) == 0:
        return ContactView(0, 0, "annulus")
    r_px = camera.radius_px(np.hypot(pts[:, 0] - focus_xy[0], pts[:, 1] - focus_xy[1]))
    with np.errstate(invalid="ignore"):
        in_annulus = (r_px >= camera.r_min_px) & (r_px <= camera.r_max_px)
    prims = static + others + own
    who = first_blocker(
        np.array([focus_xy[0], focus_xy[1], camera.h]), pts, prims, skip=len(static) + len(others) + owner
    )
    kind = np.where(who < 0, 0, np.where(who < len(static), 2, np.where(who < len(static) + len(others), 3, 4)))
    cause = np.where(in_annulus, kind, 1)
    n_seen = int((cause == 0).sum())
    if n_seen:
        return ContactView(len(pts), n_seen, "seen")
    return ContactView(len(pts), 0, CAUSES[int(np.bincount(cause, minlength=len(CAUSES))[1:].argmax()) + 1])
