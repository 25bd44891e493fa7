"""The runner: deterministic, identical in every execution mode, resumable, robust to failing cells."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pytest

from probdet.cli import main
from probdet.errors import InputError
from probdet.experiments.config import load_experiment
from probdet.experiments.runner import RunOptions, load_outcomes, run_experiment

from .conftest import write_config


def _with_sequences_of(ref_out: Path, results_dir: Path) -> None:
    """Start ``results_dir`` with the reference's simulated sequences (the cache), to save time."""
    shutil.copytree(ref_out / "sequences", results_dir / ref_out.name / "sequences")


def _files(out: Path) -> dict[str, bytes]:
    """cells.csv and every cell's detections / partners file (what must not depend on how it ran)."""
    files = {"cells.csv": (out / "cells.csv").read_bytes()}
    for p in sorted((out / "cells").glob("*/*.csv")):
        files[str(p.relative_to(out))] = p.read_bytes()
    return files


def test_the_reference_run_is_complete_and_shares_one_sequence_per_seed(reference):
    exp, result = reference
    assert [o.status for o in result.outcomes] == ["ok"] * 4
    assert result.simulated == 2 and result.computed == 4 and result.reused == 0
    keys = {o.cell.data.key for o in result.outcomes}
    assert len(keys) == 2 and {p.name for p in (result.out_dir / "sequences").iterdir()} == keys
    # something to compare: the person is in view and detected
    assert sum(o.result["counts"]["N_A"] for o in result.outcomes) > 0
    assert sum(o.result["counts"]["N_C"] for o in result.outcomes) > 0
    summary = json.loads((result.out_dir / "summary.json").read_text())
    assert summary["config_hash"] == exp.digest() and summary["seeds"] == [0, 1]
    assert summary["package"]["version"] and summary["cells"] == {"total": 4, "ok": 4, "failed": 0, "pending": 0}
    assert summary["method_parameters"]["probabilistic"]["confidence"] == 0.95  # the resolved defaults
    assert (result.out_dir / "report.md").read_text().count("| p2 |") == 3 + 2  # R, P, F tables + pooled rows


def test_cells_csv_matches_probdet_evaluate_on_the_written_files(reference, capsys):
    _, result = reference
    for o in result.outcomes:
        seq = result.out_dir / "sequences" / o.cell.data.key
        det = result.out_dir / "cells" / o.cell.cell_id / "detections.csv"
        assert main(["evaluate", str(seq), str(det), "--json"]) == 0
        got = json.loads(capsys.readouterr().out)
        assert {k: got[k] for k in ("N_A", "N_O", "N_C")} == o.result["counts"]


def test_range_bins_partition_the_projected_frames(reference):
    _, result = reference
    for o in result.outcomes:  # one moving person: every projected (frame, person) lies in exactly one bin
        bins, counts = o.result["range_bins"], o.result["counts"]
        assert sum(bins["N_A"]) == counts["N_A"]
        assert sum(bins["N_C"]) == counts["N_C"]
        assert sum(bins["N_O"]) <= counts["N_O"]
        assert bins["edges_m"][0] == 0.0 and bins["edges_m"][-1] == 5.0


def test_the_same_config_twice_gives_identical_files(reference, tmp_path):
    exp, ref = reference
    again = run_experiment(exp, RunOptions(results_dir=tmp_path, jobs=1))
    assert again.computed == 4
    assert _files(again.out_dir) == _files(ref.out_dir)
    # the runner writes the cell table and the summary; the report is the caller's (probdet run writes it)
    assert (again.out_dir / "summary.json").exists() and not (again.out_dir / "report.md").exists()


def test_two_processes_and_a_dask_cluster_give_identical_files(reference, tmp_path):
    exp, ref = reference
    pool = run_experiment(exp, RunOptions(results_dir=tmp_path / "pool", jobs=2))
    assert pool.computed == 4
    assert _files(pool.out_dir) == _files(ref.out_dir)
    pytest.importorskip("distributed", reason="dask[distributed] is not installed (pip install probdet[distributed])")
    _with_sequences_of(ref.out_dir, tmp_path / "dask")  # the pool run above simulated in its workers already
    dask = run_experiment(exp, RunOptions(results_dir=tmp_path / "dask", jobs=2, scheduler="local"))
    assert dask.computed == 4
    assert _files(dask.out_dir) == _files(ref.out_dir)


