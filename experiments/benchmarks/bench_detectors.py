"""Frames per second of the detectors on a simulated 320x240 sequence, PNG decoding excluded.

Prints the median per-frame time of each method and, for the boundary-point methods, the split
between Lucas-Kanade and everything else (floor distance, ray scan, CE, re-detection, grouping).

Each figure is measured with one OpenCV thread (``--threads 1``, how the experiment workers run:
the cores go to sequences in parallel) and with OpenCV's default thread pool (``--threads 0``).

    python experiments/benchmarks/bench_detectors.py [--scenario table2_pass_robot] [--repeats 3]
        [--threads 1,0]
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import cv2
import numpy as np

import probdet.tracking as tracking
from probdet.detectors import Frame, make_detector
from probdet.io.sequence import read_sequence
from probdet.sim.scenarios import SCENARIOS


def timed_lk():
    """Wrap track_points in the detector modules to accumulate its time."""
    import probdet.detectors.paper as paper_mod
    import probdet.detectors.probabilistic.tracks as prob_mod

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
    ap.add_argument(
        "--threads", default="1,0", help="OpenCV thread counts to measure, comma-separated (0: OpenCV's default)"
    )
    ap.add_argument(
        "--variant",
        action="append",
        default=[],
        metavar="LABEL=JSON",
        help="also time the probabilistic method with these parameters, under LABEL "
        '(e.g. motion=\'{"floor": {"motion_test": 0.999}}\'); repeatable',
    )
    args = ap.parse_args()
    args.variants = {}
    for v in args.variant:
        label, _, params = v.partition("=")
        try:
            args.variants[label] = json.loads(params)
        except json.JSONDecodeError as exc:
            ap.error(f"--variant {label}: not JSON: {exc}")
    args.methods = ",".join([args.methods, *args.variants])
    default_threads = cv2.getNumThreads()
    with tempfile.TemporaryDirectory() as tmp:
        seq = read_sequence(SCENARIOS[args.scenario](args.seed, Path(tmp) / "seq"))
        frames = [
            Frame(int(seq.odometry.frame[i]), float(seq.odometry.t[i]), seq.image(i), seq.odometry.pose[i])
            for i in range(len(seq))
        ]
    print(f"{args.scenario} seed {args.seed}: {len(frames)} frames of {seq.width}x{seq.height}")
    for threads in (int(t) for t in args.threads.split(",")):
        cv2.setNumThreads(threads if threads > 0 else default_threads)
        print(f"OpenCV threads: {cv2.getNumThreads()}")
        measure(args, seq, frames)


def measure(args: argparse.Namespace, seq, frames: list[Frame]) -> None:
    """Print the Lucas-Kanade reference and every method's per-frame time at the current threads."""
    # the reference of issue 4: Lucas-Kanade of 360 boundary-like points, forward and backward
    from probdet.detectors.frontend import FrontEnd
    from probdet.floor import FloorParams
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
    print(f"  Lucas-Kanade of 360 points, forward-backward: {lk360:.2f} ms (budget for the rest: {lk360 / 4:.2f} ms)")
    methods = args.methods.split(",")

    def build(label: str):
        if label in args.variants:
            return make_detector("probabilistic", seq.camera, args.variants[label], free_space=seq.free_space)
        return make_detector(label, seq.camera, {}, free_space=seq.free_space)

    for method in methods:  # compile and load what each method compiles before anything is timed
        det = build(method)
        for f in frames[:30]:
            det.step(f)
    runs = {m: [] for m in methods}
    lk_share = {m: [] for m in methods}
    for _ in range(args.repeats):  # the methods take turns, so that a slow spell of the machine hits all
        for method in methods:
            det = build(method)
            det.step(frames[0])  # floor learning happens once, on the first frame
            spent[0] = 0.0
            t0 = time.perf_counter()
            for f in frames[1:]:
                det.step(f)
            runs[method].append((time.perf_counter() - t0) / (len(frames) - 1))
            lk_share[method].append(spent[0] / (len(frames) - 1))
    per_frame = {}
    for method in methods:
        ms = 1e3 * float(np.median(runs[method]))
        lk = 1e3 * float(np.median(lk_share[method]))
        per_frame[method] = ms
        line = f"  {method:14s} {ms:6.2f} ms/frame  {1e3 / ms:6.1f} frames/s"
        if method != "previous":
            line += (
                f"   Lucas-Kanade {lk:5.2f} ms, the rest {ms - lk:5.2f} ms ({(ms - lk) / lk360:.2f} x LK of 360 points)"
            )
        print(line)
    if "paper" in per_frame and "probabilistic" in per_frame:
        ratios = np.array(runs["probabilistic"]) / np.array(runs["paper"])  # within each turn
        print(
            f"  probabilistic / paper per-frame time: {per_frame['probabilistic'] / per_frame['paper']:.2f} "
            f"(the ratio within each turn: median {np.median(ratios):.2f}, range {ratios.min():.2f}-"
            f"{ratios.max():.2f})"
        )
    for label in args.variants:
        if "paper" in per_frame:
            ratios = np.array(runs[label]) / np.array(runs["paper"])
            print(
                f"  {label} / paper per-frame time: {per_frame[label] / per_frame['paper']:.2f} "
                f"(the ratio within each turn: median {np.median(ratios):.2f})"
            )
    if "paper" in per_frame:
        stage_split(args, seq, frames, lk360)


