"""Where a detector's misses and false detections come from on the randomised scenes, by physical cause (issue 19).

Reads a results folder of ``probdet compare`` on scenario ``random`` (``DIR/EXPERIMENT`` holding
``sequences/random-sN`` and ``cells/random--NAME--sN/detections.csv``), re-runs the method in this
process on each cached sequence (to see every slot's label, pixel and floor point per frame,
``detector.last``), checks that it finds exactly the experiment's detections, and scores those with
probdet's own metric (so N_A, N_O and N_C equal the experiment's). The scene of each seed is rebuilt
from its draw (``scenario.yaml``, checked) and every frame's truth is traced: the true floor boundary
on each ray (:mod:`probdet.sim.truth_boundary`, with everything, without the movers, with the walls
alone) and whether the mirror sees each mover's floor contact (:mod:`probdet.sim.contact_view`).

Each miss (a projected (frame, object) pair no detection matched) goes to the first cause that holds:

* ``hidden``: no floor contact of the mover is seen (a static object, another mover, its own body,
  or it images outside the annulus): out of reach of any floor-boundary detector;
* ``beyond 1st``: the contact is seen, over a low object, beyond a nearer true boundary on all its
  rays (out of reach of a detector that reads the first boundary on each ray);
* ``no ray``: the contact is seen but changes the true boundary on no ray of the 1-degree grid;
* ``segmentation``: no tracked point lies within ``--beyond-px`` of the person's boundary on its rays
  (the boundary lies beyond it: floor-like clothing or shoes; short of it: shadow, highlight,
  texture; nothing found, or the contact images so near the rim that the boundary scan, which stops
  the tracking window's half-width short of it, cannot reach it); or the scan finds it but no
  tracked point is on it (``tracking``);
* ``static``: points lie on the person but none is called moving (range, speed and turn rate given);
* ``grouping``: moving points lie on the person, but their detection is more than 10 degrees off
  its bearing, or was matched to another object.

Each false detection (neither matched nor ignored) is placed by its points against the truth on
their rays: on a mover (a second or > 10-degree-off detection of a person), beside a mover (the
true boundary jumps to a mover within the tracking window: the wall base behind a person), at a
static occlusion junction (the true boundary jumps by more than ``--jump-px`` within the window),
at a static object's or a wall's base (within ``--beyond-px``), above the floor beyond a base (on
legs, floor-coloured, other) or beyond a wall base, or on the floor short of the boundary (shadow,
highlight, texture; or where the floor reaches the rim). Each class is split by what the robot was
doing (turning > 0.3 rad/s, driving, stopped), and both tables are put against the scene factors.

    python experiments/detection_losses.py --results results/gd40 --method probabilistic --seeds 0 1 2
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import Counter
from dataclasses import replace
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from detection_loss_tables import print_tables  # noqa: E402
from paper_false_alarms import CATS, point_categories  # noqa: E402

from probdet.detectors.base import Detection, make_detector  # noqa: E402
from probdet.detectors.grouping import group_points_labelled  # noqa: E402
from probdet.detectors.paper import MOVING, UNKNOWN  # noqa: E402
from probdet.detectors.probabilistic.tracks import ray_of  # noqa: E402
from probdet.detectors.run_on_source import method_config, run_sequence  # noqa: E402
from probdet.errors import InputError  # noqa: E402
from probdet.floor import window_rays  # noqa: E402
from probdet.geometry import wrap_angle_rad  # noqa: E402
from probdet.io.detections import read_detections  # noqa: E402
from probdet.io.sequence import read_sequence  # noqa: E402
from probdet.io.yamlio import load_yaml  # noqa: E402
from probdet.metrics.detection_files import score_sequence  # noqa: E402
from probdet.sim.contact_view import mover_contact_view  # noqa: E402
from probdet.sim.random_build import build_random  # noqa: E402
from probdet.sim.random_ranges import parse_random_ranges  # noqa: E402
from probdet.sim.render import make_rays  # noqa: E402
from probdet.sim.simulation import true_poses  # noqa: E402
from probdet.sim.truth_boundary import floor_seen, true_boundary_radius  # noqa: E402

TURNING_RAD_S = 0.3
DRIVING_M_S = 0.05


def rebuild_scene(seq_dir: Path, seed: int):
    """The simulation of ``seed`` rebuilt from its draw; refused unless it is the draw in ``scenario.yaml``."""
    path = seq_dir / "scenario.yaml"
    if not path.is_file():
        raise InputError("no scenario.yaml: not a randomised scene", source=seq_dir)
    draw = load_yaml(path)
    overrides = parse_random_ranges(draw["ranges"]) if draw.get("ranges") else ()
    sim = build_random(seed, overrides)
    if json.loads(json.dumps(sim.factors)) != json.loads(json.dumps(draw)):
        raise InputError(f"is not the draw of seed {seed} (made by another simulator version?)", source=path)
    return sim


def _robot_motion(poses: np.ndarray, fps: float) -> tuple[np.ndarray, np.ndarray]:
    """Turn rate (N,) [rad/s] and motion label (N,) (turning / driving / stopped) of the true poses."""
    yaw = np.unwrap(poses[:, 2])
    omega = np.abs(np.gradient(yaw)) * fps
    speed = np.hypot(np.gradient(poses[:, 0]), np.gradient(poses[:, 1])) * fps
    label = np.where(omega > TURNING_RAD_S, "turning", np.where(speed > DRIVING_M_S, "driving", "stopped"))
    return omega, label


def _window_rays(ray: np.ndarray, r_px: np.ndarray, n_rays: int, half_px: float) -> tuple[np.ndarray, np.ndarray]:
    """Rays (K, W) within ``half_px`` of arc of each point (ray (K,), radius (K,) [px]) and their mask (K, W)."""
    m = window_rays(r_px, 2.0 * half_px, n_rays)
    off = np.arange(-m.max(initial=0), m.max(initial=0) + 1)
    return (ray[:, None] + off[None, :]) % n_rays, np.abs(off)[None, :] <= m[:, None]


class Truth:
    """One frame's true boundary radii (R,) [px] on the detector's grid: all, no movers, walls alone."""

    def __init__(self, rays, sim, grid, pose: np.ndarray, t_s: float):
        scenes = (sim.scene, replace(sim.scene, actors=()), replace(sim.scene, actors=(), obstacles=()))
        self.all, self.static, self.walls = (true_boundary_radius(floor_seen(rays, s, pose, t_s), grid) for s in scenes)
        with np.errstate(invalid="ignore"):
            self.mover_ray = np.isfinite(self.all) & ~(self.static - 1.0 <= self.all)  # a mover is nearer


def _junction(truth: Truth, ray: np.ndarray, r_px: np.ndarray, rim_px: float, half_px: float, jump_px: float):
    """Per point (K,): a mover's boundary within ``half_px`` of arc; the true boundary jumping there (by more
    than ``jump_px`` between two neighbouring rays, one of them with its boundary within ``half_px`` of the
    point's radius: inside a square window of side ``2 half_px`` about the point, an occlusion junction)."""
    idx, ok = _window_rays(ray, r_px, truth.all.size, half_px)
    beside = (truth.mover_ray[idx] & ok).any(axis=1)
    tr = np.where(np.isfinite(truth.all), truth.all, rim_px)[idx]
    inside = ok & (np.abs(tr - r_px[:, None]) <= half_px)
    step = np.abs(np.diff(tr, axis=1)) * (ok[:, 1:] & ok[:, :-1] & (inside[:, 1:] | inside[:, :-1]))
    return beside, (step > jump_px).any(axis=1)


