"""``probdet evaluate-partner``: E1 and E2 (paper eqs. 13, 14) of a partners file against a run's truth."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from probdet.errors import InputError
from probdet.io.interaction import (
    Interaction,
    label_matrix,
    people_positions,
    read_interaction,
    read_partners,
)
from probdet.metrics.partner import PartnerScore, score_partners
from probdet.partner.model import PartnerTrack

NAME = "evaluate-partner"
HELP = (
    "score partners.csv against an interaction run's labels and people: T_lab, T_rob, T_out, T_exist, E1, E2"
)
DESCRIPTION = """Score a partners file exactly as FORMATS.md ("Scoring partner detection") defines it.

T_lab counts the steps where all labelers (two or more) chose the same partner, T_rob those
of them where the robot's cell holds that partner's true position; T_out counts the steps
where the robot selected a cell, T_exist those where somebody stands in it.
E1 = T_rob / T_lab (eq. 13), E2 = T_exist / T_out (eq. 14). A missing step selects nobody.

example:
  probdet evaluate-partner runs/int_s0 partners.csv --json
"""


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("run", help="interaction directory with people.csv and labels.csv")
    p.add_argument("partners", help="partners.csv (what probdet partner writes)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def score_track(run: Interaction, track: PartnerTrack) -> PartnerScore:
    """Score ``track`` (on the run's steps) against the run's labels and people."""
    if run.people is None or run.labels is None:
        missing = "people.csv" if run.people is None else "labels.csv"
        raise InputError(f"no {missing}: nothing to score against", source=run.root)
    steps = run.steps_t
    ids, bearing, range_m = people_positions(run.people, steps)
    pb, ps = run.meta.cells.cell_of(bearing, range_m)
    labelers, M = label_matrix(run.labels, steps, run.meta.step_s)
    if len(labelers) < 2:
        raise InputError(
            f"scoring needs two or more labelers, found {len(labelers)}", source=run.root / "labels.csv"
        )
    index = {pid: i for i, pid in enumerate(ids)}
    missing = sorted({m for m in M.ravel() if m and m not in index})
    if missing:
        raise InputError(
            f"partner(s) {', '.join(missing)} never appear in people.csv", source=run.root / "labels.csv"
        )
    lab = np.array(
        [[-2 if m is None else (-1 if m == "" else index[m]) for m in row] for row in M], dtype=int
    )
    return score_partners(
        robot_band=track.band,
        robot_sector=track.sector,
        label_partner=lab,
        person_band=pb.reshape(len(ids), -1),
        person_sector=ps.reshape(len(ids), -1),
        step_s=run.meta.step_s,
    )


def evaluate_files(run_dir: str | Path, partners_path: str | Path) -> PartnerScore:
    """Read an interaction directory and a partners file and score them."""
    run = read_interaction(run_dir)
    track = read_partners(
        partners_path, run.meta.cells, duration_s=run.meta.duration_s, step_s=run.meta.step_s
    )
    return score_track(run, track)


def run(args: argparse.Namespace) -> int:
    s = evaluate_files(args.run, args.partners)
    if args.json:
        print(json.dumps(s.as_dict()))
    else:
        fmt = lambda v: "nan" if v != v else f"{v:.3f}"  # noqa: E731
        print(
            f"T_lab={s.T_lab} T_rob={s.T_rob} T_out={s.T_out} T_exist={s.T_exist} "
            f"(steps of {s.step_s:g} s)  E1={fmt(s.E1)} E2={fmt(s.E2)}"
        )
    return 0
