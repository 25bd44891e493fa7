"""E1 and E2 (paper eqs. 13, 14) of a partners file against an interaction run's truth, read from disk."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from probdet.errors import InputError
from probdet.io.interaction import Interaction, read_interaction
from probdet.io.interaction_truth import label_matrix, people_positions
from probdet.io.partners_file import read_partners
from probdet.metrics.partner import PartnerScore, score_partners
from probdet.partner.model import PartnerTrack

__all__ = ["evaluate_files", "score_track"]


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