def _statics_robot(sim, pose: np.ndarray, camera) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Static objects' bearing (O,) [rad] and range (O,) [m] from the mirror axis, and half-widths (O,) [rad]."""
    c, s = np.cos(pose[2]), np.sin(pose[2])
    ob = sim.scene.obstacles
    xy = np.array([[o.x, o.y] for o in ob]).reshape(-1, 2) - pose[:2]
    x, y = c * xy[:, 0] + s * xy[:, 1] - camera.mount_x, -s * xy[:, 0] + c * xy[:, 1] - camera.mount_y
    d = np.hypot(x, y)
    rad = np.array([o.radius for o in ob])
    return np.arctan2(y, x), d, np.arcsin(np.clip(rad / np.maximum(d, 1e-6), 0.0, 1.0))


def _base_kind(sim, pose, camera, angle: np.ndarray) -> np.ndarray:
    """For points on rays ``angle`` (K,) [rad] beyond a base: ``legs``, ``floor-coloured`` or ``other``."""
    st = sim.factors["statics"]
    kinds = np.array(
        [
            "legs" if s["kind"] in ("table", "chair") else "floor-coloured" if s["floor_coloured"] else "other"
            for s in st
        ]
    )
    if kinds.size == 0:
        return np.full(angle.shape, "other")
    b, d, half = _statics_robot(sim, pose, camera)
    on = np.abs(wrap_angle_rad(angle[:, None] - b[None, :])) <= half[None, :]
    nearest = np.argmin(np.where(on, d[None, :], np.inf), axis=1)
    return np.where(on.any(axis=1), kinds[nearest], "other")