def test_an_interrupted_run_resumes_without_recomputing_finished_cells(reference, tmp_path):
    exp, ref = reference
    seen = []

    def stop_after_two(outcome):
        seen.append(outcome.cell.cell_id)
        if len(seen) == 2:
            raise KeyboardInterrupt

    _with_sequences_of(ref.out_dir, tmp_path)
    with pytest.raises(KeyboardInterrupt):
        run_experiment(exp, RunOptions(results_dir=tmp_path, jobs=1, on_cell=stop_after_two))
    out = tmp_path / "tiny"
    finished = sorted(p.parent.name for p in (out / "cells").glob("*/result.json"))
    assert set(seen) <= set(finished) and len(finished) < 4  # a cell already running may finish too
    rows = {r.split(",")[0]: r.split(",")[5] for r in (out / "cells.csv").read_text().splitlines()[1:]}
    assert sorted(c for c, status in rows.items() if status == "ok") == finished
    assert sum(status == "pending" for status in rows.values()) == 4 - len(finished)
    done = {c: (out / "cells" / c / "result.json").stat().st_mtime_ns for c in seen}
    # debris of a crash: a half-built sequence directory and a temporary file beside a result
    (out / "sequences" / "p2-s9.partial").mkdir(parents=True)
    (out / "cells" / seen[0] / ".result.json.x.part").write_text("{")
    resumed = run_experiment(exp, RunOptions(results_dir=tmp_path, jobs=1))
    assert resumed.reused == len(finished) and resumed.computed == 4 - len(finished)
    assert {c: (out / "cells" / c / "result.json").stat().st_mtime_ns for c in seen} == done
    assert _files(out) == _files(ref.out_dir)
    # a result from another config (digest) or a corrupt one is not taken as done
    (out / "cells" / seen[1] / "result.json").write_text("{not json")
    again = run_experiment(exp, RunOptions(results_dir=tmp_path, jobs=1))
    assert again.computed == 1 and again.reused == 3
    assert _files(out) == _files(ref.out_dir)
    # --fresh recomputes every cell and keeps the simulated sequences
    fresh = run_experiment(exp, RunOptions(results_dir=tmp_path, jobs=1, fresh=True))
    assert fresh.computed == 4 and fresh.reused == 0 and fresh.simulated == 0
    assert _files(out) == _files(ref.out_dir)


def test_a_failing_cell_is_reported_and_does_not_stop_the_others(tmp_path, capsys):
    from probdet.sim.scenarios import SCENARIOS

    bad = SCENARIOS["p2"](3, tmp_path / "nogt", duration_s=0.3)
    (bad / "groundtruth.csv").unlink()
    doc = {
        "name": "fails",
        "scenarios": [{"path": str(bad), "label": "nogt"}, "p2"],
        "methods": ["paper"],
        "seeds": [0],
        "duration_s": 1.0,
    }
    cfg = write_config(tmp_path, doc)
    # a cell that fails on bad input (the user's sequence) makes the run exit 2, naming the folder and the problem
    assert main(["run", str(cfg), "--results", str(tmp_path / "r"), "--jobs", "1", "--progress", "off"]) == 2
    err = capsys.readouterr().err
    assert f"failed nogt--paper: {bad}: no groundtruth.csv" in err
    out = tmp_path / "r" / "fails"
    rows = {r.split(",")[0]: r for r in (out / "cells.csv").read_text().splitlines()[1:]}
    assert ",failed," in rows["nogt--paper"] and "no groundtruth.csv" in rows["nogt--paper"]
    assert ",ok," in rows["p2--paper--s0"]
    assert "no groundtruth.csv" in json.loads((out / "cells" / "nogt--paper" / "error.json").read_text())["error"]
    assert not (out / "cells" / "nogt--paper" / "result.json").exists()
    assert "1 cell(s) failed" in (out / "report.md").read_text()
    # the next run retries the failed cell only
    again = run_experiment(load_experiment(cfg), RunOptions(results_dir=tmp_path / "r", jobs=1))
    assert again.computed == 1 and again.reused == 1 and len(again.failed) == 1


