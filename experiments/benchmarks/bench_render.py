"""Frames per second of the simulator's renderer at 320x240 on one core.

Builds a scenario (default ``table2_pass_robot``, seed 0), precomputes its rays once, then times
``render_frame`` over the sequence's poses (2x2 supersampling, walls, obstacles, actors, shadows,
blur and pixel noise; PNG encoding excluded, timed separately). OpenCV is limited to one thread.
Prints the median time per frame and the median frames per second.

Usage::

    python experiments/benchmarks/bench_render.py [--scenario NAME] [--seed N] [--frames 150]
"""

from __future__ import annotations

import argparse
import time

import cv2
import numpy as np

from probdet.sim.render import make_rays, render_frame
from probdet.sim.scenarios import SCENARIOS
from probdet.sim.simulation import true_poses


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="table2_pass_robot", choices=sorted(SCENARIOS))
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--frames", type=int, default=150)
    args = ap.parse_args()
    cv2.setNumThreads(1)
    sim = SCENARIOS[args.scenario].build(args.seed)
    t0 = time.perf_counter()
    rays = make_rays(sim.camera)
    t_rays = time.perf_counter() - t0
    poses = true_poses(sim)
    times = sim.times()
    rng = np.random.default_rng(0)
    n = min(args.frames, sim.n_frames)
    render_ms, png_ms = [], []
    for k in range(n):
        t0 = time.perf_counter()
        img = render_frame(
            rays,
            sim.scene,
            poses[k],
            float(times[k]),
            gain_bgr=sim.sensor.gain(times[k]),
            noise_sigma=sim.sensor.noise_sigma,
            rng=rng,
        )
        t1 = time.perf_counter()
        cv2.imencode(".png", img)
        t2 = time.perf_counter()
        render_ms.append(1e3 * (t1 - t0))
        png_ms.append(1e3 * (t2 - t1))
    med = float(np.median(render_ms))
    print(
        f"scenario {args.scenario} seed {args.seed}: {sim.camera.width}x{sim.camera.height}, "
        f"supersample {rays.supersample}, {n} frames, ray table {1e3 * t_rays:.1f} ms"
    )
    print(f"render: median {med:.2f} ms/frame = {1e3 / med:.1f} frames/s (p90 {np.percentile(render_ms, 90):.2f} ms)")
    print(f"png encode: median {np.median(png_ms):.2f} ms/frame")


if __name__ == "__main__":
    main()
