"""Resume reuses a finished cell only when its output file matches the hash in its result.json."""

from __future__ import annotations

import hashlib
import json
import shutil

from probdet.cli import main
from probdet.experiments.runner import RunOptions, run_experiment

from .conftest import TINY, write_config


def test_missing_or_corrupt_outputs_are_recomputed_and_said_so(reference, tmp_path, capsys):
    exp, ref = reference
    out = tmp_path / "results" / "tiny"
    shutil.copytree(ref.out_dir, out)
    cells = sorted(p for p in (out / "cells").iterdir())
    for c in cells:  # every result records the SHA-256 of the file beside it, computed independently here
        res = json.loads((c / "result.json").read_text())
        assert res["outputs"] == {"detections.csv": hashlib.sha256((c / "detections.csv").read_bytes()).hexdigest()}
    original = (cells[1] / "detections.csv").read_bytes()
    (cells[0] / "detections.csv").unlink()
    (cells[1] / "detections.csv").write_bytes(original[:-7])  # truncated
    kept = {c.name: (c / "result.json").stat().st_mtime_ns for c in cells[2:]}
    cfg = write_config(tmp_path, TINY)
    assert main(["run", str(cfg), "--results", str(tmp_path / "results"), "--jobs", "1", "--progress", "off"]) == 0
    line = capsys.readouterr().out
    assert "2 run now, 2 reused, 2 finished cell(s) recomputed because their outputs failed the check" in line
    assert f"{cells[0].name}: detections.csv is missing" in line
    assert (cells[1] / "detections.csv").read_bytes() == original
    assert (cells[0] / "detections.csv").read_bytes() == (
        ref.out_dir / "cells" / cells[0].name / "detections.csv"
    ).read_bytes()
    assert {c.name: (c / "result.json").stat().st_mtime_ns for c in cells[2:]} == kept
    # a result.json from before output hashes counts as unverified
    res = json.loads((cells[2] / "result.json").read_text())
    del res["outputs"]
    (cells[2] / "result.json").write_text(json.dumps(res))
    again = run_experiment(exp, RunOptions(results_dir=tmp_path / "results", jobs=1))
    assert again.computed == 1 and again.reused == 3
    assert again.recomputed == ((cells[2].name, "result.json records no output hashes"),)