def test_a_cell_failing_on_a_defect_exits_1_and_one_failing_on_bad_input_exits_2(tmp_path, capsys, monkeypatch):
    from probdet.experiments import worker

    doc = {"name": "defect", "scenarios": ["p2"], "methods": ["paper"], "seeds": [0], "duration_s": 0.5}
    cfg = write_config(tmp_path, doc)
    argv = ["run", str(cfg), "--results", str(tmp_path / "r"), "--jobs", "1", "--progress", "off"]

    def broken(job, cell_dir):
        raise ZeroDivisionError("a defect")

    monkeypatch.setattr(worker, "_detect", broken)
    assert main(argv) == 1
    assert "failed p2--paper--s0: ZeroDivisionError: a defect" in capsys.readouterr().err

    def unreadable(job, cell_dir):
        raise InputError("row 3: time goes backwards", source="seq/odometry.csv")

    monkeypatch.setattr(worker, "_detect", unreadable)
    assert main(argv) == 2  # the failed cell is retried, and fails on its input
    assert "failed p2--paper--s0: seq/odometry.csv: row 3: time goes backwards" in capsys.readouterr().err
    exp = load_experiment(cfg)
    (failed,) = load_outcomes(exp, tmp_path / "r" / "defect")  # as read back from its error.json
    assert failed.status == "failed" and failed.bad_input
    monkeypatch.undo()
    assert main(argv) == 0


def test_a_defect_outranks_bad_input_in_the_exit_status(tmp_path, capsys, monkeypatch):
    from probdet.experiments import worker

    doc = {"name": "mixed", "scenarios": ["p2"], "methods": ["paper"], "seeds": [0, 1], "duration_s": 0.5}
    cfg = write_config(tmp_path, doc)

    def half_broken(job, cell_dir):  # seed 0 on bad input, seed 1 on a defect
        if job.cell.data.seed == 0:
            raise InputError("row 3: time goes backwards", source="seq/odometry.csv")
        raise ZeroDivisionError("a defect")

    monkeypatch.setattr(worker, "_detect", half_broken)
    assert main(["run", str(cfg), "--results", str(tmp_path / "r"), "--jobs", "1", "--progress", "off"]) == 1
    err = capsys.readouterr().err
    assert "time goes backwards" in err and "ZeroDivisionError: a defect" in err


def test_a_partner_experiment_scores_e1_e2_as_evaluate_partner_does(tmp_path, capsys):
    doc = {
        "name": "partners",
        "task": "partner",
        "scenarios": ["interaction_default"],
        "methods": ["paper", "evidence"],
        "seeds": [0, 1],
    }
    exp = load_experiment(write_config(tmp_path, doc))
    result = run_experiment(exp, RunOptions(results_dir=tmp_path / "r", jobs=1))
    assert [o.status for o in result.outcomes] == ["ok"] * 4
    for o in result.outcomes:
        run_dir = result.out_dir / "sequences" / o.cell.data.key
        partners = result.out_dir / "cells" / o.cell.cell_id / "partners.csv"
        assert main(["evaluate-partner", str(run_dir), str(partners), "--json"]) == 0
        got = json.loads(capsys.readouterr().out)
        counts = ("T_lab", "T_rob", "T_out", "T_exist", "T_rob_cell", "T_exist_cell")
        assert {k: got[k] for k in counts} == o.result["counts"]
    header = (result.out_dir / "cells.csv").read_text().splitlines()[0]
    assert header == (
        "cell,scenario,method,method_name,seed,status,T_lab,T_rob,T_out,T_exist,T_rob_cell,"
        "T_exist_cell,E1,E2,E1_cell,E2_cell,steps,error"
    )


def test_without_dask_the_scheduler_option_says_how_to_install_it(monkeypatch):
    import sys

    from probdet.errors import InputError
    from probdet.experiments.execution import open_backend

    monkeypatch.setitem(sys.modules, "dask", None)  # import dask now fails as if it were not installed
    monkeypatch.setitem(sys.modules, "dask.distributed", None)
    with pytest.raises(InputError, match=r"option '--scheduler': needs Dask: pip install 'probdet\[distributed\]'"):
        with open_backend(jobs=1, scheduler="local"):
            pass
    with pytest.raises(InputError, match="option '--jobs': must be a positive integer"):
        with open_backend(jobs=0):
            pass
