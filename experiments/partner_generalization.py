"""E1 and E2 of both partner methods on randomised interaction logs, binned by the logs' factors (issue 21).

Simulates ``interaction_random`` seeds in memory (the draw of each is what ``scenario.yaml`` holds), runs the
paper's friendliness space map and our evidence grid with the default sensor model (neither is told the seed's
sensors), scores them as ``probdet evaluate-partner`` does, and prints Markdown: pooled E1, E2 and per factor bin
(caller distance, call modality, sensor rates). Design seeds are 0-199; the sealed test seeds 10000-10199 are run
once, to report.

    .venv/bin/python experiments/partner_generalization.py --first-seed 0 --seeds 200     # design
    .venv/bin/python experiments/partner_generalization.py --first-seed 10000 --seeds 200  # sealed test, once
"""

from __future__ import annotations

import math
from dataclasses import asdict

from probdet.experiments.partner_factors import bin_partner_counts, binned_table
from probdet.experiments.seed_map import map_seeds, seed_range
from probdet.metrics.partner_files import score_track
from probdet.partner import run_method
from probdet.partner.model import SensorModel
from probdet.sim.interaction_random import generate_random

METHODS = ("paper", "evidence")


def one(seed: int) -> tuple[dict, dict[str, dict[str, int]]]:
    r = generate_random(seed)
    run = r.sim.as_run()
    model = SensorModel()
    out = {}
    for m in METHODS:
        s = score_track(run, run_method(m, run.events, run.meta.cells, model, run.steps_t))
        out[m] = {"T_lab": s.T_lab, "T_rob": s.T_rob, "T_out": s.T_out, "T_exist": s.T_exist}
    return asdict(r.draw), out


def main(argv: list[str] | None = None) -> int:
    seeds, jobs = seed_range(__doc__.splitlines()[0], argv)
    res = map_seeds(one, seeds, jobs)
    tot = {m: {"T_lab": 0, "T_rob": 0, "T_out": 0, "T_exist": 0} for m in METHODS}
    for _, c in res:
        for m in METHODS:
            for k in tot[m]:
                tot[m][k] += c[m][k]
    print(f"interaction_random seeds {seeds.start}-{seeds.stop - 1} ({len(res)} runs), pooled:\n")
    print("| method | T_lab | E1 | T_out | E2 |\n|---|---|---|---|---|")
    for m in METHODS:
        t = tot[m]
        e1 = t["T_rob"] / t["T_lab"] if t["T_lab"] else math.nan
        e2 = t["T_exist"] / t["T_out"] if t["T_out"] else math.nan
        print(f"| {m} | {t['T_lab']} | {e1:.3f} | {t['T_out']} | {e2:.3f} |")
    print()
    print(binned_table(bin_partner_counts((f, m, c[m]) for f, c in res for m in METHODS), METHODS))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
