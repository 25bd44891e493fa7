"""Wall and CPU time of both partner methods over a one-hour interaction log (issue 21: under 10 s each).

The log is one hour of randomised interaction (``interaction_random`` seeds 0, 1, ... played one after another,
each shifted to start where the previous one ended), built in memory before timing; file reading is not timed.
Both methods run with the default sensor model and a step every second. Prints the log's size, which path the
kernels take (Numba's compiled twins when it is installed, else the numpy forms; ``--numpy`` hides Numba to measure
those), and, per method, the median wall and CPU time over ``--repeats`` runs against the 10 s target. A first run
that compiles the twins (nothing cached on disk yet) is not timed.

Run:  python experiments/benchmarks/bench_partner_hour.py [--hours 1] [--repeats 3] [--numpy]
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

TARGET_S = 10.0


def hour_log(hours: float) -> tuple:
    """Randomised logs played back to back for ``hours``: the events and the log's length [s]."""
    from probdet.partner.model import Events
    from probdet.sim.interaction_random import generate_random

    parts, t0, seed = [], 0.0, 0
    while t0 < 3600.0 * hours:
        sim = generate_random(seed).sim
        e = sim.events
        parts.append((e.t + t0, e.function, e.bearing_rad, e.range_m, e.stimulus))
        t0 += sim.meta.duration_s + 1.0
        seed += 1
    t, f, b, r, s = (np.concatenate(x) for x in zip(*parts, strict=True))
    keep = t <= 3600.0 * hours
    return Events(t=t[keep], function=f[keep], bearing_rad=b[keep], range_m=r[keep], stimulus=s[keep]), 3600.0 * hours


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--hours", type=float, default=1.0)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--numpy", action="store_true", help="hide Numba: time the numpy forms of the kernels")
    args = ap.parse_args(argv)
    if args.numpy:
        sys.modules["numba"] = None  # type: ignore[assignment]  # `import numba` now raises ImportError
    from probdet._jit import numba_available
    from probdet.partner import run_method
    from probdet.partner.map_cells import Cells
    from probdet.partner.model import SensorModel

    events, duration = hour_log(args.hours)
    steps = np.arange(int(duration) + 1, dtype=float)
    print(f"log: {duration:.0f} s, {len(events)} events ({len(events) / duration:.0f}/s), {steps.size} steps")
    print(f"kernels: {'compiled (Numba)' if numba_available() else 'numpy'}")
    cells, model = Cells.default(), SensorModel()
    head = slice(0, int(np.searchsorted(events.t, 60.0)))  # a minute of the log: compiles what is not cached
    warm = type(events)(*(getattr(events, f)[head] for f in ("t", "function", "bearing_rad", "range_m", "stimulus")))
    for method in ("paper", "evidence"):
        run_method(method, warm, cells, model, steps[:61])
        wall, cpu = [], []
        for _ in range(args.repeats):
            t0, c0 = time.perf_counter(), time.process_time()
            run_method(method, events, cells, model, steps)
            wall.append(time.perf_counter() - t0)
            cpu.append(time.process_time() - c0)
        w, c = float(np.median(wall)), float(np.median(cpu))
        verdict = "met" if c < TARGET_S else "MISSED"
        print(f"{method:9s} wall {w:6.2f} s  cpu {c:6.2f} s  (target {TARGET_S:g} s: {verdict})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
