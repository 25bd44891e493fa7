"""``import probdet.filters`` stays light: no Numba, OpenCV, GTSAM, matplotlib or scipy.stats.

The check runs in a fresh interpreter, since this test process has imported all of them already.
How long the import takes is measured in docs/filters.md (``python -X importtime``), not here.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np

HEAVY = ("numba", "cv2", "gtsam", "matplotlib", "scipy.stats")
ROOT = Path(__file__).resolve().parents[2]


def _loaded_after(code: str) -> list[str]:
    probe = f"import sys\n{code}\nimport json\nprint(json.dumps(sorted(sys.modules)))"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, env=env, check=True, cwd=ROOT)
    return json.loads(out.stdout.splitlines()[-1])


def test_importing_the_filters_loads_none_of_the_heavy_modules() -> None:
    loaded = set(_loaded_after("import probdet.filters"))
    assert "probdet.filters" in loaded and "probdet.filters.imm" in loaded  # the probe did import them
    assert not [m for m in HEAVY if m in loaded]
    assert "probdet.filters._compiled" not in loaded


def test_a_numpy_filter_and_a_gate_load_neither_numba_nor_scipy_stats() -> None:
    """The numpy path asked for by name never imports the compiled module; the chi-square quantile
    is computed on first use without scipy.stats."""
    loaded = set(
        _loaded_after(
            "import numpy as np\n"
            "from probdet.filters import GaussianState, chi2_threshold, predict, update\n"
            "s = predict(GaussianState(np.zeros((3, 2)), np.tile(np.eye(2), (3, 1, 1))), np.eye(2), np.eye(2),"
            " backend='numpy')\n"
            "s, r = update(s, np.ones((3, 2)), np.eye(2), np.eye(2), backend='numpy')\n"
            "assert abs(chi2_threshold(0.99, 2) - 9.2103) < 1e-4"
        )
    )
    assert not [m for m in HEAVY if m in loaded]
    assert "probdet.filters._compiled" not in loaded


def test_the_chi2_quantiles_equal_scipy_stats() -> None:
    from scipy.stats import chi2

    from probdet.filters import chi2_interval, chi2_threshold

    for confidence, dof in [(0.99, 2), (0.95, 1), (0.5, 7), (0.999, 4)]:
        assert abs(chi2_threshold(confidence, dof) - chi2.ppf(confidence, dof)) < 1e-9
    runs = np.array([1, 7, 50, 1000])
    lo, hi = chi2_interval(3, runs, 0.9)
    np.testing.assert_allclose(lo, chi2.ppf(0.05, 3 * runs) / runs, rtol=1e-12)
    np.testing.assert_allclose(hi, chi2.ppf(0.95, 3 * runs) / runs, rtol=1e-12)


def test_without_numba_the_filters_run_on_the_numpy_reference() -> None:
    """numba made unimportable (as without the ``fast`` extra): the default path is numpy, imm_step
    runs, and asking for the compiled path says how to install it."""
    loaded = set(
        _loaded_after(
            "sys.modules['numba'] = None  # import numba now raises ImportError\n"
            "import numpy as np\n"
            "from probdet.errors import InputError\n"
            "from probdet.filters import IMMState, backend, imm_step\n"
            "assert backend() == 'numpy'\n"
            "s = IMMState.broadcast(np.zeros(2), np.eye(2), np.array([0.5, 0.5]), N=4)\n"
            "s, r = imm_step(s, np.eye(2), np.stack([1e-4 * np.eye(2), np.eye(2)]), np.array([[0.9, 0.1], [0.1, 0.9]]),"
            " np.ones((4, 1)), np.eye(1, 2), np.eye(1))\n"
            "assert np.isfinite(r.d2).all() and np.allclose(s.mu.sum(1), 1.0)\n"
            "try:\n"
            "    imm_step(s, np.eye(2), np.eye(2), np.eye(2), np.ones((4, 1)), np.eye(1, 2), np.eye(1),"
            " backend='numba')\n"
            "except InputError as e:\n"
            "    assert 'pip install probdet[fast]' in str(e)\n"
            "else:\n"
            "    raise AssertionError('backend=numba without numba was accepted')"
        )
    )
    assert "probdet.filters._compiled" not in loaded
