"""Partner-detection scores, paper eqs. 13 and 14, exactly as FORMATS.md defines them.

Per step (t = k * step_s):

- ``T_lab``: steps where all labelers (two or more) chose the same non-blank partner;
- ``T_out``: steps where the robot selects a cell;
- person level (the primary score, the paper's "two labelers and our robot select same
  partners"): the robot's *chosen person* is the person nearest to its estimated position on the
  floor, if within ``match_m`` (0.5 m); ``T_rob`` counts the ``T_lab`` steps where that person
  is the agreed partner, ``T_exist`` the ``T_out`` steps where somebody is chosen;
- cell level (kept for continuity): ``T_rob_cell`` counts the ``T_lab`` steps where the selected
  cell holds the agreed partner's true position, ``T_exist_cell`` the ``T_out`` steps where it
  holds anybody's;
- ``E1 = T_rob / T_lab`` (eq. 13), ``E2 = T_exist / T_out`` (eq. 14), and ``E1_cell``,
  ``E2_cell`` the same with the cell-level counts.

A person is inside a cell when the cell holds the person's true position at the step
(half-open bands except the outermost, half-open sectors; :class:`~probdet.partner.map_cells.Cells`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from probdet.errors import InputError

__all__ = ["MATCH_M", "PartnerScore", "chosen_person", "score_partners"]

MATCH_M = 0.5  # FORMATS.md: the chosen person is within 0.5 m of the robot's estimated position


@dataclass(frozen=True, slots=True)
class PartnerScore:
    """Step counts and ratios of eqs. 13 and 14 at both levels (NaN where a denominator is zero)."""

    T_lab: int
    T_rob: int
    T_out: int
    T_exist: int
    E1: float
    E2: float
    T_rob_cell: int
    T_exist_cell: int
    E1_cell: float
    E2_cell: float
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
            "T_rob_cell": self.T_rob_cell,
            "T_exist_cell": self.T_exist_cell,
            "E1_cell": clean(self.E1_cell),
            "E2_cell": clean(self.E2_cell),
            "step_s": self.step_s,
            "n_steps": self.n_steps,
        }


def chosen_person(robot_xy_m: np.ndarray, person_xy_m: np.ndarray, *, match_m: float = MATCH_M) -> np.ndarray:
    """The person nearest the robot's estimated partner position per step, if within ``match_m``.

    Parameters
    ----------
    robot_xy_m : ndarray, shape (K, 2) [m]
        The robot's estimated partner position on the floor (robot frame); NaN for nobody.
    person_xy_m : ndarray, shape (P, K, 2) [m]
        Each person's true position per step; NaN where the person is absent.
    match_m : float
        Largest distance [m] between the estimate and the chosen person.

    Returns
    -------
    ndarray of int, shape (K,)
        Index into the people axis; -1 where the robot selects nobody or nobody is within ``match_m``.

    Examples
    --------
    >>> robot = np.array([[1.0, 0.0], [np.nan, np.nan], [0.0, 3.0]])
    >>> people = np.array([[[1.2, 0.1], [1.0, 0.0], [0.0, 2.0]], [[0.9, 0.3], [0.0, 0.0], [0.3, 3.1]]])
    >>> chosen_person(robot, people).tolist()
    [0, -1, 1]
    """
    r = np.asarray(robot_xy_m, dtype=float)
    p = np.asarray(person_xy_m, dtype=float)
    if r.ndim != 2 or r.shape[1] != 2 or p.ndim != 3 or p.shape[1:] != r.shape:
        raise InputError(f"robot_xy_m must be (K, 2) and person_xy_m (P, K, 2), got {r.shape} and {p.shape}")
    K = r.shape[0]
    if p.shape[0] == 0:
        return np.full(K, -1, dtype=int)
    d = np.hypot(p[..., 0] - r[None, :, 0], p[..., 1] - r[None, :, 1])  # (P, K), NaN where either is absent
    d = np.where(np.isnan(d), np.inf, d)
    best = np.argmin(d, axis=0)
    return np.where(d[best, np.arange(K)] <= match_m, best, -1).astype(int)


def score_partners(
    *,
    robot_band: np.ndarray,
    robot_sector: np.ndarray,
    robot_xy_m: np.ndarray,
    label_partner: np.ndarray,
    person_band: np.ndarray,
    person_sector: np.ndarray,
    person_xy_m: np.ndarray,
    step_s: float = 1.0,
    match_m: float = MATCH_M,
) -> PartnerScore:
    """Score a robot's partner choices against labelers and true positions (FORMATS.md).

    Parameters
    ----------
    robot_band, robot_sector : ndarray of int, shape (K,)
        The selected cell per step; -1 for nobody (a missing step is nobody).
    robot_xy_m : ndarray, shape (K, 2) [m]
        The robot's estimated partner position per step (robot frame; FORMATS.md: the reported
        bearing and range, or the selected cell's centre where either is blank); NaN for nobody.
    label_partner : ndarray of int, shape (L, K)
        Each labeler's partner per step as an index into the people axis of ``person_band``;
        -1 for nobody, -2 for a missing label (it agrees with nothing).
    person_band, person_sector : ndarray of int, shape (P, K)
        The cell holding each person's true position per step; -1 where the person is absent
        or outside the map.
    person_xy_m : ndarray, shape (P, K, 2) [m]
        Each person's true position per step (robot frame); NaN where absent.
    step_s : float
        Step length [s] (reported, the counts are in steps).
    match_m : float
        Largest distance [m] from the estimate to the chosen person (:func:`chosen_person`).

    Returns
    -------
    PartnerScore

    Examples
    --------
    >>> rb = np.array([1, 1, -1, 2]); rs = np.array([5, 6, -1, 0])
    >>> rxy = np.array([[0.8, 0.1], [0.5, 0.6], [np.nan, np.nan], [-2.0, 0.0]])
    >>> lab = np.array([[0, 0, 0, -1], [0, 0, 0, -1]])
    >>> pb = np.array([[1, 1, 1, 1]]); ps = np.array([[5, 5, 5, 5]]); pxy = np.tile([0.8, 0.3], (1, 4, 1))
    >>> s = score_partners(robot_band=rb, robot_sector=rs, robot_xy_m=rxy, label_partner=lab,
    ...                    person_band=pb, person_sector=ps, person_xy_m=pxy)
    >>> (s.T_lab, s.T_rob, s.T_out, s.T_exist), (s.T_rob_cell, s.T_exist_cell)
    ((3, 2, 3, 2), (1, 1))
    """
    rb = np.asarray(robot_band, dtype=int)
    rs = np.asarray(robot_sector, dtype=int)
    lab = np.atleast_2d(np.asarray(label_partner, dtype=int))
    pb = np.atleast_2d(np.asarray(person_band, dtype=int))
    ps = np.atleast_2d(np.asarray(person_sector, dtype=int))
    K = rb.shape[0]
    if rs.shape != (K,) or lab.shape[1] != K or pb.shape != ps.shape or pb.shape[1] != K:
        raise InputError(
            f"shapes disagree: robot {rb.shape}, {rs.shape}; labels {lab.shape}; people {pb.shape}, {ps.shape}"
        )
    rxy = np.asarray(robot_xy_m, dtype=float)
    pxy = np.asarray(person_xy_m, dtype=float)
    if rxy.shape != (K, 2) or pxy.shape != (*pb.shape, 2):
        raise InputError(f"positions must be robot (K, 2) and people (P, K, 2), got {rxy.shape} and {pxy.shape}")
    if lab.shape[0] < 2:
        raise InputError(f"scoring needs two or more labelers, got {lab.shape[0]}")
    if np.any(lab >= pb.shape[0]):
        raise InputError("a label names a person outside the people axis")
    first = lab[0]
    agree = (first >= 0) & np.all(lab == first[None, :], axis=0)
    selected = (rb >= 0) & (rs >= 0)
    # person level: a selected step without a usable estimate chooses nobody
    chosen = np.where(selected, chosen_person(np.where(selected[:, None], rxy, np.nan), pxy, match_m=match_m), -1)
    rob = agree & (chosen == first)
    exist = selected & (chosen >= 0)
    # cell level
    inside = (pb == rb[None, :]) & (ps == rs[None, :]) & (pb >= 0) & selected[None, :]  # (P, K)
    partner = np.where(agree, first, 0)
    rob_cell = agree & inside[partner, np.arange(K)] if inside.shape[0] else np.zeros(K, dtype=bool)
    T_lab, T_out = int(agree.sum()), int(selected.sum())
    ratio = lambda n, d: n / d if d else math.nan  # noqa: E731
    return PartnerScore(
        T_lab=T_lab,
        T_rob=int(rob.sum()),
        T_out=T_out,
        T_exist=int(exist.sum()),
        E1=ratio(int(rob.sum()), T_lab),
        E2=ratio(int(exist.sum()), T_out),
        T_rob_cell=int(rob_cell.sum()),
        T_exist_cell=int(np.any(inside, axis=0).sum()),
        E1_cell=ratio(int(rob_cell.sum()), T_lab),
        E2_cell=ratio(int(np.any(inside, axis=0).sum()), T_out),
        step_s=float(step_s),
        n_steps=K,
    )
