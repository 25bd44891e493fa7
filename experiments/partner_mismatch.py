"""The evidence grid on logs from sensors other than the ones it assumes.

A robot's face detector may run at 10 frames/s or 2.5, find faces less often, and its sound
localisation may scan faster; the grid's silence model assumes the rates of
``models/sensors/default.yaml``. This generates the interaction scenarios with a changed sensor
model and runs the evidence grid twice on each log, once with the default model (what ``probdet
partner`` does without ``--sensors``) and once with the true one, and prints pooled E1 and E2.

    .venv/bin/python experiments/partner_mismatch.py --seeds 5
"""

from __future__ import annotations

import argparse
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace

import numpy as np

from probdet.metrics.partner_files import score_track
from probdet.partner import run_method
from probdet.partner.model import SensorModel
from probdet.sim.interaction_generator import FIXED_SCENARIOS as INTERACTION_SCENARIOS
from probdet.sim.interaction_generator import generate_interaction

#: name -> (what changes, the changed model)
VARIANTS = ("default", "face 10 Hz", "face 2.5 Hz", "face found 60 %", "sound 10 Hz")


def variant(name: str) -> SensorModel:
    """The sensor model of ``name``: the functions changed, and the grid's rates to match."""
    m = SensorModel()
    F, E = m.functions, m.evidence.functions
    if name == "default":
        return m
    if name.startswith("face") and name.endswith("Hz"):
        hz = float(name.split()[1])
        return replace(
            m,
            functions=replace(F, face=replace(F.face, scan_hz=hz)),
            evidence=replace(
                m.evidence,
                functions=replace(
                    E, face=replace(E.face, report_rate_hz=hz * F.face.detection_prob, silence_grace_s=1.0 / hz)
                ),
            ),
        )
    if name == "face found 60 %":
        p = 0.6
        return replace(
            m,
            functions=replace(
                F,
                face=replace(
                    F.face,
                    detection_prob=p,
                    detection_prob_at_range=F.face.detection_prob_at_range * p / F.face.detection_prob,
                ),
            ),
            evidence=replace(m.evidence, functions=replace(E, face=replace(E.face, report_rate_hz=F.face.scan_hz * p))),
        )
    if name == "sound 10 Hz":
        hz = 10.0
        return replace(
            m,
            functions=replace(F, sound=replace(F.sound, scan_hz=hz)),
            evidence=replace(
                m.evidence,
                functions=replace(
                    E, sound=replace(E.sound, report_rate_hz=hz * F.sound.detection_prob, silence_grace_s=1.0 / hz)
                ),
            ),
        )
    raise ValueError(name)


def _one(job: tuple[str, str, int]) -> tuple[str, np.ndarray]:
    """(variant, [T_lab, T_rob, T_out, T_exist] with the default model, then with the true one)."""
    name, scenario, seed = job
    true = variant(name)
    sim = generate_interaction(scenario, seed, true)
    run = sim.as_run(scenario)
    out = []
    for model in (SensorModel(), true):
        sc = score_track(run, run_method("evidence", run.events, run.meta.cells, model, run.steps_t))
        out.append([sc.T_lab, sc.T_rob, sc.T_out, sc.T_exist])
    return name, np.array(out)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=5, help="seeds 0 .. N-1 of every interaction scenario (default 5)")
    ap.add_argument("--jobs", type=int, default=2, help="processes (default 2)")
    args = ap.parse_args(argv)
    if args.seeds < 1 or args.jobs < 1:
        ap.error("--seeds and --jobs must be >= 1")
    jobs = [(v, s, k) for v in VARIANTS for s in INTERACTION_SCENARIOS for k in range(args.seeds)]
    tot = {v: np.zeros((2, 4), dtype=int) for v in VARIANTS}
    with ProcessPoolExecutor(args.jobs) as ex:
        for name, t in ex.map(_one, jobs):
            tot[name] += t
    print(f"Evidence grid, {len(INTERACTION_SCENARIOS)} scenarios x {args.seeds} seeds, pooled:\n")
    print("| logs made with | E1, default model | E2, default model | E1, true model | E2, true model |")
    print("|---|---|---|---|---|")
    for name, t in tot.items():
        d, r = t
        cells = [f"{d[1] / d[0]:.3f}", f"{d[3] / d[2]:.3f}"]
        cells += ["", ""] if name == "default" else [f"{r[1] / r[0]:.3f}", f"{r[3] / r[2]:.3f}"]
        print(f"| {name} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
