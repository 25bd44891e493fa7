"""The regression check against a baseline, on synthetic numbers: each tolerance passes what lies
inside it and fails what lies beyond; missing, new and redefined cells are reported and fail."""

from __future__ import annotations

import json
import math

import pytest

from probdet.errors import InputError
from probdet.experiments.baseline import FORMAT, Tolerances, check_records, format_check, read_baseline, scores
from probdet.experiments.regression import CellRecord

# two seeds of one (scenario, method) row: pooled N_A 200, N_O 200, N_C 180 -> R = P = F = 0.9
BASE = {"a--s0": (100, 100, 90), "a--s1": (100, 100, 90)}


def _baseline(cells=BASE, tolerances=None) -> dict:
    return {
        "format": FORMAT,
        "tolerances": tolerances or Tolerances(),
        "groups": {
            "g": {
                "cells": {cid: {"digest": f"d-{cid}", "N_A": a, "N_O": o, "N_C": c} for cid, (a, o, c) in cells.items()}
            }
        },
    }


def _record(cid, counts, *, status="ok", digest=None, row="scn", column="meth") -> CellRecord:
    n_a, n_o, n_c = counts
    return CellRecord(
        group="g",
        cell=cid,
        row=row,
        column=column,
        seed=int(cid[-1]),
        digest=digest or f"d-{cid}",
        status=status,
        counts={"N_A": n_a, "N_O": n_o, "N_C": n_c} if status == "ok" else None,
        frames=240,
        error=None if status == "ok" else "boom",
    )


def _check(now: dict, **kw):
    return check_records(_baseline(**kw), [_record(cid, c) for cid, c in now.items()], groups=["g"])


def test_the_same_numbers_pass():
    check = _check(BASE)
    assert not check.failed and check.findings == () and check.n_cells == 2
    (row,) = check.rows
    assert row.base == row.now == {"N_A": 200, "N_O": 200, "N_C": 180} and row.status == "ok"
    assert "regression check passed (2 cells compared in 1 rows)" in format_check(check)


def test_a_pooled_F_drop_within_the_tolerance_passes_and_beyond_it_fails():
    # 3 fewer right and 3 more false alarms per seed: N_C 174 of 200 and N_O 206 -> F 0.8571 (drop 0.043)
    beyond = _check({"a--s0": (100, 103, 87), "a--s1": (100, 103, 87)})
    assert beyond.failed and beyond.rows[0].status == "REGRESSION"
    [f] = [f for f in beyond.findings if f.kind == "regression" and "pooled F" in f.text]
    assert f.where == "scn / meth" and "0.900 -> 0.857" in f.text
    # 2 and 1 fewer right (false alarms the same): F = 2 * 177 / 397 = 0.8917 (drop 0.0083) -> passes
    within = _check({"a--s0": (100, 98, 88), "a--s1": (100, 99, 89)})
    assert not within.failed and within.rows[0].status == "ok"
    assert scores(within.rows[0].now)["F"] == pytest.approx(2 * 177 / 397)
    # a tighter F tolerance than that drop fails the same numbers
    tight = Tolerances(pooled_drop={"R": 0.05, "P": 0.05, "F": 0.005})
    assert _check({"a--s0": (100, 98, 88), "a--s1": (100, 99, 89)}, tolerances=tight).failed


def test_per_cell_bounds_on_right_detections_false_alarms_and_ground_truth():
    tol = Tolerances(pooled_drop={"R": 1.0, "P": 1.0, "F": 1.0})  # only the per-cell bounds act here
    # N_C may drop by max(3, 10 % of 90) = 9: 81 passes, 80 fails
    assert not _check({"a--s0": (100, 91, 81), "a--s1": (100, 100, 90)}, tolerances=tol).failed
    fails = _check({"a--s0": (100, 90, 80), "a--s1": (100, 100, 90)}, tolerances=tol)
    assert [(f.kind, f.where) for f in fails.findings] == [
        ("regression", "a--s0")
    ] and "N_C 90 -> 80" in fails.findings[0].text
    # false alarms (N_O - N_C) 10 may rise by max(3, 25 % of 10) = 3: 13 passes, 14 fails
    assert not _check({"a--s0": (100, 103, 90), "a--s1": (100, 100, 90)}, tolerances=tol).failed
    assert (
        "false alarms N_O - N_C 10 -> 14"
        in _check({"a--s0": (100, 104, 90), "a--s1": (100, 100, 90)}, tolerances=tol).findings[0].text
    )
    # the ground truth may move by max(2, 2 % of 100): 102 passes, 103 says the data changed
    assert not _check({"a--s0": (102, 100, 90), "a--s1": (100, 100, 90)}, tolerances=tol).failed
    moved = _check({"a--s0": (103, 100, 90), "a--s1": (100, 100, 90)}, tolerances=tol)
    assert moved.failed and "ground truth changed" in moved.findings[0].text


