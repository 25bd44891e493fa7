"""Where the evidence grid misses the labelled partner on randomised interaction logs, by situation (issue 21).

For every labelled step (both labelers agree on a partner) the grid's chosen person is missed, counts the step by
what the grid chose (nobody, the other caller, nobody within 0.5 m, someone else) and by the partner's situation:
its call modality, the time since the labelers first named it in this spell, the time since its last face and
last report of any kind (the simulator's event sources), whether it stands still, and its distance. For partners
who call by touch only it also counts every labelled step, chosen or missed, by the phase of the call: before the
first pat, at the robot, stepping back (range growing by more than 0.1 m in the step) and standing back. Design
seeds only.

    .venv/bin/python experiments/partner_losses.py --first-seed 0 --seeds 100
"""

from __future__ import annotations

from collections import Counter

import numpy as np

from probdet.experiments.seed_map import map_seeds, seed_range
from probdet.io.interaction_truth import label_matrix, people_positions
from probdet.metrics.partner import chosen_person
from probdet.metrics.partner_files import estimated_position_m
from probdet.partner import run_method
from probdet.partner.model import FACE, TACTILE, SensorModel
from probdet.sim.interaction_random import generate_random


def _bin(x: float, edges: tuple[float, ...], unit: str) -> str:
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        if lo <= x < hi:
            return f"{lo:g}-{hi:g}{unit}"
    return f">={edges[-1]:g}{unit}" if x >= edges[-1] else "never"


def _touch_phase(touched: bool, range_m: float, receding_m: float) -> str:
    if not touched:
        return "1 before the first pat"
    if receding_m > 0.1:
        return "3 stepping back"
    return "2 at the robot" if range_m < 0.5 else "4 standing back"


def one(seed: int) -> tuple[list[dict], list[tuple[str, str]]]:
    r = generate_random(seed)
    sim, d = r.sim, r.draw
    run = sim.as_run()
    steps = run.steps_t
    track = run_method("evidence", run.events, run.meta.cells, SensorModel(), steps)
    ids, B, R = people_positions(run.people, steps)
    pxy = np.stack([R * np.cos(B), R * np.sin(B)], axis=-1)
    chosen = chosen_person(estimated_position_m(track, run.meta.cells), pxy)
    _, M = label_matrix(run.labels, steps, run.meta.step_s)
    index = {pid: i for i, pid in enumerate(ids)}
    sim_index = {f"p{i + 1}": i for i in range(len(sim.roles))}
    modality = {"p1": d.caller_modality, "p2": d.second_modality if d.second_caller else ""}
    rows = []
    phases = []  # (phase, outcome) of every labelled step of a touch-only partner
    since = {}
    for k, t in enumerate(steps):
        lab = set(M[:, k].tolist())
        agreed = next(iter(lab)) if len(lab) == 1 and next(iter(lab)) else None
        for pid in list(since):
            if pid != agreed:
                since.pop(pid)
        if agreed is None:
            continue
        since.setdefault(pid := agreed, t)
        p = index[pid]
        si = sim_index[pid]
        src = (sim.source == si) & (run.events.t <= t)
        if modality.get(pid) == "touch":
            touched = bool((src & (run.events.function == TACTILE)).any())
            receding = float(R[p, k] - R[p, k - 1]) if k and np.isfinite(R[p, k - 1]) else 0.0
            phases.append((_touch_phase(touched, float(R[p, k]), receding), "chosen" if chosen[k] == p else "missed"))
        if chosen[k] == p:
            continue
        faces = src & (run.events.function == FACE)
        last_face = t - run.events.t[faces].max() if faces.any() else np.inf
        last_any = t - run.events.t[src].max() if src.any() else np.inf
        g = int(np.clip(np.searchsorted(sim.t_grid, t), 1, sim.t_grid.size - 1))
        speed = float(np.hypot(sim.x[si, g] - sim.x[si, g - 1], sim.y[si, g] - sim.y[si, g - 1]))
        speed /= float(sim.t_grid[g] - sim.t_grid[g - 1])
        if track.band[k] < 0:
            what = "nobody chosen"
        elif chosen[k] < 0:
            what = "nobody within 0.5 m"
        else:
            role = sim.roles[sim_index[ids[chosen[k]]]]
            what = "the other caller" if role == "caller" else f"a {role}"
        prev_ok = k > 0 and chosen[k - 1] == p
        rows.append(
            {
                "seed": seed,
                "t": float(t),
                "what": what,
                "modality": modality.get(pid, "?"),
                "since_named": _bin(t - since[pid], (0, 2, 5, 10, 20), " s"),
                "last_face": _bin(last_face, (0, 0.5, 1, 2, 5, 10), " s"),
                "last_report": _bin(last_any, (0, 0.5, 1, 2, 5, 10), " s"),
                "still": "still" if speed < 0.1 else "moving",
                "distance": _bin(float(R[p, k]), (0, 0.5, 0.8, 1.2, 1.6, 2.0, 5.0), " m"),
                "had_it_before": "had it the step before" if prev_ok else "did not",
            }
        )
    return rows, phases


def main(argv: list[str] | None = None) -> int:
    seeds, jobs = seed_range(__doc__.splitlines()[0], argv)
    out = map_seeds(one, seeds, jobs)
    res = [r for rows, _ in out for r in rows]
    phases = Counter(x for _, ph in out for x in ph)
    print(f"interaction_random seeds {seeds.start}-{seeds.stop - 1}: {len(res)} missed labelled steps\n")
    whats = Counter(r["what"] for r in res)
    print("| missed by | steps |\n|---|---|")
    for w, n in whats.most_common():
        print(f"| {w} | {n} |")
    for key in ("modality", "since_named", "last_face", "last_report", "still", "distance", "had_it_before"):
        print(f"\n| {key} | " + " | ".join(w for w, _ in whats.most_common()) + " |")
        print("|---|" + "---|" * len(whats))
        for v in sorted({r[key] for r in res}):
            cnt = [sum(1 for r in res if r[key] == v and r["what"] == w) for w, _ in whats.most_common()]
            print(f"| {v} | " + " | ".join(str(c) for c in cnt) + " |")
    print("\nPartners who call by touch only, every labelled step by the phase of the call:\n")
    print("| phase | steps | chosen | missed |\n|---|---|---|---|")
    for ph in sorted({k for k, _ in phases}):
        n_ok, n_miss = phases[(ph, "chosen")], phases[(ph, "missed")]
        print(f"| {ph[2:]} | {n_ok + n_miss} | {n_ok} | {n_miss} |")
    worst = Counter(r["seed"] for r in res).most_common(10)
    print("\nworst seeds: " + ", ".join(f"{s} ({n})" for s, n in worst))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
