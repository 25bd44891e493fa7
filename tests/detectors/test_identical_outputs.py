"""The whole pipeline gives the same detections as the recorded ones, byte for byte.

``data/<scenario>_s<seed>_<duration>s.<method>.csv`` were written by ``probdet detect SEQ --method
METHOD`` on ``probdet simulate SCENARIO --seed SEED --duration DURATION`` before the probabilistic
detector became a package and the compiled kernels got one dispatch point each; the probabilistic
ones again when its defaults took the turn term and the floor-motion test, and when they took the
lit-floor test, robust floor statistics and the followed gain. The simulator is
deterministic, so the sequences are rendered again here and every method must write the same file.
Three sequences that exercise the detectors: a person walking toward and past the driving robot
(p1), one crossing its path (p2), the robot rotating in place while a person walks by (p5).

The same detections must come out when Numba is absent (the numpy forms of every kernel): a
second process, where ``import numba`` fails, runs the probabilistic detector on one sequence and
its detections must equal this process's to 1e-9.
"""

import json
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from probdet.detectors.run_on_source import run_sequence
from probdet.io.detections import detection_rows, write_detections
from probdet.io.sequence import read_sequence
from probdet.sim.scenarios import SCENARIOS

DATA = Path(__file__).resolve().parent / "data"
ROOT = Path(__file__).resolve().parents[2]
SEQUENCES = (("p1", 1, 2.0), ("p2", 1, 2.0), ("p5", 2, 2.0))
METHODS = ("probabilistic", "paper", "simple")


def _name(scenario: str, seed: int, duration_s: float) -> str:
    return f"{scenario}_s{seed}_{duration_s:g}s"


@pytest.fixture(scope="module")
def sequences(tmp_path_factory):
    root = tmp_path_factory.mktemp("identical")
    return {_name(*spec): SCENARIOS[spec[0]](spec[1], root / _name(*spec), duration_s=spec[2]) for spec in SEQUENCES}


@pytest.mark.parametrize("method", METHODS)
@pytest.mark.parametrize("name", [_name(*spec) for spec in SEQUENCES])
def test_detections_are_byte_identical_to_the_recorded_ones(sequences, tmp_path, name, method):
    results = run_sequence(read_sequence(sequences[name]), method)
    out = tmp_path / "detections.csv"
    write_detections(out, [r for frame, t, dets in results for r in detection_rows(frame, t, dets)])
    want = (DATA / f"{name}.{method}.csv").read_bytes()
    assert want.count(b"\n") > 20  # every recorded sequence has detections to compare
    assert out.read_bytes() == want


_WITHOUT_NUMBA = textwrap.dedent("""
    import json, sys
    sys.modules["numba"] = None  # import numba raises ImportError: every kernel takes its numpy form
    from probdet.detectors.run_on_source import run_sequence
    from probdet.io.sequence import read_sequence
    res = run_sequence(read_sequence(sys.argv[1]), "probabilistic")
    assert "numba" not in sys.modules or sys.modules["numba"] is None
    print(json.dumps([[f, d.bearing_rad, d.range_m, d.x_m, d.y_m, d.score] for f, _, ds in res for d in ds]))
""")


def test_the_numpy_forms_give_the_same_detections_without_numba(sequences):
    pytest.importorskip("numba")  # otherwise this process runs the numpy forms too
    path = sequences[_name(*SEQUENCES[1])]
    proc = subprocess.run(
        [sys.executable, "-c", _WITHOUT_NUMBA, str(path)],
        capture_output=True,
        text=True,
        cwd=ROOT,
        env={"PYTHONPATH": str(ROOT), "PATH": "/usr/bin:/bin"},
        timeout=300,
    )
    assert proc.returncode == 0, proc.stderr
    numpy_path = np.array(json.loads(proc.stdout), dtype=float)
    compiled = np.array(
        [
            [f, d.bearing_rad, d.range_m, d.x_m, d.y_m, d.score]
            for f, _, ds in run_sequence(read_sequence(path), "probabilistic")
            for d in ds
        ]
    )
    assert compiled.shape[0] > 20
    assert numpy_path.shape == compiled.shape
    np.testing.assert_allclose(numpy_path, compiled, rtol=1e-9, atol=1e-9)
