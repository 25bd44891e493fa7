"""Memory of a long stream through ``Detector.step``: a simulated sequence replayed in a loop.

One hour at 30 fps is 108,000 frames. A short simulated sequence is rendered once and replayed
lap after lap with time and odometry continuing (each lap's poses are composed onto the end pose
of the previous lap), frame by frame through :class:`probdet.stream.StreamingDetector`, whose
``step(image, t, pose)`` calls the detector's ``step``. The peak resident set size is read from
``/proc/self/status`` (``VmHWM``) after the first minute of stream (1,800 frames: every buffer
has been allocated and the detector's history is full) and at the end; the growth between the
two must stay under 50 MB. Prints the resident size every ``--report-every`` frames, the median
time per frame, and PASS or FAIL (exit status 1 on FAIL).

Run:  python experiments/benchmarks/bench_stream.py [--method paper|probabilistic|...]
          [--frames 108000] [--scenario table2_pass_robot] [--seed 0] [--report-every 9000]
"""

from __future__ import annotations

import argparse
import gc
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from probdet.detectors.base import detector_names
from probdet.geometry import rot2, wrap_angle_rad
from probdet.io.sequence import read_sequence
from probdet.sim.scenarios import SCENARIOS
from probdet.stream import StreamingDetector

FIRST_MINUTE_FRAMES = 1800
LIMIT_MB = 50.0


def memory_mb() -> tuple[float, float]:
    """(current, peak) resident set size of this process [MB], from /proc/self/status."""
    fields = {}
    with open("/proc/self/status") as fh:
        for line in fh:
            key, _, value = line.partition(":")
            if key in ("VmRSS", "VmHWM"):
                fields[key] = float(value.split()[0]) / 1024.0  # kB -> MB
    return fields["VmRSS"], fields["VmHWM"]


def compose(base: np.ndarray, rel: np.ndarray) -> np.ndarray:
    """Poses (N, 3) of ``rel`` (relative to the lap's first pose) applied on top of pose ``base`` (3,)."""
    xy = base[:2] + rel[:, :2] @ rot2(base[2]).T
    return np.column_stack([xy, wrap_angle_rad(base[2] + rel[:, 2])])


def lap_relative(pose: np.ndarray) -> np.ndarray:
    """The lap's poses (N, 3) relative to its first pose, in that pose's frame."""
    p0 = pose[0]
    d = (pose[:, :2] - p0[:2]) @ rot2(-p0[2]).T
    return np.column_stack([d, wrap_angle_rad(pose[:, 2] - p0[2])])


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--method", default="paper", choices=detector_names())
    ap.add_argument("--frames", type=int, default=108_000, help="frames to stream (default: one hour)")
    ap.add_argument("--scenario", default="table2_pass_robot", choices=sorted(SCENARIOS))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--report-every", type=int, default=9000, metavar="N")
    args = ap.parse_args()
    if args.frames <= FIRST_MINUTE_FRAMES:
        ap.error(f"--frames must exceed the first minute ({FIRST_MINUTE_FRAMES} frames)")

    with tempfile.TemporaryDirectory() as tmp:
        seq = read_sequence(SCENARIOS[args.scenario](args.seed, Path(tmp) / "seq"))
        images = [seq.image(i) for i in range(len(seq))]
    n, dt = len(images), 1.0 / seq.fps
    t_lap = seq.odometry.t - seq.odometry.t[0]
    rel = lap_relative(np.asarray(seq.odometry.pose, dtype=float))
    # the next lap starts one frame step beyond the end of this one
    step_rel = lap_relative(np.asarray(seq.odometry.pose[-2:], dtype=float))[1]
    print(
        f"{args.method}: {args.frames} frames ({args.frames / seq.fps / 60:.1f} min of stream) from "
        f"{args.scenario} seed {args.seed}, {n} frames a lap ({n / seq.fps:.1f} s), "
        f"{images[0].shape[1]}x{images[0].shape[0]} px"
    )

    det = StreamingDetector(args.method, seq.camera, free_space=seq.free_space)
    base = np.zeros(3)
    lap_poses = compose(base, rel)
    times = np.empty(args.frames)  # preallocated: the benchmark itself must not grow
    n_det = 0
    baseline = None
    t_start = time.perf_counter()
    for k in range(args.frames):
        lap, i = divmod(k, n)
        if i == 0 and lap > 0:
            base = compose(lap_poses[-1], step_rel[None, :])[0]
            lap_poses = compose(base, rel)
        t = lap * (t_lap[-1] + dt) + t_lap[i]
        t0 = time.perf_counter()
        n_det += len(det.step(images[i], t, lap_poses[i]))
        times[k] = time.perf_counter() - t0
        if k + 1 == FIRST_MINUTE_FRAMES:
            gc.collect()
            baseline = memory_mb()
            print(f"  after the first minute: RSS {baseline[0]:.1f} MB, peak {baseline[1]:.1f} MB")
        if (k + 1) % args.report_every == 0 or k + 1 == args.frames:
            rss, peak = memory_mb()
            print(
                f"  frame {k + 1:>6} ({(k + 1) / seq.fps / 60:5.1f} min): RSS {rss:7.1f} MB, peak "
                f"{peak:7.1f} MB, median {1e3 * float(np.median(times[max(0, k - 999) : k + 1])):.1f} ms/frame, "
                f"{time.perf_counter() - t_start:.0f} s elapsed",
                flush=True,
            )
    assert baseline is not None
    rss, peak = memory_mb()
    growth = peak - baseline[1]
    print(
        f"{args.method}: {n_det} detections; median {1e3 * float(np.median(times)):.2f} ms/frame; "
        f"peak RSS growth after the first minute {growth:.1f} MB (limit {LIMIT_MB:g} MB): "
        f"{'PASS' if growth < LIMIT_MB else 'FAIL'}"
    )
    return 0 if growth < LIMIT_MB else 1


if __name__ == "__main__":
    sys.exit(main())
