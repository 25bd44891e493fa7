"""Boundary placement of the simple and paper methods against the simulator's true floor boundary.

For each seed of ``table2_paper_conditions`` (and each base-to-floor contrast asked for) the sequence
is rendered in memory exactly as ``probdet simulate`` writes it, both methods run frame by frame,
and every boundary point a method holds for frame t (after the paper method's relocations) is
compared with the true floor boundary on its ray (:mod:`probdet.sim.truth_boundary`). Prints, per
method and contrast, the fraction of points placed more than ``--beyond-px`` beyond the true
boundary (on the obstacle, away from the robot) and more than that short of it (on the floor).

    python experiments/paper_boundary.py --seeds 0 1 2 --contrast 8 20 40
"""

from __future__ import annotations

import argparse

import numpy as np

from probdet.detectors.base import Frame, make_detector
from probdet.sim.motion import simulate_odometry
from probdet.sim.render import make_rays, render_frame
from probdet.sim.scenarios import paper_conditions
from probdet.sim.simulation import streams, true_poses
from probdet.sim.truth_boundary import floor_seen, true_boundary_radius

# the methods as experiments/paper_conditions.yaml and paper_mechanism.yaml run them
METHODS = {
    "simple": ("simple", {}),
    "paper": ("paper", {"lower_moving": True}),
    "paper_prev_rule": ("paper", {"lower_moving": False}),
    "paper_loop": ("paper", {"lower_moving": True, "chained": True}),  # the paper's processing loop
}


def placement(
    seed: int, contrast: float | None, methods: list[str], beyond_px: float, duration_s: float | None
) -> dict[str, np.ndarray]:
    """Per method: counts (points compared, beyond, short) over the frames that have a t - dt."""
    sim = paper_conditions(seed, contrast=contrast)
    n = sim.n_frames if duration_s is None else min(sim.n_frames, int(round(duration_s * sim.fps)))
    rs = streams(sim.name, sim.seed)
    poses = true_poses(sim)
    odo = simulate_odometry(poses, sim.odometry, rs["odometry"])
    rays = make_rays(sim.camera)
    dets = {m: make_detector(METHODS[m][0], sim.camera, METHODS[m][1], free_space=sim.free_space) for m in methods}
    counts = {m: np.zeros(3, dtype=np.int64) for m in methods}
    t = sim.times()
    cx, cy = sim.camera.cx, sim.camera.cy
    for k in range(n):
        img = render_frame(
            rays,
            sim.scene,
            poses[k],
            float(t[k]),
            gain_bgr=sim.sensor.gain(t[k]),
            noise_sigma=sim.sensor.noise_sigma,
            rng=rs["pixels"],
        )
        truth = None
        for m, det in dets.items():
            det.step(Frame(index=k, t=float(t[k]), image=img, pose=odo[k]))
            if det.front.before(float(t[k]) - det.params.dt_s) is None:
                continue
            if truth is None:
                truth = true_boundary_radius(floor_seen(rays, sim.scene, poses[k], float(t[k])), det.front.grid)
            rec = det.front.records[-1]
            r = np.hypot(rec.boundary_uv[:, 0] - cx, rec.boundary_uv[:, 1] - cy)
            ok = rec.found & np.isfinite(truth)
            counts[m] += [
                int(ok.sum()),
                int((ok & (r > truth + beyond_px)).sum()),
                int((ok & (r < truth - beyond_px)).sum()),
            ]
    return counts


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    ap.add_argument(
        "--contrast",
        type=float,
        nargs="*",
        default=[],
        help="base-to-floor colour distances [grey levels]; none: each seed's own draw",
    )
    ap.add_argument("--methods", nargs="+", default=["simple", "paper", "paper_prev_rule"], choices=sorted(METHODS))
    ap.add_argument("--beyond-px", type=float, default=2.0)
    ap.add_argument("--duration", type=float, default=None, help="seconds of each sequence (default all)")
    a = ap.parse_args()
    print(f"contrast  {'method':>15}  points  beyond(>{a.beyond_px:.0f}px)  short(<-{a.beyond_px:.0f}px)")
    for c in a.contrast or [None]:
        total = {m: np.zeros(3, dtype=np.int64) for m in a.methods}
        for s in a.seeds:
            for m, v in placement(s, c, a.methods, a.beyond_px, a.duration).items():
                total[m] += v
        for m, (n, b, sh) in total.items():
            label = "own" if c is None else f"{c:g}"
            print(f"{label:>8}  {m:>15}  {n:7d}  {b / max(n, 1):.3f} ({b})  {sh / max(n, 1):.3f} ({sh})", flush=True)


if __name__ == "__main__":
    main()
