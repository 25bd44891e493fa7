"""E1 and E2 (paper eqs. 13, 14) of both partner methods on the simulated interaction scenarios.

Runs every interaction scenario for seeds F .. F+N-1 (``--first-seed F``, default 0; design
on 0-9, confirm on the held-out 10-19), scores the paper's friendliness space map and our
evidence grid exactly as ``probdet evaluate-partner`` does, and prints Markdown: the
results table (E pooled over the runs, i.e. sums of T over sums of T, and the spread of the
per-run values) and where each method goes wrong, by situation.

    .venv/bin/python experiments/partner_results.py --seeds 10
    .venv/bin/python experiments/partner_results.py --seeds 10 --first-seed 10   # held out
"""

from __future__ import annotations

import argparse
import collections
import math

import numpy as np

from probdet.io.interaction import Interaction
from probdet.io.interaction_truth import label_matrix, people_positions
from probdet.metrics.partner_files import score_track
from probdet.partner import METHODS, run_method
from probdet.partner.model import FACE, SensorModel
from probdet.sim.interaction_generator import FIXED_SCENARIOS as INTERACTION_SCENARIOS
from probdet.sim.interaction_generator import generate_interaction

PAPER = {"E1": 0.95, "E2": 0.87}


def failures(run: Interaction, roles: tuple[str, ...], track) -> tuple[collections.Counter, collections.Counter]:
    """Why the robot missed a labelled partner (E1) and why a chosen cell was empty (E2)."""
    cells = run.meta.cells
    steps = run.steps_t
    ids, B, R = people_positions(run.people, steps)
    pb, ps = cells.cell_of(B, R)
    labelers, M = label_matrix(run.labels, steps, run.meta.step_s)
    role = [roles[int(pid[1:]) - 1] for pid in ids]
    e1, e2 = collections.Counter(), collections.Counter()
    S = cells.n_sectors
    for k in range(len(steps)):
        b, s = int(track.band[k]), int(track.sector[k])
        inside = [q for q in range(len(ids)) if b >= 0 and pb[q, k] == b and ps[q, k] == s]
        if M[0, k] and all(M[i, k] == M[0, k] for i in range(len(labelers))):
            p = ids.index(M[0, k])
            if b < 0:
                e1["nobody selected"] += 1
            elif p not in inside:
                ds = min((ps[p, k] - s) % S, (s - ps[p, k]) % S) if ps[p, k] >= 0 else S
                if inside:
                    e1[f"another person ({role[inside[0]]})"] += 1
                elif ds == 1 and pb[p, k] == b:
                    e1["the partner's neighbouring sector"] += 1
                elif ds == 0 and abs(int(pb[p, k]) - b) == 1:
                    e1[f"the partner's sector, {cells.band_names[b]} for {cells.band_names[pb[p, k]]}"] += 1
                elif ds <= 1 and abs(int(pb[p, k]) - b) <= 1:
                    e1["the partner's diagonal neighbour"] += 1
                else:
                    e1["an empty cell elsewhere"] += 1
        if b >= 0 and not inside:
            near = [
                q
                for q in range(len(ids))
                if ps[q, k] >= 0 and abs(int(pb[q, k]) - b) <= 1 and min((ps[q, k] - s) % S, (s - ps[q, k]) % S) <= 1
            ]
            e2[f"next to a {role[near[0]]}" if near else "nobody near (left, or a false alarm)"] += 1
    return e1, e2


def ceiling(
    run: Interaction, *, lag_s: float, sigma_deg: float, sigma_m: float, rng: np.random.Generator
) -> tuple[int, int]:
    """(T_lab, T_rob) of an oracle that reports each labelled partner's true position ``lag_s``
    late through Gaussian noise: how well any method can do with the map's resolution."""
    cells, steps = run.meta.cells, run.steps_t
    ids, B, R = people_positions(run.people, steps)
    _, B2, R2 = people_positions(run.people, steps - lag_s)
    pb, ps = cells.cell_of(B, R)
    labelers, M = label_matrix(run.labels, steps, run.meta.step_s)
    t_lab = t_rob = 0
    for k in range(len(steps)):
        if M[0, k] and all(M[i, k] == M[0, k] for i in range(len(labelers))):
            p = ids.index(M[0, k])
            b = B2[p, k] + np.deg2rad(sigma_deg) * rng.standard_normal()
            r = R2[p, k] + sigma_m * rng.standard_normal()
            eb, es = cells.cell_of(np.array([b]), np.array([r]))
            t_lab += 1
            t_rob += int(eb[0] == pb[p, k] and es[0] == ps[p, k])
    return t_lab, t_rob


