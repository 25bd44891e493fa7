"""The short form of the regression suite against the stored baseline, through the same checker
that ``python experiments/check_regression.py`` is (experiments/README.md, "Regression").

The short groups of experiments/regression.yaml (2-s sequences) run once, in this process; their
scores must lie within the tolerances of experiments/regression_baseline.json. When a deliberate
change of the simulator or a detector moves them, the baseline is re-recorded (``--update``) and
the commit says why; this file is not edited.
"""

from __future__ import annotations

import importlib.util
import json
import shutil
from pathlib import Path

import pytest

from probdet.experiments.cells import expand_cells
from probdet.experiments.regression import load_suite

ROOT = Path(__file__).resolve().parents[2]
SUITE = ROOT / "experiments" / "regression.yaml"
BASELINE = ROOT / "experiments" / "regression_baseline.json"


def _script():
    spec = importlib.util.spec_from_file_location(
        "probdet_check_regression", ROOT / "experiments" / "check_regression.py"
    )
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    """The short form run once against the stored baseline: (exit status, stdout, results folder)."""
    import contextlib
    import io

    results = tmp_path_factory.mktemp("regression") / "results"
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        code = _script().main([str(SUITE), "--short", "--jobs", "1", "--progress", "off", "--results", str(results)])
    return code, out.getvalue(), results


def test_the_suite_and_its_baseline_describe_the_same_cells():
    suite = load_suite(SUITE)
    stored = json.loads(BASELINE.read_text(encoding="utf-8"))
    assert suite.baseline == BASELINE and [g.name for g in suite.groups] == list(stored["groups"])
    for g in suite.groups:
        entry = stored["groups"][g.name]
        assert len(entry["config_hash"]) == 64  # recorded, for the record (the cells' digests decide)
        assert {c.cell_id: c.digest for c in expand_cells(g.experiment)} == {
            cid: c["digest"] for cid, c in entry["cells"].items()
        }
        assert entry["recorded"]["revision"]
    assert any(g.short for g in suite.groups) and not all(g.short for g in suite.groups)


def test_the_short_form_is_within_the_stored_baseline(short_run):
    code, out, _ = short_run
    assert code == 0, out
    short = [g for g in load_suite(SUITE).groups if g.short]
    n = sum(len(json.loads(BASELINE.read_text())["groups"][g.name]["cells"]) for g in short)
    assert f"regression check passed ({n} cells compared" in out and n >= 4


def test_a_baseline_the_run_falls_short_of_fails_with_the_table(short_run, tmp_path, capsys):
    _, _, results = short_run
    doc = json.loads(BASELINE.read_text(encoding="utf-8"))
    cells = doc["groups"]["short"]["cells"]
    cid = next(c for c, v in cells.items() if v["N_C"] > 20)
    cells[cid]["N_C"] += 15  # the baseline claims 15 more right detections than the code makes
    cells[cid]["N_O"] += 15
    tampered = tmp_path / "baseline.json"
    tampered.write_text(json.dumps(doc))
    code = _script().main([str(SUITE), "--short", "--no-run", "--results", str(results), "--baseline", str(tampered)])
    out = capsys.readouterr().out
    assert code == 1
    assert f"REGRESSION: short: {cid}: N_C" in out and "FAILED" in out
    assert out.splitlines()[0].split()[:4] == ["group", "scenario", "method", "cells"]


def test_update_re_records_the_same_numbers_and_refuses_a_foreign_file(short_run, tmp_path, capsys):
    _, _, results = short_run
    copy = tmp_path / "baseline.json"
    shutil.copy(BASELINE, copy)
    assert (
        _script().main(
            [str(SUITE), "--short", "--no-run", "--update", "--results", str(results), "--baseline", str(copy)]
        )
        == 0
    )
    new, old = json.loads(copy.read_text()), json.loads(BASELINE.read_text())
    assert new["groups"]["short"]["cells"] == old["groups"]["short"]["cells"]  # same config, same numbers
    assert new["groups"]["table2"] == old["groups"]["table2"]  # groups the run did not cover are kept
    assert new["tolerances"] == old["tolerances"]
    notes = tmp_path / "notes.json"
    notes.write_text("{}\n")
    capsys.readouterr()
    assert (
        _script().main(
            [str(SUITE), "--short", "--no-run", "--update", "--results", str(results), "--baseline", str(notes)]
        )
        == 2
    )
    err = capsys.readouterr().err
    assert len(err.splitlines()) == 1 and "not a regression baseline written by probdet" in err
    assert notes.read_text() == "{}\n"


def test_a_bad_suite_is_one_line_naming_the_file_and_key(tmp_path, capsys):
    bad = tmp_path / "suite.yaml"
    bad.write_text(
        "format: probdet-regression/1\ngroups:\n  - {name: a, short: true, scenarios: [p2], methods: [paperr]}\n"
    )
    assert _script().main([str(bad), "--short", "--no-run", "--results", str(tmp_path / "r")]) == 2
    err = capsys.readouterr().err.strip()
    assert "\n" not in err and f"{bad}: key 'groups[0].methods[0].method': unknown detection method 'paperr'" in err
