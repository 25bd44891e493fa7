"""The floor-distance table: built whole against filled block by block as the frames' colours meet it.

The front end tabulates the floor distance over the colour cube (``probdet.floor.FloorDistanceTable``). The
whole cube is 128^3 cells; under other light (``lit_floor``) each cell costs a shade and a highlight fit per
floor colour. The lazy table computes a block of 8^3 cells the first time a ray sample falls in it. Prints, for
a simulated sequence and each distance (eq. 9 alone, the floor under other light), the median time of the whole
build and of its lookup a frame, the lazy table's time on the first frame and on the later ones (their median and
largest), and the share of the cube it filled; checks that the lazy codes equal the whole table's.

    python experiments/benchmarks/bench_floor_table.py [--scenario random] [--seed 0] [--repeats 3]
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

import numpy as np

from probdet.detectors.frontend import FrontEnd
from probdet.floor import FloorDistanceTable, FloorParams, lit_floor_distance
from probdet.floor.lighting import FloorLight
from probdet.io.sequence import read_sequence
from probdet.sim.scenarios import SCENARIOS


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="random")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        seq = read_sequence(SCENARIOS[args.scenario](args.seed, Path(tmp) / "seq"))
        images = [seq.image(i) for i in range(len(seq))]
    print(f"{args.scenario} seed {args.seed}: {len(images)} frames of {seq.width}x{seq.height}")
    for name, light in (("eq. 9", None), ("under other light", FloorLight(lit_floor=True))):
        fe = FrontEnd(seq.camera, FloorParams(), seq.free_space, history=2, light=light)
        colours = fe.learn(images[0])
        d_max = 2.0 * fe.max_sigma
        if light is None:
            kw = {}
        else:
            sigma = fe.max_sigma
            kw = {"distance": lambda c, fc, lt=light, s=sigma: lit_floor_distance(c, fc, lt, sigma_start=s)}
        packed = [fe.grid.sample_packed(im) for im in images]
        whole, eager, first, rest, worst, filled = [], [], [], [], [], 0.0
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            full = FloorDistanceTable.build(colours, d_max=d_max, **kw)
            whole.append(time.perf_counter() - t0)
            lazy = FloorDistanceTable.build(colours, d_max=d_max, lazy=True, **kw)
            frame_s, eager_s = [], []
            for p in packed:
                t0 = time.perf_counter()
                codes = lazy.code_lookup_packed(p)
                t1 = time.perf_counter()
                ref = full.code_lookup_packed(p)
                eager_s.append(time.perf_counter() - t1)
                frame_s.append(t1 - t0)
                if not np.array_equal(codes, ref):
                    raise SystemExit("the lazy table's codes differ from the whole table's")
            eager.append(float(np.median(eager_s)))
            first.append(frame_s[0])
            rest.append(float(np.median(frame_s[1:])))
            worst.append(max(frame_s[1:]))
            filled = float(lazy.known.mean())
        print(
            f"  {name} ({len(colours.mean)} floor colours): whole table {np.median(whole):.2f} s, then "
            f"{1e3 * np.median(eager):.3f} ms a frame; lazy: first frame "
            f"{1e3 * np.median(first):.1f} ms, later frames median {1e3 * np.median(rest):.3f} ms, largest "
            f"{1e3 * np.median(worst):.1f} ms; {100 * filled:.1f} % of the cube filled"
        )


if __name__ == "__main__":
    main()