FALSE_NAMES = {
    "base at": "static base (at the true boundary)",
    "wall at": "wall base (at the true boundary)",
    "base beyond": "above the floor, beyond a static base",
    "wall beyond": "above the floor, beyond a wall base",
    "floor": "floor short of the boundary (shadow, highlight, texture)",
    "far floor": "floor reaching the rim",
}


MOVER_ON = "on a mover (second detection, or > 10 deg off)"
MOVER_BESIDE = "beside a mover (boundary jump at a mover)"


def _point_classes(truth, ray, r_px, angle, sim, pose, camera, rim_px, a) -> tuple[np.ndarray, np.ndarray]:
    """The class (K,) of points on rays ``ray`` at radii ``r_px`` [px], image angles ``angle`` [rad] (all (K,)),
    and whether the true boundary jumps anywhere in the point's tracking window (K,)."""
    cat = point_categories(r_px, truth.all[ray], truth.static[ray], truth.walls[ray], a.beyond_px)
    beside, in_window = _junction(truth, ray, r_px, rim_px, a.window_px / 2.0, a.jump_px)
    _, jump = _junction(truth, ray, r_px, rim_px, a.junction_px, a.jump_px)
    names = np.array([FALSE_NAMES.get(c, MOVER_ON) for c in CATS], dtype=object)[cat]
    beyond = np.flatnonzero(cat == 3)
    if beyond.size:
        names[beyond] = np.char.add("above the floor, beyond a base: ", _base_kind(sim, pose, camera, angle[beyond]))
    names[jump] = "occlusion junction (true boundary jumps at the point)"
    names[beside] = MOVER_BESIDE
    names[cat == 0] = MOVER_ON
    return names.astype(str), in_window


def _false_class(names: np.ndarray) -> str:
    """A false detection's class from its points' classes (K,): any on a mover, any beside one, else the commonest."""
    for special in (MOVER_ON, MOVER_BESIDE):
        if (names == special).any():
            return special
    val, cnt = np.unique(names, return_counts=True)
    return str(val[np.argmax(cnt)])


