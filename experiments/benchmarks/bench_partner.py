"""Events per second of both partner methods (paper's map, evidence grid) against event density.

A 60 s interaction log at a given density: the events of the first 60 s of a simulated
``interaction_default`` scene (seed 0) plus clutter reports of all four functions, drawn in
memory (FORMATS.md fields: faces with bearing and range, uniform over the face's area; sound
with a bearing; speech with neither; touches on one of the eight body sensors with a random
stimulus), in the proportions 50 % face, 35 % sound, 5 % speech, 10 % touch. Clutter time
stamps lie on the simulator's 0.1 s frame grid, as a camera's or a microphone array's reports
do; ``--jitter`` gives every event its own microsecond time stamp instead (no two events share
a frame: the worst case for batching). The log is built before timing; file reading is not
timed. Prints, per method and density, the median wall and CPU time of a whole run over
``--repeats`` runs (the machine may be shared: CPU time is the steadier figure), events per
second, microseconds per event, and the time per event relative to the lowest density (1.0
is linear; below 1 the per-frame overhead is shared by more events). Then the 200k-events
case against its 10 s target.

Run:  python experiments/benchmarks/bench_partner.py [--per-minute 1000 10000 100000] [--repeats 3]
          [--big 200000] [--jitter]
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from probdet.partner import run_method
from probdet.partner.map_cells import Cells
from probdet.partner.model import FACE, SOUND, SPEECH, TACTILE, Events, SensorModel
from probdet.sim.interaction_generator import generate_interaction

DURATION_S = 60.0
MIX = {FACE: 0.5, SOUND: 0.35, SPEECH: 0.05, TACTILE: 0.10}
TARGET_S = 10.0


def dense_log(n_events: int, rng: np.random.Generator, *, jitter: bool = False) -> Events:
    """A ``DURATION_S`` log of ``n_events`` events: a simulated scene's events plus clutter."""
    model = SensorModel()
    base = generate_interaction("interaction_default", 0).events
    keep = base.t <= DURATION_S
    m = max(n_events - int(keep.sum()), 0)
    k = rng.choice(list(MIX), size=m, p=list(MIX.values()))
    t = np.round(rng.uniform(0.0, DURATION_S, m), 1)
    bearing = rng.uniform(-math.pi, math.pi, m)
    sensors = np.asarray(model.functions.tactile.sensor_bearings_rad)
    bearing = np.where(k == TACTILE, rng.choice(sensors, m), bearing)
    bearing = np.where(k == SPEECH, np.nan, bearing)
    face_r = model.functions.face.range_m * np.sqrt(rng.uniform(0.01, 1.0, m))
    range_m = np.where(k == FACE, face_r, np.nan)
    stimulus = np.where(k == TACTILE, rng.choice([-1, 1], m), 0)
    T = np.concatenate([base.t[keep], t])
    K = np.concatenate([base.function[keep], k])
    order = np.lexsort((K, T))
    T = T[order]
    if jitter:  # every event its own microsecond, in the same order
        T = np.sort(rng.choice(int(DURATION_S * 1e6), size=T.size, replace=False)) * 1e-6
    return Events(
        t=T,
        function=K[order],
        bearing_rad=np.concatenate([base.bearing_rad[keep], bearing])[order],
        range_m=np.concatenate([base.range_m[keep], range_m])[order],
        stimulus=np.concatenate([base.stimulus[keep], stimulus])[order],
    )


def time_run(method: str, events: Events, repeats: int) -> tuple[float, float]:
    """Median wall and CPU time [s] of ``repeats`` whole runs of ``method`` over ``events``."""
    cells, model = Cells.default(), SensorModel()
    steps = np.arange(int(DURATION_S) + 1, dtype=float)
    wall, cpu = [], []
    for _ in range(repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        run_method(method, events, cells, model, steps)
        wall.append(time.perf_counter() - t0)
        cpu.append(time.process_time() - c0)
    return float(np.median(wall)), float(np.median(cpu))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument(
        "--per-minute",
        type=int,
        nargs="+",
        default=[1000, 10000, 100000],
        help="event densities [events per minute] (default 1k, 10k, 100k)",
    )
    ap.add_argument("--repeats", type=int, default=3, help="runs per measurement (median)")
    ap.add_argument("--big", type=int, default=200000, help="events of the target case (0: skip)")
    ap.add_argument("--jitter", action="store_true", help="every event its own time stamp (no batching)")
    args = ap.parse_args()
    rng = np.random.default_rng(2222)
    logs = {n: dense_log(n, rng, jitter=args.jitter) for n in args.per_minute}
    print(
        f"{DURATION_S:g} s logs, medians of {args.repeats} runs"
        + (", one time stamp per event" if args.jitter else ", clutter on a 0.1 s frame grid")
    )
    for method in ("paper", "evidence"):
        ref = None
        for n, events in logs.items():
            wall, cpu = time_run(method, events, args.repeats)
            us = 1e6 * cpu / len(events)
            ref = us if ref is None else ref
            print(
                f"{method:8s} {n:>7d} events/min ({len(events):>7d} events): wall {wall:7.2f} s  cpu {cpu:7.2f} s  "
                f"{len(events) / cpu:9.0f} events/s  {us:7.1f} us/event  per-event ratio to "
                f"{args.per_minute[0]}/min {us / ref:5.2f}"
            )
    if args.big:
        events = dense_log(args.big, rng, jitter=args.jitter)
        for method in ("paper", "evidence"):
            wall, cpu = time_run(method, events, args.repeats)
            verdict = "PASS" if cpu < TARGET_S else "FAIL"
            print(
                f"{method:8s} {args.big} events in {DURATION_S:g} s: wall {wall:.2f} s  cpu {cpu:.2f} s  "
                f"(target < {TARGET_S:g} s: {verdict})"
            )


if __name__ == "__main__":
    main()