def report_average(run: Interaction, source: np.ndarray, *, window_s: float) -> tuple[int, int]:
    """(T_lab, T_rob) of an oracle that knows which face reports are the labelled partner's and
    places the partner at their mean over +-``window_s`` around the step, future reports included:
    a bound on what averaging the face function can give, whoever the partner is."""
    cells, steps = run.meta.cells, run.steps_t
    ids, B, R = people_positions(run.people, steps)
    pb, ps = cells.cell_of(B, R)
    labelers, M = label_matrix(run.labels, steps, run.meta.step_s)
    ev = run.events
    face = ev.function == FACE
    x, y = ev.range_m * np.cos(ev.bearing_rad), ev.range_m * np.sin(ev.bearing_rad)
    t_lab = t_rob = 0
    for k in range(len(steps)):
        if M[0, k] and all(M[i, k] == M[0, k] for i in range(len(labelers))):
            p = ids.index(M[0, k])
            t_lab += 1
            sel = face & (source == int(M[0, k][1:]) - 1) & (np.abs(ev.t - steps[k]) <= window_s)
            if sel.any():
                mx, my = float(x[sel].mean()), float(y[sel].mean())
                eb, es = cells.cell_of(np.array([math.atan2(my, mx)]), np.array([math.hypot(mx, my)]))
                t_rob += int(eb[0] == pb[p, k] and es[0] == ps[p, k])
    return t_lab, t_rob


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=10, help="N seeds per scenario (default 10)")
    ap.add_argument("--first-seed", type=int, default=0, help="seeds F .. F+N-1 (default 0; e.g. 10 for held-out runs)")
    args = ap.parse_args(argv)
    if args.seeds < 1 or args.first_seed < 0:
        ap.error("--seeds must be >= 1 and --first-seed >= 0")
    model = SensorModel()
    rows = []
    tot = {m: np.zeros(4, dtype=int) for m in METHODS}
    oracle = {(0.25, 0.0, 0.0): [0, 0], (0.0, 1.0, 0.03): [0, 0], (0.25, 1.0, 0.03): [0, 0]}
    averaged = {w: [0, 0] for w in (1.0, 2.0, 4.0)}
    rng = np.random.default_rng(2024)
    why = {
        m: {"E1": collections.defaultdict(collections.Counter), "E2": collections.defaultdict(collections.Counter)}
        for m in METHODS
    }
    for name in INTERACTION_SCENARIOS:
        sums = {m: np.zeros(4, dtype=int) for m in METHODS}
        per_run = {m: [] for m in METHODS}
        durations = []
        for seed in range(args.first_seed, args.first_seed + args.seeds):
            sim = generate_interaction(name, seed, model)
            run = sim.as_run(name)
            durations.append(sim.meta.duration_s)
            for (lag, sd, sm), acc in oracle.items():
                a, b = ceiling(run, lag_s=lag, sigma_deg=sd, sigma_m=sm, rng=rng)
                acc[0] += a
                acc[1] += b
            for w, acc in averaged.items():
                a, b = report_average(run, sim.source, window_s=w)
                acc[0] += a
                acc[1] += b
            for m in METHODS:
                track = run_method(m, run.events, run.meta.cells, model, run.steps_t)
                sc = score_track(run, track)
                t = np.array([sc.T_lab, sc.T_rob, sc.T_out, sc.T_exist])
                sums[m] += t
                per_run[m].append((sc.E1, sc.E2))
                e1, e2 = failures(run, sim.roles, track)
                why[m]["E1"][name].update(e1)
                why[m]["E2"][name].update(e2)
        row = [name, f"{args.seeds} ({min(durations):.0f}-{max(durations):.0f} s)", str(sums["paper"][0])]
        for m in METHODS:
            s = sums[m]
            tot[m] += s
            pr = np.array(per_run[m], dtype=float)
            row += [
                f"{s[1] / s[0]:.3f} ({np.nanmin(pr[:, 0]):.2f}-{np.nanmax(pr[:, 0]):.2f})",
                f"{s[3] / s[2]:.3f} ({np.nanmin(pr[:, 1]):.2f}-{np.nanmax(pr[:, 1]):.2f})",
            ]
        rows.append(row)
    all_row = ["all", str(args.seeds * len(INTERACTION_SCENARIOS)), str(tot["paper"][0])]
    for m in METHODS:
        s = tot[m]
        all_row += [f"**{s[1] / s[0]:.3f}**", f"**{s[3] / s[2]:.3f}**"]
    rows.append(all_row)
    rows.append(
        ["paper, real robot (Sec. 4.2.2)", "1 (4 people)", "", f"{PAPER['E1']:.2f}", f"{PAPER['E2']:.2f}", "", ""]
    )
    head = ["scenario", "runs", "T_lab", "E1 paper", "E2 paper", "E1 evidence", "E2 evidence"]
    print("| " + " | ".join(head) + " |")
    print("|" + "---|" * len(head))
    for r in rows:
        print("| " + " | ".join(r) + " |")
    print()
    print("Steps: T_lab, T_rob, T_out, T_exist summed over all runs:")
    for m in METHODS:
        print(f"- {m}: T_lab={tot[m][0]} T_rob={tot[m][1]} T_out={tot[m][2]} T_exist={tot[m][3]}")
    print("\nE1 of an oracle that knows the labelled partner's true position, late and noisy:")
    for (lag, sd, sm), (a, b) in oracle.items():
        print(f"- {lag:g} s late, {sd:g} deg and {sm:g} m noise: E1 = {b / a:.3f}")
    print("\nE1 of an oracle that knows the labelled partner's own face reports and averages them, future included:")
    for w, (a, b) in averaged.items():
        print(f"- over +-{w:g} s: E1 = {b / a:.3f}")
    for m in METHODS:
        for metric, title in (("E1", "labelled partner missed"), ("E2", "chosen cell empty")):
            print(f"\n{m}, {title} (steps):\n")
            kinds = sorted({k for c in why[m][metric].values() for k in c})
            print("| situation | " + " | ".join(INTERACTION_SCENARIOS) + " |")
            print("|" + "---|" * (len(INTERACTION_SCENARIOS) + 1))
            for kind in kinds:
                print(f"| {kind} | " + " | ".join(str(why[m][metric][n][kind]) for n in INTERACTION_SCENARIOS) + " |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
