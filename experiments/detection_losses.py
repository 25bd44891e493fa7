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
  texture; or no tracked point there at all);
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
from paper_false_alarms import group_labels, point_categories  # noqa: E402

from probdet.detectors.base import Detection, make_detector  # noqa: E402
from probdet.detectors.paper import MOVING, UNKNOWN  # noqa: E402
from probdet.detectors.run_on_source import method_config, run_sequence  # noqa: E402
from probdet.errors import InputError  # noqa: E402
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


def _rebuild(seq_dir: Path, seed: int):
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
    step = 2.0 * np.pi / n_rays
    m = np.ceil(half_px / np.maximum(r_px, 1.0) / step).astype(int)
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
    """Per point (K,): a mover's boundary within the tracking window; the true boundary jumping there
    (between two neighbouring rays of the window, by more than ``jump_px``: an occlusion junction)."""
    idx, ok = _window_rays(ray, r_px, truth.all.size, half_px)
    beside = (truth.mover_ray[idx] & ok).any(axis=1)
    tr = np.where(np.isfinite(truth.all), truth.all, rim_px)[idx]
    step = np.abs(np.diff(tr, axis=1)) * (ok[:, 1:] & ok[:, :-1])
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
CATS = ("mover", "floor", "far floor", "base beyond", "base at", "wall beyond", "wall at")


def _false_class(k, truth, ray, r_px, angle, sim, pose, camera, rim_px, a) -> str:
    """The class of one false detection from its points (ray, radius, angle: (K,))."""
    cat = point_categories(r_px, truth.all[ray], truth.static[ray], truth.walls[ray], a.beyond_px)
    if (cat == 0).any():
        return "on a mover (second detection, or > 10 deg off)"
    beside, jump = _junction(truth, ray, r_px, rim_px, a.window_px / 2.0, a.jump_px)
    if beside.any():
        return "beside a mover (boundary jump at a mover)"
    names = np.array([FALSE_NAMES[CATS[c]] for c in cat], dtype=object)
    names[jump] = "occlusion junction (true boundary jumps in the window)"
    beyond = cat == 3
    if beyond.any():
        kind = _base_kind(sim, pose, camera, angle[beyond])
        names[np.flatnonzero(beyond)] = [f"above the floor, beyond a base: {q}" for q in kind]
    val, cnt = np.unique(names.astype(str), return_counts=True)
    return str(val[np.argmax(cnt)])


def _miss_cause(k, a_idx, g, truth, slots, dets_k, groups_k, sim, pose, t_s, camera, a) -> str:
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
        if (on_rays & (dr > a.beyond_px)).any():
            return "segmentation: boundary beyond the person"
        if (on_rays & (dr < -a.beyond_px)).any():
            return "segmentation: boundary short of the person"
        return "segmentation: no tracked point on its rays"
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
    bearing = np.arctan2(points_m[:, 1], points_m[:, 0])
    g = params.grouping
    lab = group_labels(bearing, np.radians(g.group_deg), points_m, g.group_m)
    n = int(lab.max()) + 1 if lab.size else 0
    counts = np.bincount(lab, minlength=n)
    means = np.array([np.arctan2(np.sin(bearing[lab == q]).sum(), np.cos(bearing[lab == q]).sum()) for q in range(n)])
    kept = np.flatnonzero(counts >= g.min_points)
    order = kept[np.argsort(wrap_angle_rad(means[kept]))] if kept.size else kept
    if len(order) != len(found) or not np.allclose([d.bearing_rad for d in found], wrap_angle_rad(means[order])):
        raise RuntimeError("the moving points do not regroup into the detector's detections")
    to_det = np.full(n, -1)
    to_det[order] = np.arange(len(order))
    return to_det[lab]


