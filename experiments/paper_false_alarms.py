"""Where the simple and paper methods' detections come from on ``table2_paper_conditions`` (issue 20).

Each seed is rendered in memory exactly as ``probdet simulate`` writes it and both methods run frame
by frame. Every moving point a method reports in frame t is placed against the simulator's true
floor boundary on its ray (:mod:`probdet.sim.truth_boundary`), computed three times: with everything,
without the moving actor, and with the walls alone, so that each ray's first obstacle is known:

* ``mover``: the ray meets the other robot first (or the point lies within 2 px of the robot's
  silhouette on a ray that meets it);
* ``floor``: the point lies more than 2 px short of the true boundary (on the floor itself);
* ``far floor``: the floor reaches the rim on that ray (no true boundary in the annulus);
* ``base``/``wall`` + ``beyond``: more than 2 px beyond the boundary of a furniture base / a wall's
  skirting (on the floor-coloured band or above it);
* ``base``/``wall`` + ``at``: within 2 px of that boundary (the true boundary, failing the CE).

Each detection (the method's own 10-degree groups) is scored as the scoring does (one mover: the
detection nearest in bearing within 10 degrees of the projected mover is the hit) and every other
detection is put in the category most of its points have (any point on the mover: ``mover``). The
counts are pooled over seeds; the detections' totals equal the experiment's N_O and N_C.

    python experiments/paper_false_alarms.py --seeds 0 1 2 3 4
"""

from __future__ import annotations

import argparse
from collections import Counter
from dataclasses import replace

import numpy as np

from probdet.detectors.base import Frame, make_detector
from probdet.detectors.paper import MOVING
from probdet.geometry import wrap_angle_rad
from probdet.sim.motion import simulate_odometry
from probdet.sim.render import make_rays, render_frame
from probdet.sim.scenarios import paper_conditions
from probdet.sim.simulation import groundtruth_rows, streams, true_poses
from probdet.sim.truth_boundary import floor_seen, true_boundary_radius

METHODS = {
    "simple": ("simple", {}),
    # as experiments/paper_conditions.yaml runs them
    "paper": ("paper", {"lower_moving": True, "chained": True}),
    "paper_every_frame": ("paper", {"lower_moving": True}),
}
CATS = ("mover", "floor", "far floor", "base beyond", "base at", "wall beyond", "wall at")


def group_labels(
    bearing: np.ndarray, gap_rad: float, points_m: np.ndarray | None = None, gap_m: float = 0.0
) -> np.ndarray:
    """Group index (N,) of each point, chained in bearing as :func:`probdet.detectors.grouping.group_points`
    (and, with ``gap_m > 0``, by floor distance between bearing neighbours, its ``max_gap_m``)."""
    n = bearing.size
    if n == 0:
        return np.zeros(0, dtype=int)
    order = np.argsort(bearing)
    b = bearing[order]
    gaps = np.append(b[1:] - b[:-1], b[0] + 2 * np.pi - b[-1])
    linked = gaps <= gap_rad
    if gap_m > 0 and points_m is not None:
        ps = points_m[order]
        step = np.roll(ps, -1, axis=0) - ps
        linked |= np.hypot(step[:, 0], step[:, 1]) <= gap_m
    brk = ~np.roll(linked, 1)  # a group starts where the link before a point is missing
    if not brk.any():
        brk[0] = True
    first = int(np.argmax(brk))
    ids = np.cumsum(np.roll(brk, -first)) - 1
    out = np.empty(n, dtype=int)
    out[np.roll(order, -first)] = ids
    return out


def point_categories(r, truth_all, truth_static, truth_walls, beyond_px):
    """Category index (K,) into CATS of moving points at image radius ``r`` on their rays' truths."""
    on_mover = np.isfinite(truth_all) & (~np.isfinite(truth_static) | (truth_all < truth_static - 1.0))
    on_mover &= r <= np.where(np.isfinite(truth_static), truth_static - beyond_px, np.inf)
    on_mover &= r >= truth_all - beyond_px
    base = np.isfinite(truth_static) & (~np.isfinite(truth_walls) | (truth_static < truth_walls - 1.0))
    off = r - truth_all
    cat = np.full(r.shape, 2)  # far floor
    fin = np.isfinite(truth_all)
    cat[fin & (off < -beyond_px)] = 1
    cat[fin & (off > beyond_px) & base] = 3
    cat[fin & (np.abs(off) <= beyond_px) & base] = 4
    cat[fin & (off > beyond_px) & ~base] = 5
    cat[fin & (np.abs(off) <= beyond_px) & ~base] = 6
    cat[on_mover] = 0
    return cat


def _empty() -> dict:
    keys = ("points", "fp", "fp_frames", "walls", "fp_range")
    return {**{key: Counter() for key in keys}, "tp": 0, "na": 0}


def _wall_side(room, pose: np.ndarray, pts_robot: np.ndarray) -> str:
    """``side`` or ``end``: the wall nearest the mean of ``pts_robot`` (K, 2) [m], robot frame at ``pose``."""
    x, y = pts_robot.mean(axis=0)
    c, s = np.cos(pose[2]), np.sin(pose[2])
    wx, wy = pose[0] + c * x - s * y, pose[1] + s * x + c * y
    d_end = min(abs(wx - room.x0), abs(wx - room.x1))
    d_side = min(abs(wy - room.y0), abs(wy - room.y1))
    return "side" if d_side < d_end else "end"


