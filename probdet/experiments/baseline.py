"""The stored regression baseline (``format: probdet-regression-baseline/1``) and the check against it.

The baseline holds, per group of the suite (:mod:`probdet.experiments.regression`), the code
revision and config hash it was recorded with, and per cell its digest, ``N_A``, ``N_O``, ``N_C``
and R, P, F (paper eq. 15). Its ``tolerances`` say how far a run may move before it is a
regression:

- ``pooled_drop``: per (group, scenario row, method column), with the counts summed over seeds,
  R, P and F may each fall by at most this much (F by 0.03 unless the file says otherwise);
- ``cell``: per cell, ``N_C`` may fall, and the false alarms ``N_O - N_C`` may rise, by at most
  ``max(abs, rel * baseline value)``; ``N_A`` (the ground truth) may move by at most that in
  either direction, beyond which the data changed and the scores are not comparable.

A cell of the baseline without a finished result now is *missing*, a finished cell the baseline
lacks is *new*, and a cell whose digest differs is *redefined*; all three fail the check like a
regression does, since the baseline no longer describes the suite. A score better than the
baseline beyond the tolerance is reported, not failed: it asks for a deliberate ``--update``.

Examples
--------
>>> t = Tolerances()
>>> t.allowed("N_C_drop", 200), t.allowed("N_C_drop", 10)
(20.0, 3.0)
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

from probdet.errors import InputError, check_format
from probdet.experiments.regression import CellRecord, Suite
from probdet.io.atomic import atomic_write_text

__all__ = [
    "FORMAT",
    "Tolerances",
    "Finding",
    "PooledRow",
    "Check",
    "read_baseline",
    "check_records",
    "baseline_document",
    "write_baseline",
    "format_check",
    "scores",
]

FORMAT = "probdet-regression-baseline/1"
_CELL_KEYS = ("N_A", "N_C_drop", "false_alarms_rise")
FAILING = ("regression", "missing", "new", "redefined")


def scores(counts: dict[str, int]) -> dict[str, float]:
    """R, P, F of eq. 15 from ``N_A``, ``N_O``, ``N_C``; F (and R) are 0 when nothing was detected of
    something there, NaN where undefined (no ground truth, or P without detections).

    Examples
    --------
    >>> scores({"N_A": 10, "N_O": 0, "N_C": 0})
    {'R': 0.0, 'P': nan, 'F': 0.0}
    """
    from probdet.metrics.detection import prf

    R, P, F = prf(counts["N_A"], counts["N_O"], counts["N_C"])
    if counts["N_A"] > 0 and math.isnan(F):
        F = 0.0
    return {"R": R, "P": P, "F": F}


@dataclass(frozen=True, slots=True)
class Tolerances:
    """How far a run may move from the baseline (see the module docstring)."""

    pooled_drop: dict[str, float] = field(default_factory=lambda: {"R": 0.05, "P": 0.05, "F": 0.03})
    cell: dict[str, dict[str, float]] = field(
        default_factory=lambda: {
            "N_A": {"abs": 2, "rel": 0.02},
            "N_C_drop": {"abs": 3, "rel": 0.10},
            "false_alarms_rise": {"abs": 3, "rel": 0.25},
        }
    )

    def allowed(self, key: str, base: float) -> float:
        """The largest change of ``key`` allowed from the baseline value ``base``."""
        t = self.cell[key]
        return max(float(t["abs"]), float(t["rel"]) * abs(base))

    def to_mapping(self) -> dict[str, Any]:
        """The baseline file's ``tolerances``."""
        return {"pooled_drop": dict(self.pooled_drop), "cell": {k: dict(v) for k, v in self.cell.items()}}

    @classmethod
    def from_mapping(cls, data: Any) -> Tolerances:
        """Validate a ``tolerances`` mapping (every key required, every bound a number >= 0)."""
        if not isinstance(data, dict) or set(data) != {"pooled_drop", "cell"}:
            raise InputError("must be a mapping with 'pooled_drop' and 'cell'", where="key 'tolerances'")
        pooled = data["pooled_drop"]
        if not isinstance(pooled, dict) or set(pooled) != {"R", "P", "F"}:
            raise InputError(
                "must map each of R, P, F to the largest drop allowed", where="key 'tolerances.pooled_drop'"
            )
        cell = data["cell"]
        if not isinstance(cell, dict) or set(cell) != set(_CELL_KEYS):
            raise InputError(f"must have exactly {', '.join(_CELL_KEYS)}", where="key 'tolerances.cell'")
        for k, v in pooled.items():
            _bound(v, f"tolerances.pooled_drop.{k}")
        for k, v in cell.items():
            if not isinstance(v, dict) or set(v) != {"abs", "rel"}:
                raise InputError("must be a mapping {abs: COUNT, rel: FRACTION}", where=f"key 'tolerances.cell.{k}'")
            for kk, vv in v.items():
                _bound(vv, f"tolerances.cell.{k}.{kk}")
        return cls(
            pooled_drop={k: float(v) for k, v in pooled.items()},
            cell={k: {kk: float(vv) for kk, vv in v.items()} for k, v in cell.items()},
        )