def account_seed(seq_dir: Path, cell_dir: Path, method: str, params: dict, seed: int, a) -> dict:
    """Every miss's cause and every false detection's class of one seed, with their circumstances."""
    seq = read_sequence(seq_dir)
    sim = _rebuild(seq_dir, seed)
    camera, fps = seq.camera, seq.fps
    poses = true_poses(sim)
    omega, motion = _robot_motion(poses, fps)
    per_frame: list = []

    def keep(frame, dets, det):
        last = det.last
        per_frame.append((last.label.copy(), last.pixels_uv.copy(), last.points_robot_m.copy(), list(dets)))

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
    actor_of = {a_.object_id: i for i, a_ in enumerate(sim.scene.actors)}
    start = np.concatenate([[0], np.cumsum([len(ds) for _, _, ds in out])])
    hit = np.zeros(len(gt.frame), dtype=bool)
    m = score.det_matched_row
    hit[m[m >= 0]] = True
    projected = np.zeros(len(gt.frame), dtype=bool)
    projected[score.projected_row] = True
    ignored = (m >= 0) & ~projected[np.maximum(m, 0)]
    pairs, falses = [], []
    facts = sim.factors["bins"]
    for k in range(len(per_frame)):  # over frames (each frame's points batched)
        label, pix, pts, found = per_frame[k]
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
        ray = np.full(label.size, -1)
        fin = np.isfinite(pix[:, 0])
        ang = np.arctan2(pix[:, 1] - camera.cy, pix[:, 0] - camera.cx)
        ray[fin] = np.round(ang[fin] / (2 * np.pi / grid.angle_rad.size)).astype(int) % grid.angle_rad.size
        r_px = np.hypot(pix[:, 0] - camera.cx, pix[:, 1] - camera.cy)
        mv = np.flatnonzero(label == MOVING)
        groups_k = _groups(pts[mv], found, dparams) if mv.size else np.zeros(0, dtype=int)
        for r in miss_rows:
            g = {"x": gt.x[r], "y": gt.y[r], "radius": gt.radius[r]}
            cause = _miss_cause(
                k, actor_of[str(gt.object_id[r])], g, truth, (label, ray, r_px), found, groups_k, sim, poses[k],
                float(k / fps), camera, a,
            )  # fmt: skip
            speed = _speeds(gt, r, fps)
            pairs.append({**base, "range": float(np.hypot(g["x"], g["y"])), "cause": cause, **speed})
        for j in false_k:
            q = j - start[k]
            sel = mv[groups_k == q]
            cls = _false_class(k, truth, ray[sel], r_px[sel], ang[sel], sim, poses[k], camera, rim_px, a)
            falses.append({**base, "range": float(table.range_m[j]), "cls": cls})
    n_a = len(pairs)
    n_o = len(falses)
    n_c = sum(p["cause"] == "hit" for p in pairs)
    if (n_a, n_o, n_c) != (score.N_A, score.N_O, score.N_C):
        raise RuntimeError(f"seed {seed}: accounted {(n_a, n_o, n_c)} != scored {(score.N_A, score.N_O, score.N_C)}")
    return {"pairs": pairs, "false": falses, "N": (score.N_A, score.N_O, score.N_C)}


def _speeds(gt, row: int, fps: float) -> dict:
    """The object's speed over the floor relative to the robot and its radial part [m/s] at ``row``."""
    same = np.flatnonzero(gt.object_id == gt.object_id[row])
    f = gt.frame[same]
    k = int(np.searchsorted(f, gt.frame[row]))
    lo, hi = same[max(k - 1, 0)], same[min(k + 1, len(same) - 1)]
    dt = max(int(gt.frame[hi] - gt.frame[lo]), 1) / fps
    v = np.array([gt.x[hi] - gt.x[lo], gt.y[hi] - gt.y[lo]]) / dt
    p = np.array([gt.x[row], gt.y[row]])
    radial = float(abs(v @ p) / max(np.hypot(*p), 1e-6))
    return {"rel_speed": float(np.hypot(*v)), "radial_speed": radial}


MISS_GROUPS = (("hidden", "hidden"), ("beyond 1st", "seen, beyond"), ("no ray", "seen, but"),
               ("segmentation", "segmentation"), ("static", "on the person"), ("grouping", "moving"))  # fmt: skip