def _miss_cause(k, a_idx, g, truth, slots, scan_px, scan_hi_px, dets_k, groups_k, sim, pose, t_s, camera, a) -> str:
    """The cause of one miss (frame ``k``, actor ``a_idx``, ground-truth row values ``g``)."""
    view = mover_contact_view(sim.scene, camera, pose, t_s, a_idx)
    if view.cause != "seen":
        return f"hidden: {view.cause}"
    n = truth.all.size
    xa, ya = g["x"] - camera.mount_x, g["y"] - camera.mount_y
    d = np.hypot(xa, ya)
    half = np.arcsin(min(1.0, (g["radius"] + 0.05) / max(d, 1e-6))) + np.pi / n
    off = np.abs(wrap_angle_rad(np.arange(n) * 2 * np.pi / n - np.arctan2(ya, xa)))
    rays = np.flatnonzero((off <= half) & truth.mover_ray)
    if rays.size == 0:
        near = truth.static[off <= half]
        r_contact = float(camera.radius_px(np.array([max(d - g["radius"], 0.0)]))[0])
        if near.size and np.all(near < r_contact - a.beyond_px):  # NaN (floor to the rim) fails
            return "seen, beyond a nearer boundary (over a low object)"
        return "seen, but on no ray of the grid"
    label, ray, r_px = slots
    on_rays = np.isin(ray, rays) & (label != UNKNOWN)
    dr = r_px - truth.all[np.maximum(ray, 0)]
    on_person = on_rays & (np.abs(dr) <= a.beyond_px)
    if not on_person.any():
        scan = scan_px[rays] - truth.all[rays]  # this frame's boundary scan on the person's rays
        if (np.abs(scan) <= a.beyond_px).any():
            lost = np.isin(ray, rays) & (label == UNKNOWN)
            return "tracking: scan finds the person, " + ("its track lost" if lost.any() else "no track on it yet")
        if np.nanmin(truth.all[rays]) > scan_hi_px - 3.0:  # the scan needs p = 3 samples past the boundary
            return "segmentation: contact at the rim, beyond the scan's reach"
        if (scan > a.beyond_px).any():
            return "segmentation: boundary beyond the person (floor-like clothes, shoes)"
        if (scan < -a.beyond_px).any():
            return "segmentation: boundary short of the person (shadow, highlight, texture)"
        return "segmentation: no boundary found on its rays (the person passes as floor)"
    moving = on_person & (label == MOVING)
    if not moving.any():
        return "on the person, all classified static"
    mine = groups_k[moving[label == MOVING]]
    if not (mine >= 0).any():
        return "moving, but its group too small to report"
    q = np.bincount(mine[mine >= 0]).argmax()
    err = abs(float(wrap_angle_rad(dets_k[q].bearing_rad - np.arctan2(g["y"], g["x"]))))
    return "moving, but its detection > 10 deg off" if err > np.radians(10.0) else "moving, matched to another object"


def _groups(points_m: np.ndarray, found: list[Detection], params) -> np.ndarray:
    """Detection index (M,) of each moving point (-1: dropped with its group), as the detector grouped them."""
    dets, labels = group_points_labelled(points_m, np.ones(points_m.shape[0]), **params.grouping.keywords())
    if len(dets) != len(found) or not np.allclose([d.bearing_rad for d in found], [d.bearing_rad for d in dets]):
        raise RuntimeError("the moving points do not regroup into the detector's detections")
    return labels


