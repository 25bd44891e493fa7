"""Frames per second of the detectors on a simulated 320x240 sequence, PNG decoding excluded.

Prints the median per-frame time of each method and, for the paper method, the split between
Lucas-Kanade and everything else (floor distance, ray scan, CE, re-detection, grouping).

    python experiments/benchmarks/bench_detectors.py [--scenario table2_pass_robot] [--repeats 3]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

import probdet.tracking as tracking
from probdet.detectors import Frame, make_detector
from probdet.io.sequence import read_sequence
from probdet.sim.scenarios import SCENARIOS


def timed_lk():
    """Wrap track_points in the detector modules to accumulate its time."""
    import probdet.detectors.paper as paper_mod
    import probdet.detectors.probabilistic as prob_mod

    spent = [0.0]
    orig = tracking.track_points

    def wrapper(*a, **k):
        t0 = time.perf_counter()
        out = orig(*a, **k)
        spent[0] += time.perf_counter() - t0
        return out

    paper_mod.track_points = wrapper
    prob_mod.track_points = wrapper
    return spent


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="table2_pass_robot")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--methods", default="paper,simple,probabilistic,previous")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        seq = read_sequence(SCENARIOS[args.scenario](args.seed, Path(tmp) / "seq"))
        frames = [Frame(int(seq.odometry.frame[i]), float(seq.odometry.t[i]), seq.image(i),
                        seq.odometry.pose[i]) for i in range(len(seq))]
    # the reference of issue 4: Lucas-Kanade of 360 boundary-like points, forward and backward
    from probdet.detectors.frontend import FloorParams, FrontEnd
    from probdet.tracking import LKParams

    fe = FrontEnd(seq.camera, FloorParams(), seq.free_space, history=2)
    grays = [fe.tracking_image(f.image) for f in frames]
    ang = np.radians(np.arange(360))
    r = 0.5 * (seq.camera.r_min_px + seq.camera.r_max_px)
    pts = np.stack([seq.camera.cx + r * np.cos(ang), seq.camera.cy + r * np.sin(ang)], axis=1)
    lk_ref = []
    for _ in range(args.repeats):
        t0 = time.perf_counter()
        for a, b in zip(grays[:-1], grays[1:], strict=True):
            tracking.track_points(a, b, pts, LKParams())
        lk_ref.append((time.perf_counter() - t0) / (len(grays) - 1))
    lk360 = 1e3 * float(np.median(lk_ref))
    spent = timed_lk()
    print(f"{args.scenario} seed {args.seed}: {len(frames)} frames of {seq.width}x{seq.height}")
    print(f"  Lucas-Kanade of 360 points, forward-backward: {lk360:.2f} ms (budget for the rest: "
          f"{lk360 / 4:.2f} ms)")
    per_frame = {}
    for method in args.methods.split(","):
        runs, lk_share = [], []
        for _ in range(args.repeats):
            det = make_detector(method, seq.camera, {}, free_space=seq.free_space)
            det.step(frames[0])  # floor learning happens once, on the first frame
            spent[0] = 0.0
            t0 = time.perf_counter()
            for f in frames[1:]:
                det.step(f)
            total = time.perf_counter() - t0
            runs.append(total / (len(frames) - 1))
            lk_share.append(spent[0] / (len(frames) - 1))
        ms = 1e3 * float(np.median(runs))
        lk = 1e3 * float(np.median(lk_share))
        per_frame[method] = ms
        line = f"  {method:14s} {ms:6.2f} ms/frame  {1e3 / ms:6.1f} frames/s"
        if method != "previous":
            line += (f"   Lucas-Kanade {lk:5.2f} ms, the rest {ms - lk:5.2f} ms "
                     f"({(ms - lk) / lk360:.2f} x LK of 360 points)")
        print(line)
    if "paper" in per_frame and "probabilistic" in per_frame:
        print(f"  probabilistic / paper per-frame time: {per_frame['probabilistic'] / per_frame['paper']:.2f}")


if __name__ == "__main__":
    main()