FALSE_GROUPS = (("mover", ("on a mover", "beside a mover")), ("junction", ("occlusion",)),
                ("base/wall at", ("static base", "wall base")), ("above floor", ("above the floor",)),
                ("floor", ("floor",)))  # fmt: skip
FACTORS = (
    ("turn rate [rad/s]", "turn", (0.0, 0.3, 0.7, np.inf)),
    ("range [m]", "range", (0.0, 1.5, 2.5, 3.5, 5.0, np.inf)),
    ("glossy floor", "glossy_floor", (0, 1, 2)),
    ("cast shadows", "cast_shadows", (0.0, 1e-9, 0.5, np.inf)),
)


def _pct(n: int, d: int) -> str:
    return f"{n / d:.2f}" if d else "-"


def _bin_name(edges, i: int) -> str:
    lo, hi = edges[i], edges[i + 1]
    if edges == (0, 1, 2):
        return ("no", "yes")[i]
    if hi == 1e-9:
        return "0"
    return f">= {lo:g}" if not np.isfinite(hi) else f"{lo:g}-{hi:g}"


def print_tables(total: dict, seeds: list[int], a) -> None:
    """The Markdown tables: misses by cause, false detections by class and robot motion, both by factor."""
    pairs, falses = total["pairs"], total["false"]
    n_a, n_o, n_c = (int(v) for v in total["N"])
    misses = Counter(p["cause"] for p in pairs if p["cause"] != "hit")
    n_miss = n_a - n_c
    print(f"Seeds {seeds[0]}-{seeds[-1]} ({len(seeds)}): N_A {n_a}, N_O {n_o}, N_C {n_c}; "
          f"R {_pct(n_c, n_a)}, P {_pct(n_c, n_o)} (the experiment's counts, checked per seed).\n")  # fmt: skip
    print(f"Misses by cause ({n_miss}):\n\n| cause | misses | share of misses | share of N_A |\n|---|---|---|---|")
    for cause, n in sorted(misses.items(), key=lambda kv: -kv[1]):
        print(f"| {cause} | {n} | {_pct(n, n_miss)} | {_pct(n, n_a)} |")
    hidden = sum(n for c, n in misses.items() if c.startswith("hidden"))
    beyond = misses["seen, beyond a nearer boundary (over a low object)"]
    print(f"\nUpper bound on R for any detector of floor contacts: 1 - hidden / N_A = {_pct(n_a - hidden, n_a)}; "
          f"for one that reads only the first boundary on each ray: {_pct(n_a - hidden - beyond, n_a)}.\n")  # fmt: skip
    st = [p for p in pairs if p["cause"].startswith("on the person")]
    if st:
        print("Misses classified static, by range and speed relative to the robot (radial share of that speed):\n")
        sp = (0.0, 0.5, 1.0, 2.0, np.inf)
        rg = FACTORS[1][2]
        print("| range [m] | " + " | ".join(f"{_bin_name(sp, i)} m/s" for i in range(len(sp) - 1)) + " | radial |")
        print("|---" * (len(sp) + 1) + "|")
        for i in range(len(rg) - 1):
            sel = [p for p in st if rg[i] <= p["range"] < rg[i + 1]]
            if not sel:
                continue
            cnt = [sum(sp[j] <= p["rel_speed"] < sp[j + 1] for p in sel) for j in range(len(sp) - 1)]
            rad = np.median([p["radial_speed"] / max(p["rel_speed"], 1e-6) for p in sel])
            print(f"| {_bin_name(rg, i)} | " + " | ".join(str(c) for c in cnt) + f" | {rad:.2f} |")
        print()
    fc = Counter(f["cls"] for f in falses if f["cls"] != "matched")
    n_false = n_o - n_c
    print(f"False detections by class ({n_false}) and robot motion:\n")
    print("| class | false | share | turning | driving | stopped |\n|---|---|---|---|---|---|")
    for cls, n in sorted(fc.items(), key=lambda kv: -kv[1]):
        by = Counter(f["motion"] for f in falses if f["cls"] == cls)
        print(f"| {cls} | {n} | {_pct(n, n_false)} | {by['turning']} | {by['driving']} | {by['stopped']} |")
    by = Counter(f["motion"] for f in falses if f["cls"] != "matched")
    print(f"| all | {n_false} | 1.00 | {by['turning']} | {by['driving']} | {by['stopped']} |\n")
    mg = " | ".join(g for g, _ in MISS_GROUPS)
    fg = " | ".join(g for g, _ in FALSE_GROUPS)
    for name, key, edges in FACTORS:
        print(f"By {name} (misses and false detections per group; R and P of the bin):\n")
        print(
            f"| {name} | N_A | R | {mg} | N_O | P | {fg} |\n"
            + "|---" * (7 + len(MISS_GROUPS) + len(FALSE_GROUPS))
            + "|"
        )
        for i in range(len(edges) - 1):
            ps = [p for p in pairs if edges[i] <= p[key] < edges[i + 1]]
            fs = [f for f in falses if edges[i] <= f[key] < edges[i + 1]]
            if not ps and not fs:
                continue
            hits = sum(p["cause"] == "hit" for p in ps)
            tp = sum(f["cls"] == "matched" for f in fs)
            mcol = [sum(p["cause"].startswith(pre) for p in ps) for _, pre in MISS_GROUPS]
            fcol = [sum(f["cls"].startswith(pre) for f in fs) for _, pre in FALSE_GROUPS]
            print(f"| {_bin_name(edges, i)} | {len(ps)} | {_pct(hits, len(ps))} | " + " | ".join(map(str, mcol))
                  + f" | {len(fs)} | {_pct(tp, len(fs))} | " + " | ".join(map(str, fcol)) + " |")  # fmt: skip
        print()


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--results", required=True, type=Path, help="DIR/EXPERIMENT of a probdet compare run")
    ap.add_argument("--method", required=True, help="the method's label in the experiment")
    ap.add_argument("--seeds", type=int, nargs="+", default=None, help="default: every seed of the run")
    ap.add_argument("--beyond-px", type=float, default=2.0, help="a point within this of the true boundary is at it")
    ap.add_argument("--jump-px", type=float, default=3.0, help="a true boundary jump this large is a junction")
    ap.add_argument("--window-px", type=float, default=15.0, help="the tracking window's side [px]")
    ap.add_argument("--max-range", type=float, default=5.0)
    a = ap.parse_args()
    try:
        summary = json.loads((a.results / "summary.json").read_text())
    except (OSError, ValueError) as exc:
        raise SystemExit(f"{a.results / 'summary.json'}: cannot read ({exc})") from None
    spec = {m["label"]: m for m in summary["config"]["methods"]}
    if a.method not in spec:
        raise SystemExit(f"{a.results / 'summary.json'}: no method '{a.method}' (has {', '.join(spec)})")
    seeds = a.seeds if a.seeds is not None else summary["seeds"]
    total = {"pairs": [], "false": [], "N": np.zeros(3, dtype=int)}
    for s in seeds:
        cell = a.results / "cells" / f"random--{a.method}--s{s}"
        try:
            res = account_seed(a.results / "sequences" / f"random-s{s}", cell, spec[a.method]["method"],
                               spec[a.method]["params"], s, a)  # fmt: skip
        except InputError as exc:
            raise SystemExit(f"probdet: error: {exc}") from None
        total["pairs"] += res["pairs"]
        total["false"] += res["false"]
        total["N"] += res["N"]
        c = Counter(p["cause"] for p in res["pairs"])
        print(f"seed {s}: N_A {res['N'][0]} N_O {res['N'][1]} N_C {res['N'][2]} misses {res['N'][0] - c['hit']}",
              file=sys.stderr, flush=True)  # fmt: skip
    print_tables(total, seeds, a)


if __name__ == "__main__":
    main()