def account_seed(seq_dir: Path, cell_dir: Path, method: str, params: dict, seed: int, a) -> dict:
    """Every miss's cause and every false detection's class of one seed, with their circumstances."""
    seq = read_sequence(seq_dir)
    sim = rebuild_scene(seq_dir, seed)
    camera, fps = seq.camera, seq.fps
    poses = true_poses(sim)
    omega, motion = _robot_motion(poses, fps)
    per_frame: list = []

    def keep(frame, dets, det):
        last = det.last
        b = det.front.records[-1].boundary_uv  # this frame's boundary scan, (R, 2), NaN where none
        scan_px = np.hypot(b[:, 0] - camera.cx, b[:, 1] - camera.cy)
        per_frame.append((last.label.copy(), last.pixels_uv.copy(), last.points_robot_m.copy(), list(dets), scan_px))

    out = run_sequence(seq, method, params, on_frame=keep)
    table = read_detections(cell_dir / "detections.csv")
    mine = np.array([np.degrees(float(wrap_angle_rad(d.bearing_rad))) for _, _, ds in out for d in ds])
    frames = np.array([f for f, _, ds in out for _ in ds], dtype=int)
    if mine.size != table.frame.size or not (
        np.array_equal(frames, table.frame) and np.allclose(mine, np.degrees(table.bearing_rad), atol=2e-3)
    ):
        raise InputError("the method, re-run here, does not find the experiment's detections", source=cell_dir)
    score = score_sequence(seq, table, max_range_m=a.max_range, match_deg=10.0)
    gt = seq.groundtruth
    res = json.loads((cell_dir / "result.json").read_text())["counts"]
    if (score.N_A, score.N_O, score.N_C) != (res["N_A"], res["N_O"], res["N_C"]):
        raise InputError("scores differ from result.json", source=cell_dir)
    det = make_detector(method, camera, method_config(params, method), free_space=seq.free_space)
    grid, dparams = det.front.grid, det.params
    rays_table = make_rays(sim.camera)
    rim_px = float(grid.radius_px[-1]) + 1.0
    scan_hi = camera.r_max_px - det.front.rim_margin_px  # the boundary scan's outer limit [px]
    actor_of = {a_.object_id: i for i, a_ in enumerate(sim.scene.actors)}
    start = np.concatenate([[0], np.cumsum([len(ds) for _, _, ds in out])])
    hit = np.zeros(len(gt.frame), dtype=bool)
    m = score.det_matched_row
    hit[m[m >= 0]] = True
    projected = np.zeros(len(gt.frame), dtype=bool)
    projected[score.projected_row] = True
    ignored = (m >= 0) & ~projected[np.maximum(m, 0)] if projected.size else np.zeros(m.size, dtype=bool)
    pairs, falses, base_points = [], [], Counter()
    facts = sim.factors["bins"]
    for k in range(len(per_frame)):  # over frames (each frame's points batched)
        label, pix, pts, found, scan_px = per_frame[k]
        rows = np.flatnonzero(projected & (gt.frame == k))
        dk = np.arange(start[k], start[k + 1])
        false_k = dk[(m[dk] < 0)]
        miss_rows = rows[~hit[rows]]
        base = {"seed": seed, "turn": float(omega[k]), "motion": str(motion[k]), **facts}
        for r in rows[hit[rows]]:
            pairs.append({**base, "range": float(np.hypot(gt.x[r], gt.y[r])), "cause": "hit"})
        for j in dk[(m[dk] >= 0) & ~ignored[dk]]:
            falses.append({**base, "range": float(table.range_m[j]), "cls": "matched"})
        if not (miss_rows.size or false_k.size):
            continue
        truth = Truth(rays_table, sim, grid, poses[k], float(k / fps))
        ray = ray_of(camera, pix, grid.angle_rad.size)
        ang = np.arctan2(pix[:, 1] - camera.cy, pix[:, 0] - camera.cx)
        r_px = np.hypot(pix[:, 0] - camera.cx, pix[:, 1] - camera.cy)
        mv = np.flatnonzero(label == MOVING)
        groups_k = _groups(pts[mv], found, dparams) if mv.size else np.zeros(0, dtype=int)
        tracked = np.flatnonzero((label != UNKNOWN) & (ray >= 0))
        names, in_window = _point_classes(
            truth, ray[tracked], r_px[tracked], ang[tracked], sim, poses[k], camera, rim_px, a
        )
        if false_k.size:
            base_points.update(names.tolist())
            base_points.update(np.char.add("window: ", names[in_window]).tolist())
        for r in miss_rows:
            g = {"x": gt.x[r], "y": gt.y[r], "radius": gt.radius[r]}
            cause = _miss_cause(
                k, actor_of[str(gt.object_id[r])], g, truth, (label, ray, r_px), scan_px, scan_hi, found, groups_k, sim,
                poses[k], float(k / fps), camera, a,
            )  # fmt: skip
            speed = _speeds(gt, r, fps, sim.scene.actors[actor_of[str(gt.object_id[r])]], poses[k], k / fps)
            pairs.append({**base, "range": float(np.hypot(g["x"], g["y"])), "cause": cause, **speed})
        for j in false_k:
            q = j - start[k]
            sel = mv[groups_k == q]
            at = np.searchsorted(tracked, sel)
            cls = _false_class(names[at])
            falses.append({**base, "range": float(table.range_m[j]), "cls": cls, "window": bool(in_window[at].any())})
    n_a = len(pairs)
    n_o = len(falses)
    n_c = sum(p["cause"] == "hit" for p in pairs)
    if (n_a, n_o, n_c) != (score.N_A, score.N_O, score.N_C):
        raise RuntimeError(f"seed {seed}: accounted {(n_a, n_o, n_c)} != scored {(score.N_A, score.N_O, score.N_C)}")
    return {"pairs": pairs, "false": falses, "points": base_points, "N": (score.N_A, score.N_O, score.N_C)}