def test_an_improvement_beyond_the_tolerance_is_reported_but_passes():
    check = _check({"a--s0": (100, 95, 95), "a--s1": (100, 95, 95)})
    assert not check.failed
    assert {f.kind for f in check.findings} == {"better"} and check.rows[0].status == "better"
    assert "--update records it" in format_check(check)


def test_missing_new_and_redefined_cells_are_reported_and_fail():
    base = _baseline()
    absent = check_records(base, [_record("a--s0", BASE["a--s0"])], groups=["g"])
    assert absent.failed and [(f.kind, f.where) for f in absent.findings] == [("missing", "a--s1")]
    failed = check_records(
        base, [_record("a--s0", BASE["a--s0"]), _record("a--s1", (0, 0, 0), status="failed")], groups=["g"]
    )
    assert [(f.kind, f.where) for f in failed.findings] == [("missing", "a--s1")]
    assert "no result (failed: boom)" in failed.findings[0].text
    assert "MISSING: g: a--s1" in format_check(failed) and "FAILED: 1 finding(s)" in format_check(failed)
    extra = check_records(base, [_record(c, n) for c, n in BASE.items()] + [_record("a--s2", (1, 1, 1))], groups=["g"])
    assert [(f.kind, f.where) for f in extra.findings] == [("new", "a--s2")]
    redefined = check_records(
        base, [_record("a--s0", BASE["a--s0"], digest="other"), _record("a--s1", BASE["a--s1"])], groups=["g"]
    )
    assert [(f.kind, f.where) for f in redefined.findings] == [("redefined", "a--s0")]
    assert redefined.n_cells == 1  # a redefined cell is not compared


def test_groups_outside_the_run_are_expected_only_in_a_full_run():
    base = _baseline()
    base["groups"]["other"] = {"cells": {"x--s0": {"digest": "d", "N_A": 1, "N_O": 1, "N_C": 1}}}
    records = [_record(c, n) for c, n in BASE.items()]
    assert not check_records(base, records, groups=["g"]).failed  # a short run covers g only
    full = check_records(base, records, groups=["g"], stale_groups=True)
    assert [(f.kind, f.group) for f in full.findings] == [("missing", "other")]
    new_group = check_records(base, records, groups=["g", "fresh"])
    assert [(f.kind, f.group) for f in new_group.findings] == [("new", "fresh")]


def test_scores_without_detections_or_ground_truth():
    nothing_there = scores({"N_A": 0, "N_O": 5, "N_C": 0})
    assert nothing_there["P"] == 0.0 and math.isnan(nothing_there["R"]) and math.isnan(nothing_there["F"])
    # a static scene: F undefined on both sides, so only the per-cell false-alarm bound acts
    base = _baseline({"st--s0": (0, 4, 0)})
    assert not check_records(base, [_record("st--s0", (0, 7, 0), row="st")], groups=["g"]).failed
    assert check_records(base, [_record("st--s0", (0, 8, 0), row="st")], groups=["g"]).failed


def test_a_bad_baseline_file_is_one_clear_error(tmp_path):
    path = tmp_path / "b.json"
    with pytest.raises(InputError, match="no such baseline"):
        read_baseline(path)
    doc = {
        "format": FORMAT,
        "tolerances": Tolerances().to_mapping(),
        "groups": {"g": {"cells": {"c": {"digest": "d", "N_A": 1, "N_O": -1, "N_C": 0}}}},
    }
    path.write_text(json.dumps(doc))
    with pytest.raises(InputError, match=r"b\.json: key 'groups\.g\.cells\.c': needs a digest and counts"):
        read_baseline(path)
    doc["groups"]["g"]["cells"]["c"]["N_O"] = 1
    doc["tolerances"]["pooled_drop"]["F"] = -0.1
    path.write_text(json.dumps(doc))
    with pytest.raises(InputError, match=r"key 'tolerances\.pooled_drop\.F': must be a number >= 0"):
        read_baseline(path)
    path.write_text(json.dumps({**doc, "format": "probdet-regression-baseline/2"}))
    with pytest.raises(InputError, match="unsupported version"):
        read_baseline(path)