def _bound(v: Any, where: str) -> None:
    if isinstance(v, bool) or not isinstance(v, int | float) or not v >= 0:
        raise InputError(f"must be a number >= 0, got {v!r}", where=f"key '{where}'")


@dataclass(frozen=True, slots=True)
class Finding:
    """One thing the check found: a regression, a missing, new or redefined cell, or an improvement."""

    kind: Literal["regression", "missing", "new", "redefined", "better"]
    group: str
    where: str  # the cell id, or "scenario / method" of a pooled row
    text: str

    @property
    def fails(self) -> bool:
        """Whether this finding fails the check."""
        return self.kind in FAILING


@dataclass(frozen=True, slots=True)
class PooledRow:
    """One (group, scenario, method) row of the table: the counts over the cells both runs have."""

    group: str
    row: str
    column: str
    n_cells: int
    base: dict[str, int]
    now: dict[str, int]
    status: str  # "ok", "REGRESSION", "better", or "-" (no cell to compare)


@dataclass(frozen=True, slots=True)
class Check:
    """The outcome of :func:`check_records`."""

    rows: tuple[PooledRow, ...]
    findings: tuple[Finding, ...]
    n_cells: int  # cells compared

    @property
    def failed(self) -> bool:
        """Whether any finding fails the check."""
        return any(f.fails for f in self.findings)


def read_baseline(path: str | Path) -> dict[str, Any]:
    """Read and validate a baseline file: its mapping, with ``tolerances`` as :class:`Tolerances`."""
    path = Path(path)
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise InputError("no such baseline (record one with --update)", source=path) from None
    except (OSError, ValueError) as exc:
        raise InputError(f"cannot read the baseline: {exc}", source=path) from None
    try:
        if not isinstance(data, dict):
            raise InputError("must be a JSON object")
        check_format(data.get("format"), FORMAT)
        tolerances = Tolerances.from_mapping(data.get("tolerances"))
        groups = data.get("groups")
        if not isinstance(groups, dict):
            raise InputError("must be a mapping of group names to their cells", where="key 'groups'")
        for name, g in groups.items():
            if not isinstance(g, dict) or not isinstance(g.get("cells"), dict):
                raise InputError("must be a mapping with 'cells'", where=f"key 'groups.{name}'")
            for cid, c in g["cells"].items():
                ok = isinstance(c, dict) and all(
                    isinstance(c.get(k), int) and not isinstance(c.get(k), bool) and c[k] >= 0
                    for k in ("N_A", "N_O", "N_C")
                )
                if not ok or not isinstance(c.get("digest"), str):
                    raise InputError(
                        "needs a digest and counts N_A, N_O, N_C (integers >= 0)",
                        where=f"key 'groups.{name}.cells.{cid}'",
                    )
    except InputError as exc:
        raise exc.with_source(path) from None
    return {**data, "tolerances": tolerances}


def _counts(c: dict[str, Any]) -> dict[str, int]:
    return {k: int(c[k]) for k in ("N_A", "N_O", "N_C")}