def _speeds(gt, row: int, fps: float, actor, pose: np.ndarray, t_s: float) -> dict:
    """The object's speed relative to the robot (its robot-frame position's rate) and over the floor, and the
    part of the latter along the line of sight [m/s], at ground-truth ``row``."""
    same = np.flatnonzero(gt.object_id == gt.object_id[row])
    k = int(np.searchsorted(gt.frame[same], gt.frame[row]))
    lo, hi = same[max(k - 1, 0)], same[min(k + 1, len(same) - 1)]
    dt = max(int(gt.frame[hi] - gt.frame[lo]), 1) / fps
    rel = np.hypot(gt.x[hi] - gt.x[lo], gt.y[hi] - gt.y[lo]) / dt
    xy, _ = actor.footprint(np.array([t_s - 0.5 / fps, t_s, t_s + 0.5 / fps]))
    v = (xy[2] - xy[0]) * fps
    sight = xy[1] - pose[:2]
    radial = abs(float(v @ sight)) / max(float(np.hypot(*sight)), 1e-6)
    return {"rel_speed": float(rel), "speed": float(np.hypot(*v)), "radial_speed": radial}


def _fail(message: str) -> None:
    """One line on stderr and exit status 2 (bad input)."""
    print(message, file=sys.stderr)
    raise SystemExit(2)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", required=True, type=Path, help="DIR/EXPERIMENT of a probdet compare run")
    ap.add_argument("--method", required=True, help="the method's label in the experiment")
    ap.add_argument("--seeds", type=int, nargs="+", default=None, help="default: every seed of the run")
    ap.add_argument("--beyond-px", type=float, default=2.0, help="a point within this of the true boundary is at it")
    ap.add_argument("--jump-px", type=float, default=3.0, help="a true boundary jump this large is a junction")
    ap.add_argument("--junction-px", type=float, default=3.0, help="a point this near a jump is at the junction")
    ap.add_argument("--window-px", type=float, default=15.0, help="the tracking window's side [px]")
    ap.add_argument("--max-range", type=float, default=5.0)
    ap.add_argument("--records", type=Path, default=None, help="also write every miss and false detection (JSON)")
    a = ap.parse_args()
    try:
        summary = json.loads((a.results / "summary.json").read_text())
    except (OSError, ValueError) as exc:
        _fail(f"{a.results / 'summary.json'}: cannot read ({exc})")
    spec = {m["label"]: m for m in summary["config"]["methods"]}
    if a.method not in spec:
        _fail(f"{a.results / 'summary.json'}: no method '{a.method}' (has {', '.join(spec)})")
    seeds = a.seeds if a.seeds is not None else summary["seeds"]
    total = {"pairs": [], "false": [], "points": Counter(), "N": np.zeros(3, dtype=int)}
    for s in seeds:
        cell = a.results / "cells" / f"random--{a.method}--s{s}"
        try:
            res = account_seed(a.results / "sequences" / f"random-s{s}", cell, spec[a.method]["method"],
                               spec[a.method]["params"], s, a)  # fmt: skip
        except InputError as exc:
            _fail(f"probdet: error: {exc}")
        total["pairs"] += res["pairs"]
        total["false"] += res["false"]
        total["points"].update(res["points"])
        total["N"] += res["N"]
        c = Counter(p["cause"] for p in res["pairs"])
        print(f"seed {s}: N_A {res['N'][0]} N_O {res['N'][1]} N_C {res['N'][2]} misses {res['N'][0] - c['hit']}",
              file=sys.stderr, flush=True)  # fmt: skip
    if a.records is not None:
        from probdet.io.atomic import atomic_write_text

        doc = {**total, "N": [int(v) for v in total["N"]], "seeds": seeds}
        atomic_write_text(a.records, json.dumps(doc) + "\n")
    print_tables(total, seeds, a)


if __name__ == "__main__":
    main()