STAGES = [  # (label, module, owner or None for a module function, attribute)
    ("eq. 9 distance along the rays", "probdet.detectors.frontend", "FrontEnd", "distance_codes"),
    ("boundary scan (and re-scan)", "probdet.detectors.frontend", "FrontEnd", "scan"),
    ("tracking image", "probdet.detectors.frontend", "FrontEnd", "tracking_image"),
    ("floor points of the boundary", "probdet.camera", "HyperbolicMirror", "floor_point"),
    ("classification equation", "probdet.detectors.paper", None, "classify_ce"),
    ("grouping", "probdet.detectors.paper", None, "group_points"),
    ("Lucas-Kanade", "probdet.detectors.paper", None, "track_points"),
]


def stage_split(args: argparse.Namespace, seq, frames: list[Frame], lk360: float) -> None:
    """Per-stage time of the paper method (each stage wrapped by a timer; nested stages overlap)."""
    import importlib

    spent: dict[str, float] = {}
    undo = []
    for label, module, owner, attr in STAGES:
        holder = importlib.import_module(module)
        if owner is not None:
            holder = getattr(holder, owner)
        orig = getattr(holder, attr)

        def timed(*a, _orig=orig, _label=label, **k):
            t0 = time.perf_counter()
            out = _orig(*a, **k)
            spent[_label] = spent.get(_label, 0.0) + time.perf_counter() - t0
            return out

        setattr(holder, attr, timed)
        undo.append((holder, attr, orig))
    try:
        runs = []
        for _ in range(args.repeats):
            det = make_detector("paper", seq.camera, {}, free_space=seq.free_space)
            det.step(frames[0])
            spent.clear()
            t0 = time.perf_counter()
            for f in frames[1:]:
                det.step(f)
            runs.append(
                (
                    {k: 1e3 * v / (len(frames) - 1) for k, v in spent.items()},
                    1e3 * (time.perf_counter() - t0) / (len(frames) - 1),
                )
            )
    finally:
        for holder, attr, orig in undo:
            setattr(holder, attr, orig)
    print("  paper, per stage (median ms/frame; floor points run inside the CE too):")
    for label, *_ in STAGES:
        ms = float(np.median([r[0].get(label, 0.0) for r in runs]))
        print(f"    {label:32s} {ms:5.3f} ms  ({ms / lk360:.2f} x LK of 360 points)")


if __name__ == "__main__":
    main()