def _cell_findings(group: str, cid: str, base: dict[str, int], now: dict[str, int], tol: Tolerances) -> list[Finding]:
    out = []
    d_a = now["N_A"] - base["N_A"]
    if abs(d_a) > tol.allowed("N_A", base["N_A"]):
        out.append(
            Finding(
                "regression",
                group,
                cid,
                f"N_A {base['N_A']} -> {now['N_A']}: the ground truth changed "
                "(simulator or scoring), the scores are not comparable",
            )
        )
    d_c = base["N_C"] - now["N_C"]
    if abs(d_c) > tol.allowed("N_C_drop", base["N_C"]):
        kind = "regression" if d_c > 0 else "better"
        out.append(
            Finding(
                kind,
                group,
                cid,
                f"N_C {base['N_C']} -> {now['N_C']} (allowed drop {tol.allowed('N_C_drop', base['N_C']):g})",
            )
        )
    fa_b, fa_n = base["N_O"] - base["N_C"], now["N_O"] - now["N_C"]
    if abs(fa_n - fa_b) > tol.allowed("false_alarms_rise", fa_b):
        kind = "regression" if fa_n > fa_b else "better"
        out.append(
            Finding(
                kind,
                group,
                cid,
                f"false alarms N_O - N_C {fa_b} -> {fa_n} (allowed rise {tol.allowed('false_alarms_rise', fa_b):g})",
            )
        )
    return out


def check_records(
    baseline: dict[str, Any], records: Sequence[CellRecord], *, groups: Sequence[str], stale_groups: bool = False
) -> Check:
    """Compare the records of ``groups`` with the baseline (see the module docstring).

    Parameters
    ----------
    baseline : dict
        :func:`read_baseline`'s mapping.
    records : sequence of CellRecord
        The cells of the run, of the groups ``groups``.
    groups : sequence of str
        The groups the run covers; baseline groups outside it are not expected.
    stale_groups : bool
        Also report baseline groups outside ``groups`` (the run covers the whole suite, so those
        groups were removed from it).
    """
    tol: Tolerances = baseline["tolerances"]
    findings: list[Finding] = []
    pooled: dict[tuple[str, str, str], list] = {}  # key -> [n cells, base counts, now counts]
    compared = 0
    by_group: dict[str, dict[str, CellRecord]] = {}
    for r in records:
        by_group.setdefault(r.group, {})[r.cell] = r
    for g in groups:
        base_cells = baseline["groups"].get(g, {}).get("cells", {})
        now_cells = by_group.get(g, {})
        if g not in baseline["groups"]:
            findings.append(Finding("new", g, "*", "the group is not in the baseline: record it with --update"))
        for cid, b in base_cells.items():
            r = now_cells.get(cid)
            if r is None:
                findings.append(Finding("missing", g, cid, "in the baseline but not in the suite"))
                continue
            if r.digest != b["digest"]:
                findings.append(
                    Finding(
                        "redefined",
                        g,
                        cid,
                        "the cell's data, method parameters or scoring changed "
                        "since the baseline: record it with --update",
                    )
                )
                continue
            if r.status != "ok" or r.counts is None:
                why = f": {r.error}" if r.error else ""
                findings.append(Finding("missing", g, cid, f"no result ({r.status}{why})"))
                continue
            compared += 1
            base, now = _counts(b), dict(r.counts)
            findings += _cell_findings(g, cid, base, now, tol)
            key = (g, r.row, r.column)
            acc = pooled.setdefault(key, [0, dict.fromkeys(base, 0), dict.fromkeys(base, 0)])
            acc[0] += 1
            for k in base:
                acc[1][k] += base[k]
                acc[2][k] += now[k]
        for cid in now_cells:
            if cid not in base_cells and g in baseline["groups"]:
                findings.append(Finding("new", g, cid, "not in the baseline: record it with --update"))
    if stale_groups:
        for g in baseline["groups"]:
            if g not in groups:
                findings.append(
                    Finding("missing", g, "*", "the group is in the baseline but not in the suite (--update drops it)")
                )
    rows = []
    for (g, row, col), (n, base, now) in pooled.items():
        status = "ok"
        sb, sn = scores(base), scores(now)
        for m in ("R", "P", "F"):
            if math.isnan(sb[m]) or math.isnan(sn[m]):
                continue
            drop = sb[m] - sn[m]
            if drop > tol.pooled_drop[m] + 1e-12:
                status = "REGRESSION"
                findings.append(
                    Finding(
                        "regression",
                        g,
                        f"{row} / {col}",
                        f"pooled {m} {sb[m]:.3f} -> {sn[m]:.3f} over {n} cell(s) (allowed drop {tol.pooled_drop[m]:g})",
                    )
                )
            elif -drop > tol.pooled_drop[m] + 1e-12:
                status = "better" if status == "ok" else status
                findings.append(
                    Finding(
                        "better",
                        g,
                        f"{row} / {col}",
                        f"pooled {m} {sb[m]:.3f} -> {sn[m]:.3f}: "
                        "better than the baseline beyond the tolerance (--update records it)",
                    )
                )
        rows.append(PooledRow(group=g, row=row, column=col, n_cells=n, base=base, now=now, status=status))
    return Check(rows=tuple(rows), findings=tuple(findings), n_cells=compared)


