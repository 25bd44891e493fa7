"""The truth of an interaction log (FORMATS.md): ``people.csv``, ``labels.csv``, and both at the label steps."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from probdet.errors import InputError
from probdet.io.interaction_meta import step_index
from probdet.io.tables import Column, check_bearing_deg, read_csv_table

__all__ = ["People", "Labels", "read_people", "read_labels", "people_positions", "label_matrix"]


@dataclass(frozen=True, slots=True)
class People:
    """``people.csv``: true positions, all arrays (M,); ``person_id`` an object array of str."""

    t: np.ndarray
    person_id: np.ndarray
    bearing_rad: np.ndarray
    range_m: np.ndarray


@dataclass(frozen=True, slots=True)
class Labels:
    """``labels.csv``: each labeler's choice per step; ``partner_id`` is ``""`` for nobody."""

    t: np.ndarray
    labeler: np.ndarray
    partner_id: np.ndarray


def read_people(path: str | Path) -> People:
    """Read and check ``people.csv``: finite values, bearings in range, time increasing per person."""
    path = Path(path)
    cols = read_csv_table(
        path, [Column("t"), Column("person_id", "str"), Column("bearing_deg"), Column("range_m")], allow_empty=True
    )
    check_bearing_deg(cols["bearing_deg"], path, "bearing_deg")
    if np.any(cols["range_m"] < 0):
        i = int(np.flatnonzero(cols["range_m"] < 0)[0])
        raise InputError("range must be >= 0", source=path, where=f"row {i + 2}, column 'range_m'")
    ids = cols["person_id"]
    for pid in dict.fromkeys(ids.tolist()):
        rows = np.flatnonzero(ids == pid)
        d = np.diff(cols["t"][rows])
        if np.any(d <= 0):
            j = int(np.flatnonzero(d <= 0)[0]) + 1
            raise InputError(
                f"time of person {pid!r} does not increase ({cols['t'][rows[j - 1]]:g} then {cols['t'][rows[j]]:g})",
                source=path,
                where=f"row {rows[j] + 2}, column 't'",
            )
    return People(t=cols["t"], person_id=ids, bearing_rad=np.deg2rad(cols["bearing_deg"]), range_m=cols["range_m"])


def read_labels(path: str | Path, *, duration_s: float, step_s: float) -> Labels:
    """Read and check ``labels.csv``: times on the step grid, one row per (step, labeler)."""
    path = Path(path)
    cols = read_csv_table(
        path, [Column("t"), Column("labeler", "str"), Column("partner_id", "opt_str")], allow_empty=True
    )
    k = step_index(cols["t"], duration_s, step_s, path)
    seen: set[tuple[int, str]] = set()
    for i, (kk, lab) in enumerate(zip(k.tolist(), cols["labeler"].tolist(), strict=True)):
        if (kk, lab) in seen:
            raise InputError(f"labeler {lab!r} has two rows for t={cols['t'][i]:g}", source=path, where=f"row {i + 2}")
        seen.add((kk, lab))
    return Labels(t=cols["t"], labeler=cols["labeler"], partner_id=cols["partner_id"])


def people_positions(
    people: People, steps_t: np.ndarray, *, max_gap_s: float | None = None
) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
    """Each person's true position at the steps ``steps_t`` (K,) [s], interpolated linearly on the floor.

    ``max_gap_s``: where two consecutive samples of a person lie further apart than this [s], the
    person is not known (not there) at the steps between them, and a step before a person's first
    sample or after their last takes that sample when it is within half their sampling interval there
    (as near as a step between two samples can be to one of them; half ``max_gap_s`` at most, and for a
    person sampled once). None interpolates across every gap and places nobody beyond the samples.

    Returns
    -------
    ids : tuple of str, length P
    bearing_rad, range_m : ndarray, shape (P, K)
        NaN where the step lies outside the person's first and last sample, or inside a gap.
    """
    steps = np.asarray(steps_t, dtype=float)
    ids = tuple(dict.fromkeys(people.person_id.tolist()))
    B = np.full((len(ids), steps.size), np.nan)
    R = np.full((len(ids), steps.size), np.nan)
    x = people.range_m * np.cos(people.bearing_rad)
    y = people.range_m * np.sin(people.bearing_rad)
    for p, pid in enumerate(ids):
        rows = people.person_id == pid
        t = people.t[rows]
        lo, hi = t[0] - 1e-6, t[-1] + 1e-6
        if max_gap_s is not None:  # half the person's own sampling interval at each end (one sample: half the gap)
            lo -= 0.5 * (min(t[1] - t[0], max_gap_s) if t.size > 1 else max_gap_s)
            hi += 0.5 * (min(t[-1] - t[-2], max_gap_s) if t.size > 1 else max_gap_s)
        inside = (steps >= lo) & (steps <= hi)
        if max_gap_s is not None and t.size > 1:
            j = np.clip(np.searchsorted(t, steps), 1, t.size - 1)  # the samples t[j-1] <= step <= t[j]
            on_sample = (np.abs(steps - t[j - 1]) <= 1e-6) | (np.abs(steps - t[j]) <= 1e-6)
            inside &= on_sample | (t[j] - t[j - 1] <= max_gap_s)
        xi = np.interp(steps, t, x[rows])
        yi = np.interp(steps, t, y[rows])
        B[p] = np.where(inside, np.arctan2(yi, xi), np.nan)
        R[p] = np.where(inside, np.hypot(xi, yi), np.nan)
    return ids, B, R


def label_matrix(labels: Labels, steps_t: np.ndarray, step_s: float) -> tuple[tuple[str, ...], np.ndarray]:
    """(L, K) object array: each labeler's partner id per step; ``""`` nobody, ``None`` no row."""
    labelers = tuple(sorted(dict.fromkeys(labels.labeler.tolist())))
    M = np.full((len(labelers), len(steps_t)), None, dtype=object)
    k = np.round(labels.t / step_s).astype(int)
    li = np.array([labelers.index(lab) for lab in labels.labeler.tolist()], dtype=int)
    M[li, k] = labels.partner_id
    return labelers, M
