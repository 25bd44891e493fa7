"""Partner-detection scores, paper eqs. 13 and 14, exactly as FORMATS.md defines them.

Per step (t = k * step_s):

- ``T_lab``: steps where all labelers (two or more) chose the same non-blank partner;
- ``T_rob``: those of them where the robot's selected cell contains that partner;
- ``T_out``: steps where the robot selects a cell;
- ``T_exist``: those of them where some person is inside the selected cell;
- ``E1 = T_rob / T_lab`` (eq. 13), ``E2 = T_exist / T_out`` (eq. 14).

A person is inside a cell when the cell holds the person's true position at the step
(half-open bands except the outermost, half-open sectors; :class:`~probdet.partner.map_cells.Cells`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from probdet.errors import InputError

__all__ = ["PartnerScore", "score_partners"]


@dataclass(frozen=True, slots=True)
class PartnerScore:
    """Step counts and ratios of eqs. 13 and 14 (NaN where a denominator is zero)."""

    T_lab: int
    T_rob: int
    T_out: int
    T_exist: int
    E1: float
    E2: float
    step_s: float
    n_steps: int

    def as_dict(self) -> dict[str, float | int | None]:
        """Plain mapping for JSON (NaN as None); ``T_*`` are step counts, ``step_s`` their duration."""

        def clean(v: float) -> float | None:
            return None if math.isnan(v) else round(v, 6)

        return {
            "T_lab": self.T_lab,
            "T_rob": self.T_rob,
            "T_out": self.T_out,
            "T_exist": self.T_exist,
            "E1": clean(self.E1),
            "E2": clean(self.E2),
            "step_s": self.step_s,
            "n_steps": self.n_steps,
        }


def score_partners(
    *,
    robot_band: np.ndarray,
    robot_sector: np.ndarray,
    label_partner: np.ndarray,
    person_band: np.ndarray,
    person_sector: np.ndarray,
    step_s: float = 1.0,
) -> PartnerScore:
    """Score a robot's partner choices against labelers and true positions (FORMATS.md).

    Parameters
    ----------
    robot_band, robot_sector : ndarray of int, shape (K,)
        The selected cell per step; -1 for nobody (a missing step is nobody).
    label_partner : ndarray of int, shape (L, K)
        Each labeler's partner per step as an index into the people axis of ``person_band``;
        -1 for nobody, -2 for a missing label (it agrees with nothing).
    person_band, person_sector : ndarray of int, shape (P, K)
        The cell holding each person's true position per step; -1 where the person is absent
        or outside the map.
    step_s : float
        Step length [s] (reported, the counts are in steps).

    Returns
    -------
    PartnerScore

    Examples
    --------
    >>> rb = np.array([1, 1, -1, 2]); rs = np.array([5, 6, -1, 0])
    >>> lab = np.array([[0, 0, 0, -1], [0, 0, 0, -1]])
    >>> pb = np.array([[1, 1, 1, 1]]); ps = np.array([[5, 5, 5, 5]])
    >>> s = score_partners(robot_band=rb, robot_sector=rs, label_partner=lab,
    ...                    person_band=pb, person_sector=ps)
    >>> (s.T_lab, s.T_rob, s.T_out, s.T_exist)
    (3, 1, 3, 1)
    """
    rb = np.asarray(robot_band, dtype=int)
    rs = np.asarray(robot_sector, dtype=int)
    lab = np.atleast_2d(np.asarray(label_partner, dtype=int))
    pb = np.atleast_2d(np.asarray(person_band, dtype=int))
    ps = np.atleast_2d(np.asarray(person_sector, dtype=int))
    K = rb.shape[0]
    if rs.shape != (K,) or lab.shape[1] != K or pb.shape != ps.shape or pb.shape[1] != K:
        raise InputError(
            f"shapes disagree: robot {rb.shape}, {rs.shape}; labels {lab.shape}; "
            f"people {pb.shape}, {ps.shape}"
        )
    if lab.shape[0] < 2:
        raise InputError(f"scoring needs two or more labelers, got {lab.shape[0]}")
    if np.any(lab >= pb.shape[0]):
        raise InputError("a label names a person outside the people axis")
    first = lab[0]
    agree = (first >= 0) & np.all(lab == first[None, :], axis=0)
    selected = (rb >= 0) & (rs >= 0)
    inside = (pb == rb[None, :]) & (ps == rs[None, :]) & (pb >= 0) & selected[None, :]  # (P, K)
    partner = np.where(agree, first, 0)
    rob = agree & inside[partner, np.arange(K)]
    T_lab, T_rob = int(agree.sum()), int(rob.sum())
    T_out, T_exist = int(selected.sum()), int(np.any(inside, axis=0).sum())
    return PartnerScore(
        T_lab=T_lab,
        T_rob=T_rob,
        T_out=T_out,
        T_exist=T_exist,
        E1=T_rob / T_lab if T_lab else math.nan,
        E2=T_exist / T_out if T_out else math.nan,
        step_s=float(step_s),
        n_steps=K,
    )