def _score_text(counts: dict[str, int]) -> str:
    s = scores(counts)
    return " ".join("  -  " if math.isnan(s[m]) else f"{s[m]:.3f}" for m in ("R", "P", "F"))


def format_check(check: Check) -> str:
    """The table of baseline against now per (group, scenario, method), then the findings and a verdict."""
    head = (
        "group",
        "scenario",
        "method",
        "cells",
        "baseline N_A/N_O/N_C",
        "R P F",
        "now N_A/N_O/N_C",
        "R P F",
        "status",
    )
    body = [
        (
            r.group,
            r.row,
            r.column,
            str(r.n_cells),
            "/".join(str(r.base[k]) for k in ("N_A", "N_O", "N_C")),
            _score_text(r.base),
            "/".join(str(r.now[k]) for k in ("N_A", "N_O", "N_C")),
            _score_text(r.now),
            r.status,
        )
        for r in check.rows
    ]
    width = [max(len(x[i]) for x in (head, *body)) for i in range(len(head))]
    lines = ["  ".join(x[i].ljust(width[i]) for i in range(len(head))).rstrip() for x in (head, *body)]
    for f in sorted(check.findings, key=lambda f: (not f.fails, f.group, f.where)):
        lines.append(f"{f.kind.upper() if f.fails else f.kind}: {f.group}: {f.where}: {f.text}")
    n_fail = sum(f.fails for f in check.findings)
    verdict = f"FAILED: {n_fail} finding(s) against the baseline" if check.failed else "passed"
    lines.append(f"regression check {verdict} ({check.n_cells} cells compared in {len(check.rows)} rows)")
    return "\n".join(lines) + "\n"


def baseline_document(
    suite: Suite,
    records: Sequence[CellRecord],
    *,
    groups: Sequence[str],
    tolerances: Tolerances,
    previous: dict[str, Any] | None = None,
    provenance: dict[str, Any],
) -> dict[str, Any]:
    """A new baseline: the cells of ``groups`` from ``records``, the other suite groups kept from ``previous``.

    Raises
    ------
    InputError
        A cell of ``groups`` has no finished result (a baseline records finished cells only).
    """
    unfinished = [r for r in records if r.group in groups and (r.status != "ok" or r.counts is None)]
    if unfinished:
        r = unfinished[0]
        raise InputError(
            f"cannot record the baseline: {len(unfinished)} cell(s) have no result, e.g. "
            f"{r.group}/{r.cell} ({r.status}{': ' + r.error if r.error else ''})"
        )
    old = (previous or {}).get("groups", {})
    out_groups: dict[str, Any] = {}
    for g in suite.groups:
        if g.name in groups:
            cells = {r.cell: r.to_mapping() for r in records if r.group == g.name}
            out_groups[g.name] = {
                "config_hash": g.experiment.digest(),
                "short": g.short,
                "seeds": list(g.experiment.seeds),
                "duration_s": g.experiment.duration_s,
                "recorded": dict(provenance),
                "cells": cells,
            }
        elif g.name in old:
            out_groups[g.name] = old[g.name]
    return {
        "format": FORMAT,
        "suite": suite.source.name,
        "suite_hash": suite.digest(),
        "tolerances": tolerances.to_mapping(),
        "groups": out_groups,
    }


def write_baseline(path: str | Path, document: dict[str, Any]) -> None:
    """Write a baseline atomically (a reader sees the old file or the new one, never half of it)."""
    atomic_write_text(path, json.dumps(document, indent=1, sort_keys=False) + "\n")