def run_seed(seed: int, beyond_px: float, duration_s: float | None, methods: list[str]) -> dict[str, dict]:
    sim = paper_conditions(seed)
    n = sim.n_frames if duration_s is None else min(sim.n_frames, int(round(duration_s * sim.fps)))
    rs = streams(sim.name, sim.seed)
    poses = true_poses(sim)
    odo = simulate_odometry(poses, sim.odometry, rs["odometry"])
    rays = make_rays(sim.camera)
    no_actor = replace(sim.scene, actors=())
    walls_only = replace(sim.scene, actors=(), obstacles=())
    gt = [g for g in groundtruth_rows(sim, poses) if g["object_id"] == "r1"]
    ring = sim.camera.floor_ring_m()
    mount = sim.camera.mount
    dets = {m: make_detector(METHODS[m][0], sim.camera, METHODS[m][1], free_space=sim.free_space) for m in methods}
    out = {m: _empty() for m in methods}
    t = sim.times()
    cx, cy = sim.camera.cx, sim.camera.cy
    for k in range(n):
        img = render_frame(
            rays, sim.scene, poses[k], float(t[k]), gain_bgr=sim.sensor.gain(t[k]),
            noise_sigma=sim.sensor.noise_sigma, rng=rs["pixels"],
        )  # fmt: skip
        g = gt[k]
        dist = np.hypot(g["x"] - mount[0], g["y"] - mount[1])
        visible = g["moving"] and ring[0] <= dist <= ring[1]
        projected = visible and dist <= 5.0
        g_bearing = np.arctan2(g["y"], g["x"])
        truths = None
        for m, det in dets.items():
            found = det.step(Frame(index=k, t=float(t[k]), image=img, pose=odo[k]))
            out[m]["na"] += int(projected)
            if det.front.before(float(t[k]) - det.params.dt_s) is None:
                continue
            if truths is None:
                grid = det.front.grid
                truths = [true_boundary_radius(floor_seen(rays, s, poses[k], float(t[k])), grid)
                          for s in (sim.scene, no_actor, walls_only)]  # fmt: skip
            last = det.last
            mv = np.flatnonzero(last.label == MOVING)
            r = np.hypot(last.pixels_uv[mv, 0] - cx, last.pixels_uv[mv, 1] - cy)
            cat = point_categories(r, *(tr[mv] for tr in truths), beyond_px)
            out[m]["points"].update(CATS[c] for c in cat)
            pts = last.points_robot_m[mv]
            bearing = np.arctan2(pts[:, 1], pts[:, 0])
            lab = group_labels(bearing, np.radians(det.params.group_deg))
            n_groups = int(lab.max()) + 1 if lab.size else 0
            assert n_groups == len(found), (n_groups, len(found))
            d_bearing = np.array([d.bearing_rad for d in found])
            hit = -1
            if visible and len(found):
                err = np.abs(wrap_angle_rad(d_bearing - g_bearing))
                j = int(np.argmin(err))
                if err[j] <= np.radians(10.0):
                    hit = j
            # the detections' order (by bearing) is that of the groups' mean bearings
            means = [
                np.arctan2(np.sin(bearing[lab == q]).sum(), np.cos(bearing[lab == q]).sum()) for q in range(n_groups)
            ]
            order = np.argsort(wrap_angle_rad(np.array(means))) if n_groups else np.zeros(0, dtype=int)
            for j, q in enumerate(order):
                if j == hit:
                    out[m]["tp"] += int(projected)  # a hit on a visible, unprojected mover is ignored
                    continue
                c = cat[lab == q]
                name = "mover" if (c == 0).any() else CATS[int(np.bincount(c, minlength=len(CATS)).argmax())]
                out[m]["fp"][name] += 1
                if name.startswith("wall"):  # which wall: a side wall (parallel to the drive) or an end wall
                    out[m]["walls"][_wall_side(sim.scene.room, poses[k], pts[lab == q])] += 1
                out[m]["fp_range"][min(int(found[j].range_m), 4)] += 1
                out[m]["fp_frames"]["<1 s" if t[k] < 1.0 else ">=1 s"] += 1
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    ap.add_argument("--beyond-px", type=float, default=2.0)
    ap.add_argument("--duration", type=float, default=None, help="seconds of each sequence (default all)")
    ap.add_argument("--methods", nargs="+", default=["simple", "paper"], choices=sorted(METHODS))
    a = ap.parse_args()
    total = {m: _empty() for m in a.methods}
    for s in a.seeds:
        res = run_seed(s, a.beyond_px, a.duration, a.methods)
        for m, v in res.items():
            for key in ("points", "fp", "fp_frames", "walls", "fp_range"):
                total[m][key].update(v[key])
            total[m]["tp"] += v["tp"]
            total[m]["na"] += v["na"]
            fp = sum(v["fp"].values())
            print(f"seed {s} {m:7} N_A {v['na']} N_C {v['tp']} N_O {v['tp'] + fp} false {dict(v['fp'])}", flush=True)
    for m, v in total.items():
        fp = sum(v["fp"].values())
        npts = sum(v["points"].values())
        print(f"\n{m}: N_A {v['na']} N_C {v['tp']} N_O {v['tp'] + fp} (false {fp}; {dict(v['fp_frames'])})")
        print(
            "  false detections by category: "
            + ", ".join(f"{c} {v['fp'][c]} ({v['fp'][c] / max(fp, 1):.2f})" for c in CATS)
        )
        print(f"  false wall detections: {dict(v['walls'])}; by range [m]: {sorted(v['fp_range'].items())}")
        print(
            "  moving points by category:    "
            + ", ".join(f"{c} {v['points'][c]} ({v['points'][c] / max(npts, 1):.2f})" for c in CATS)
        )


if __name__ == "__main__":
    main()
