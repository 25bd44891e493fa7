"""``probdet evaluate-partner``: E1 and E2 (paper eqs. 13, 14) of a partners file against a run's truth."""

from __future__ import annotations

import argparse
import json

from probdet.metrics.partner_files import evaluate_files

NAME = "evaluate-partner"
HELP = "score partners.csv against an interaction run's labels and people: person- and cell-level E1, E2"
DESCRIPTION = """Score a partners file exactly as FORMATS.md ("Scoring partner detection") defines it.

The robot's chosen person at a step is the person nearest its reported partner position (the
cell's centre where the bearing or range is blank), if within 0.5 m. T_lab counts the steps
where all labelers (two or more) chose the same partner, T_rob those of them where the robot
chose that person; T_out counts the steps where the robot selected a cell, T_exist those where
it chose somebody. E1 = T_rob / T_lab (eq. 13), E2 = T_exist / T_out (eq. 14): the person-level
scores, as the paper counts them ("two labelers and our robot select same partners"). The
cell-level scores of the first contract are reported beside them: T_rob_cell counts the steps
where the selected cell holds the agreed partner's true position, T_exist_cell those where it
holds anybody's; E1_cell, E2_cell. A missing step selects nobody.

example:
  probdet evaluate-partner runs/int_s0 partners.csv --json
"""


INPUTS = ("run", "partners")
OUTPUTS = ()  # prints only


def add_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("run", help="interaction directory with people.csv and labels.csv")
    p.add_argument("partners", help="partners.csv (what probdet partner writes)")
    p.add_argument("--json", action="store_true", help="print one JSON object")


def run(args: argparse.Namespace) -> int:
    s = evaluate_files(args.run, args.partners)
    if args.json:
        print(json.dumps(s.as_dict()))
    else:
        fmt = lambda v: "nan" if v != v else f"{v:.3f}"  # noqa: E731
        print(
            f"T_lab={s.T_lab} T_rob={s.T_rob} T_out={s.T_out} T_exist={s.T_exist} "
            f"(steps of {s.step_s:g} s)  E1={fmt(s.E1)} E2={fmt(s.E2)}  "
            f"cell level: T_rob_cell={s.T_rob_cell} T_exist_cell={s.T_exist_cell} "
            f"E1_cell={fmt(s.E1_cell)} E2_cell={fmt(s.E2_cell)}"
        )
    return 0
