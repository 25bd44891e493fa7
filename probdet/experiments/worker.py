"""The two tasks an experiment runs in its workers: simulate one sequence, run one cell.

Both are plain top-level functions of picklable arguments, so a local process pool and a Dask
cluster run them alike, and neither raises on a failure of its own: it returns the error, so a
failed cell is reported and the others go on. Each uses one OpenCV thread (the parallelism is
across cells), which also keeps results independent of how many cores a worker has.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from probdet.errors import InputError
from probdet.experiments.cells import Cell, DataSpec
from probdet.experiments.config import COUNTS, METRICS, Scoring
from probdet.io.atomic import atomic_write_text

__all__ = [
    "CellJob",
    "simulate_data",
    "run_cell",
    "range_bin_edges",
    "range_binned_counts",
    "data_ready",
    "RESULT_FILE",
    "ERROR_FILE",
    "OUTPUT_FILES",
    "file_sha256",
    "check_outputs",
]

RESULT_FILE = "result.json"  # written last and atomically: its presence marks the cell done
ERROR_FILE = "error.json"
CELL_FORMAT = "probdet-cell/1"
OUTPUT_FILES = {"detection": "detections.csv", "partner": "partners.csv"}  # what a cell writes before result.json


def file_sha256(path: str | Path) -> str:
    """Hex SHA-256 of a file's bytes (read in 1 MiB blocks)."""
    h = hashlib.sha256()
    with open(path, "rb") as fh:
        for block in iter(lambda: fh.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def check_outputs(result: dict[str, Any], cell_dir: str | Path) -> str | None:
    """Why a finished cell's outputs cannot be reused, or None when each matches its hash in ``result``.

    ``result["outputs"]`` maps each output file name to its SHA-256; a result without it (an
    older probdet), a missing or unreadable file, or another hash means the cell is recomputed.
    """
    outputs = result.get("outputs")
    if not isinstance(outputs, dict) or not outputs:
        return "result.json records no output hashes"
    for name, digest in outputs.items():
        path = Path(cell_dir) / str(name)
        try:
            got = file_sha256(path)
        except FileNotFoundError:
            return f"{name} is missing"
        except OSError as exc:
            return f"{name} cannot be read ({exc.strerror or exc})"
        if got != digest:
            return f"{name} does not match its hash in result.json (changed or corrupt)"
    return None


def _limit_threads() -> None:
    import cv2

    cv2.setNumThreads(1)


def data_ready(spec: DataSpec, data_dir: str | Path) -> bool:
    """True when the data of ``spec`` is present at ``data_dir`` (directories on disk always are)."""
    if spec.path is not None:
        return True
    marker = "sequence.yaml" if spec.kind == "sequence" else "interaction.yaml"
    if spec.name == "random":  # written after the sequence: both or it is simulated again
        return (Path(data_dir) / marker).is_file() and (Path(data_dir) / "scenario.yaml").is_file()
    return (Path(data_dir) / marker).is_file()


def _describe(exc: Exception) -> str:
    """One line for a failed cell: a bad input's own line (it names the file), else the error's type and text."""
    return str(exc) if isinstance(exc, InputError) else f"{type(exc).__name__}: {exc}"


def simulate_data(spec: DataSpec, data_dir: str) -> dict[str, Any]:
    """Simulate ``spec`` into ``data_dir`` unless it is there already.

    Returns ``{"ok": True, "path": ..., "seconds": ...}`` or ``{"ok": False, "error": ...}``.
    The directory appears whole or not at all (the sequence and interaction writers build it
    beside its final name and rename it).
    """
    t0, c0 = time.perf_counter(), time.process_time()
    try:
        if not data_ready(spec, data_dir):
            _limit_threads()
            if spec.kind == "sequence":
                from probdet.experiments.simdata import apply_sim_change
                from probdet.sim.scenarios import SCENARIOS
                from probdet.sim.simulation import write_simulation

                if spec.name == "random":
                    from probdet.sim.random_build import build_random

                    base = build_random(spec.seed, spec.sim.random)
                else:
                    base = SCENARIOS[spec.name].build(spec.seed)
                sim = apply_sim_change(base, spec.sim, duration_s=spec.duration_s)
                write_simulation(sim, data_dir)
            else:
                from probdet.sim import all_scenarios

                all_scenarios()[spec.name](spec.seed, Path(data_dir))
        return {
            "ok": True,
            "path": spec.path or data_dir,
            "seconds": time.perf_counter() - t0,
            "cpu_s": time.process_time() - c0,
        }
    except Exception as exc:  # reported per cell, the run goes on
        return {
            "ok": False,
            "error": f"simulating {spec.name} seed {spec.seed} failed: {_describe(exc)}",
            "input_error": isinstance(exc, InputError),
        }


@dataclass(frozen=True, slots=True)
class CellJob:
    """Everything a worker needs to run one cell (paths as strings: they cross processes)."""

    cell: Cell
    task: str  # "detection" or "partner"
    data_dir: str  # the sequence or interaction directory
    cell_dir: str  # where the cell writes its files
    scoring: Scoring
    code: str  # package version (recorded)
    code_hash: str = ""  # hash of the package source that runs the cell (recorded)


def range_bin_edges(scoring: Scoring) -> np.ndarray:
    """Edges (B + 1,) [m] of the range bins from 0 to the evaluation range.

    Examples
    --------
    >>> range_bin_edges(Scoring(max_range_m=5.0, range_bin_m=2.0)).tolist()
    [0.0, 1.6666666666666667, 3.3333333333333335, 5.0]
    """
    n = max(1, int(math.ceil(scoring.max_range_m / scoring.range_bin_m - 1e-9)))
    return np.linspace(0.0, scoring.max_range_m, n + 1)


def range_binned_counts(seq: Any, det: Any, scoring: Scoring) -> dict[str, list]:
    """N_A, N_O, N_C per range bin: eq. 15 over the frames where a moving object is in the bin.

    A frame belongs to a bin when a moving ground-truth object's distance from the mirror axis
    lies in it (last bin closed); the frames of a bin are scored exactly as the whole sequence
    is (:func:`probdet.metrics.detection.score_detections`), so a false alarm counts against the
    bins of the frame it occurs in, and frames where nothing moves are in no bin.
    """
    from probdet.metrics.detection_files import score_sequence

    gt, cam = seq.groundtruth, seq.camera
    edges = range_bin_edges(scoring)
    dist = np.hypot(gt.x - cam.mount[0], gt.y - cam.mount[1])
    moving = np.asarray(gt.moving, dtype=bool)
    out: dict[str, list] = {"edges_m": edges.tolist(), "N_A": [], "N_O": [], "N_C": []}
    for k in range(len(edges) - 1):  # a handful of bins, each scored whole
        upper = dist <= edges[k + 1] if k == len(edges) - 2 else dist < edges[k + 1]
        frames = np.unique(gt.frame[moving & (dist >= edges[k]) & upper])
        s = score_sequence(seq, det, max_range_m=scoring.max_range_m, match_deg=scoring.match_deg, frames=frames)
        out["N_A"].append(s.N_A)
        out["N_O"].append(s.N_O)
        out["N_C"].append(s.N_C)
    return out


def _detect(job: CellJob, cell_dir: Path) -> dict[str, Any]:
    from probdet.detectors.run_on_source import run_sequence
    from probdet.io.detections import detection_rows, read_detections, write_detections
    from probdet.io.sequence import read_sequence
    from probdet.metrics.detection_files import score_sequence

    seq = read_sequence(job.data_dir)
    if seq.groundtruth is None:
        raise InputError("no groundtruth.csv: nothing to score against", source=seq.root)
    frames = run_sequence(seq, job.cell.variant.method, job.cell.variant.params)
    path = cell_dir / "detections.csv"
    write_detections(path, [r for frame, t, dets in frames for r in detection_rows(frame, t, dets)])
    det = read_detections(path)  # score what was written, as `probdet evaluate` would
    s = score_sequence(seq, det, max_range_m=job.scoring.max_range_m, match_deg=job.scoring.match_deg)
    out = {
        "counts": {"N_A": s.N_A, "N_O": s.N_O, "N_C": s.N_C},
        "metrics": {"R": s.R, "P": s.P, "F": s.F},
        "frames": len(seq),
        "range_bins": range_binned_counts(seq, det, job.scoring),
    }
    scenario = Path(seq.root) / "scenario.yaml"
    if scenario.is_file():  # a randomised scene: its factors, for binning the results
        from probdet.io.yamlio import load_yaml

        out["factors"] = dict(load_yaml(scenario).get("bins") or {})
    return out


def _partner(job: CellJob, cell_dir: Path) -> dict[str, Any]:
    from probdet.experiments.methods import sensor_model
    from probdet.io.interaction import read_interaction
    from probdet.io.partners_file import write_partners
    from probdet.metrics.partner_files import evaluate_files
    from probdet.partner import run_method

    run = read_interaction(job.data_dir)
    track = run_method(
        job.cell.variant.method, run.events, run.meta.cells, sensor_model(job.cell.variant.params), run.steps_t
    )
    path = cell_dir / "partners.csv"
    write_partners(path, track, run.meta.cells)
    s = evaluate_files(job.data_dir, path)  # score what was written, as `probdet evaluate-partner` would
    scores = s.as_dict()
    return {
        "counts": {k: scores[k] for k in COUNTS["partner"]},
        "metrics": {k: getattr(s, k) for k in METRICS["partner"]},
        "steps": s.n_steps,
    }


def _json_safe(obj: Any) -> Any:
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    if isinstance(obj, dict):
        return {k: _json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_json_safe(v) for v in obj]
    return obj


def run_cell(job: CellJob) -> dict[str, Any]:
    """Run one cell, write its files into ``job.cell_dir``, and return its result mapping.

    On success ``cell_dir`` holds ``detections.csv`` (or ``partners.csv``) and then ``result.json``
    (written last, atomically, with the SHA-256 of each output under ``outputs``: a cell is done
    when that file exists and its outputs match, :func:`check_outputs`). On failure it holds
    ``error.json`` with the error and traceback, and the mapping has ``status: failed``.
    """
    cell_dir = Path(job.cell_dir)
    cell_dir.mkdir(parents=True, exist_ok=True)
    (cell_dir / RESULT_FILE).unlink(missing_ok=True)  # a stale result (other digest) must not survive a failure
    t0, c0 = time.perf_counter(), time.process_time()
    head = {
        "format": CELL_FORMAT,
        "cell": job.cell.cell_id,
        "digest": job.cell.digest,
        "code": job.code,
        "code_hash": job.code_hash,
    }
    try:
        _limit_threads()
        body = _detect(job, cell_dir) if job.task == "detection" else _partner(job, cell_dir)
    except Exception as exc:  # the cell fails, the experiment goes on
        err = {
            **head,
            "status": "failed",
            "error": _describe(exc),
            "input_error": isinstance(exc, InputError),
            "traceback": traceback.format_exc(),
        }
        atomic_write_text(cell_dir / ERROR_FILE, json.dumps(err, indent=1) + "\n")
        return err
    name = OUTPUT_FILES[job.task]
    outputs = {name: file_sha256(cell_dir / name)}
    result = _json_safe(
        {
            **head,
            "status": "ok",
            **body,
            "outputs": outputs,
            "seconds": round(time.perf_counter() - t0, 3),
            "cpu_s": round(time.process_time() - c0, 3),
        }
    )
    atomic_write_text(cell_dir / RESULT_FILE, json.dumps(result, indent=1) + "\n")
    (cell_dir / ERROR_FILE).unlink(missing_ok=True)
    return result
