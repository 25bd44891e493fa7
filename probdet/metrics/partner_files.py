"""E1 and E2 (paper eqs. 13, 14) of a partners file against an interaction run's truth, read from disk."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from probdet.errors import InputError
from probdet.io.interaction import Interaction, read_interaction
from probdet.io.interaction_truth import label_matrix, people_positions
from probdet.io.partners_file import read_partners
from probdet.metrics.partner import PartnerScore, score_partners
from probdet.partner.map_cells import Cells
from probdet.partner.model import PartnerTrack

__all__ = ["estimated_position_m", "evaluate_files", "score_track", "scored_positions", "GAP_STEPS"]

GAP_STEPS = 1.5  # people.csv samples further apart than this many steps leave the person unplaced between them


def scored_positions(run: Interaction, steps_t: np.ndarray) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
    """The people of ``run`` at the steps ``steps_t`` (K,) [s] as scoring places them: ids, and (P, K) bearing
    [rad] and range [m], NaN inside a gap of a person's samples over ``GAP_STEPS`` steps (FORMATS.md: people.csv
    samples each person at least every step; a longer gap is a spell away)."""
    if run.people is None:
        raise InputError("no people.csv: nobody to place", source=run.root)
    return people_positions(run.people, steps_t, max_gap_s=GAP_STEPS * run.meta.step_s)


def score_track(run: Interaction, track: PartnerTrack) -> PartnerScore:
    """Score ``track`` (on the run's steps) against the run's labels and people."""
    if run.people is None or run.labels is None:
        missing = "people.csv" if run.people is None else "labels.csv"
        raise InputError(f"no {missing}: nothing to score against", source=run.root)
    steps = run.steps_t
    ids, bearing, range_m = scored_positions(run, steps)
    pb, ps = run.meta.cells.cell_of(bearing, range_m)
    labelers, M = label_matrix(run.labels, steps, run.meta.step_s)
    if len(labelers) < 2:
        raise InputError(f"scoring needs two or more labelers, found {len(labelers)}", source=run.root / "labels.csv")
    index = {pid: i for i, pid in enumerate(ids)}
    missing = sorted({m for m in M.ravel() if m and m not in index})
    if missing:
        raise InputError(f"partner(s) {', '.join(missing)} never appear in people.csv", source=run.root / "labels.csv")
    lab = np.array([[-2 if m is None else (-1 if m == "" else index[m]) for m in row] for row in M], dtype=int)
    _check_partners_placed(run, ids, lab, np.isfinite(bearing) & np.isfinite(range_m))
    P = len(ids)
    return score_partners(
        robot_band=track.band,
        robot_sector=track.sector,
        robot_xy_m=estimated_position_m(track, run.meta.cells),
        label_partner=lab,
        person_band=pb.reshape(P, steps.size),
        person_sector=ps.reshape(P, steps.size),
        person_xy_m=np.stack([range_m * np.cos(bearing), range_m * np.sin(bearing)], axis=-1).reshape(P, steps.size, 2),
        step_s=run.meta.step_s,
    )


def _check_partners_placed(run: Interaction, ids: tuple[str, ...], lab: np.ndarray, placed: np.ndarray) -> None:
    """Refuse a step where a labeler chose a person whom people.csv does not place there.

    ``lab`` (L, K): each labeler's partner index per step (-1 nobody, -2 no row); ``placed`` (P, K):
    whether each person has a position at each step. Such a step cannot be scored (the robot
    could never be right on it), so it is an error of the truth files, not a miss.
    """
    chosen = lab >= 0
    if not chosen.any():
        return
    bad = chosen & ~placed[np.maximum(lab, 0), np.arange(lab.shape[1])[None, :]]
    if not bad.any():
        return
    where = np.argwhere(bad)  # (labeler, step) pairs
    li, k = where[np.argmin(where[:, 1])]  # the earliest step
    pid = ids[lab[li, k]]
    t = run.people.t[run.people.person_id == pid]
    seen = f"its samples run {t[0]:.2f}-{t[-1]:.2f} s" if t.size else "it has no samples"
    raise InputError(
        f"{pid}, labelled the partner at t={run.steps_t[k]:.2f} s, has no position there ({seen}; a gap over "
        f"{GAP_STEPS:g} steps of {run.meta.step_s:g} s places nobody, as does a step beyond half a sampling "
        "interval from the first or last sample): people.csv must sample each person at least every step",
        source=run.root / "people.csv",
    )


def estimated_position_m(track: PartnerTrack, cells: Cells) -> np.ndarray:
    """(K, 2) robot-frame floor position [m] of the robot's partner per step (FORMATS.md).

    The reported bearing and range; where either is blank (NaN), the selected cell's centre (its
    sector's centre bearing, its band's middle range); NaN where the robot selects nobody.
    """
    band, sector = np.asarray(track.band, dtype=int), np.asarray(track.sector, dtype=int)
    selected = (band >= 0) & (sector >= 0)
    edges = np.asarray(cells.band_edges_m, dtype=float)
    b_c = np.where(selected, cells.sector_centres_rad[np.maximum(sector, 0)], np.nan)
    r_c = np.where(selected, 0.5 * (edges[np.maximum(band, 0)] + edges[np.maximum(band, 0) + 1]), np.nan)
    b, r = np.asarray(track.bearing_rad, dtype=float), np.asarray(track.range_m, dtype=float)
    reported = selected & np.isfinite(b) & np.isfinite(r)
    b, r = np.where(reported, b, b_c), np.where(reported, r, r_c)
    return np.stack([r * np.cos(b), r * np.sin(b)], axis=-1)


def evaluate_files(run_dir: str | Path, partners_path: str | Path) -> PartnerScore:
    """Read an interaction directory and a partners file and score them."""
    run = read_interaction(run_dir)
    track = read_partners(partners_path, run.meta.cells, duration_s=run.meta.duration_s, step_s=run.meta.step_s)
    return score_track(run, track)
