"""Run an experiment: simulate each sequence once, run the missing cells, write the cell table and summary.

``results/<experiment>/`` holds

- ``sequences/<scenario>-s<seed>[-<hash>]/``: the simulated data, made once per (scenario, seed,
  changes) and shared by every method, so all methods see identical frames;
- ``cells/<cell>/``: each cell's ``detections.csv`` (or ``partners.csv``) and ``result.json``,
  written last and atomically (the cell is done exactly when it exists), or ``error.json``;
- ``cells.csv`` (one row per cell, in table order) and ``summary.json`` (config hash, package
  version, resolved config, seeds); ``report.md`` is written from the returned
  :class:`~probdet.experiments.results.RunResult` by :func:`probdet.experiments.report.write_report`.

A finished cell whose digest still matches its config is never recomputed, so an interrupted
run resumes where it stopped; a failed cell is retried on the next run. The order in which
cells finish does not change any file but ``summary.json``'s ``last_run``.
"""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable
from concurrent.futures import FIRST_COMPLETED, Future, wait
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

from probdet import __version__
from probdet.experiments.cells import Cell, DataSpec, expand_cells, format_value, variants
from probdet.experiments.config import COUNTS, METRICS, Experiment
from probdet.experiments.execution import open_backend
from probdet.experiments.forget import data_key, forget_cells, forget_sequences, simulated_dirs
from probdet.experiments.provenance import code_hash, code_revision
from probdet.experiments.results import CellOutcome, RunResult
from probdet.experiments.worker import (
    ERROR_FILE,
    RESULT_FILE,
    CellJob,
    check_outputs,
    data_ready,
    run_cell,
    simulate_data,
)
from probdet.io.atomic import atomic_write_text
from probdet.io.tables import write_csv_rows

__all__ = ["RunOptions", "run_experiment", "load_outcomes", "experiment_dir", "check_resimulate"]


@dataclass(frozen=True, slots=True)
class RunOptions:
    """How to run: where results go, which backend, whether to start afresh, progress bar."""

    results_dir: Path = Path("results")
    jobs: int | None = None  # local processes (default all cores), or local Dask workers
    scheduler: str | None = None  # None: local processes; "local": a local Dask cluster; else an address
    fresh: bool = False  # recompute every cell (the simulated sequences are kept)
    resimulate: bool = False  # also simulate every sequence again
    progress: bool = False  # tqdm bar on stderr
    on_cell: Callable[[CellOutcome], None] | None = None  # called in this process as each cell ends


def experiment_dir(exp: Experiment, results_dir: str | Path) -> Path:
    """``results_dir / exp.name``."""
    return Path(results_dir) / exp.name


def check_resimulate(experiments: list[Experiment], results_dir: str | Path) -> None:
    """Refuse (InputError) before anything is removed when ``--resimulate`` would take a user's file with a
    simulated data folder of any of ``experiments`` (each run one after another, so all are checked first)."""
    for exp in experiments:
        simulated_dirs(experiment_dir(exp, results_dir), expand_cells(exp))


def _check_result(cell: Cell, cell_dir: Path) -> tuple[dict[str, Any] | None, str | None]:
    """(result.json's mapping, None) for a reusable cell; (None, why) for a finished cell whose outputs fail."""
    path = cell_dir / RESULT_FILE
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None, None
    if not isinstance(data, dict) or data.get("digest") != cell.digest or data.get("status") != "ok":
        return None, None
    why = check_outputs(data, cell_dir)
    return (None, why) if why else (data, None)


def _read_result(cell: Cell, cell_dir: Path) -> dict[str, Any] | None:
    return _check_result(cell, cell_dir)[0]


def load_outcomes(exp: Experiment, out_dir: Path) -> list[CellOutcome]:
    """The state of every cell on disk (ok, failed, or pending), without running anything."""
    outcomes = []
    for cell in expand_cells(exp):
        cdir = out_dir / "cells" / cell.cell_id
        res = _read_result(cell, cdir)
        if res is not None:
            outcomes.append(CellOutcome(cell, "ok", res, reused=True))
            continue
        try:
            err = json.loads((cdir / ERROR_FILE).read_text(encoding="utf-8"))
            if err.get("digest") == cell.digest:
                outcomes.append(
                    CellOutcome(cell, "failed", None, error=err.get("error"), bad_input=err.get("input_error") is True)
                )
                continue
        except (OSError, ValueError):
            pass
        outcomes.append(CellOutcome(cell, "pending", None))
    return outcomes


def run_experiment(exp: Experiment, options: RunOptions | None = None) -> RunResult:
    """Run every cell of ``exp`` that has no current result; write cells.csv and summary.json.

    Raises ``KeyboardInterrupt`` after writing what finished when interrupted.
    """
    t0 = time.perf_counter()
    options = options or RunOptions()
    out = experiment_dir(exp, options.results_dir)
    cells = expand_cells(exp)
    stale = simulated_dirs(out, cells) if options.resimulate else []  # checked before anything is removed
    if options.fresh or options.resimulate:
        forget_cells(out, cells)
    forget_sequences(stale)
    out.mkdir(parents=True, exist_ok=True)
    state: dict[int, CellOutcome] = {}
    todo: dict[str, list[Cell]] = {}  # data key -> cells to run on it
    specs: dict[str, DataSpec] = {}
    rechecked: list[tuple[str, str]] = []  # finished cells whose outputs failed the check, and why
    for cell in cells:
        res, why = _check_result(cell, out / "cells" / cell.cell_id)
        if why is not None:
            rechecked.append((cell.cell_id, why))
        if res is not None:
            state[cell.index] = CellOutcome(cell, "ok", res, reused=True)
        else:
            key = data_key(cell.data)
            todo.setdefault(key, []).append(cell)
            specs[key] = cell.data
    n_reused = len(state)
    n_sim, sim_cpu = 0, 0.0
    bar = None
    if options.progress and todo:
        from tqdm import tqdm

        bar = tqdm(
            total=sum(len(v) for v in todo.values()), desc=exp.name, unit="cell", file=sys.stderr, dynamic_ncols=True
        )
    try:
        if todo:
            n_sim, sim_cpu = _drive(exp, out, todo, specs, state, options, bar)
    except BaseException:
        _write_outputs(exp, out, cells, state, options, t0, n_reused, n_sim, sim_cpu)
        raise
    finally:
        if bar is not None:
            bar.close()
    return replace(
        _write_outputs(exp, out, cells, state, options, t0, n_reused, n_sim, sim_cpu), recomputed=tuple(rechecked)
    )


def _drive(
    exp: Experiment,
    out: Path,
    todo: dict[str, list[Cell]],
    specs: dict[str, DataSpec],
    state: dict[int, CellOutcome],
    options: RunOptions,
    bar: Any,
) -> tuple[int, float]:
    """Run the simulations and cells of ``todo`` on the backend; fill ``state``; return the number
    of sequences simulated and their CPU time [s].

    Ready cells go before new simulations and at most twice the backend's slots are in flight, so
    cells start as soon as their sequence exists and the progress bar's time estimate is honest.
    """
    data_dir = {k: (specs[k].path or str(out / "sequences" / k)) for k in specs}
    waiting_sims = [k for k in todo if not data_ready(specs[k], data_dir[k])]
    ready: list[Cell] = [c for k in todo if k not in waiting_sims for c in todo[k]]
    n_sims = len(waiting_sims)
    done_sims = 0
    sim_cpu = 0.0
    inflight: dict[Future, tuple[str, Any]] = {}

    def job(cell: Cell) -> CellJob:
        return CellJob(
            cell=cell,
            task=exp.task,
            data_dir=data_dir[data_key(cell.data)],
            cell_dir=str(out / "cells" / cell.cell_id),
            scoring=exp.scoring,
            code=__version__,
            code_hash=source_hash,
        )

    def finish(cell: Cell, res: dict[str, Any]) -> None:
        if res.get("status") == "ok":
            state[cell.index] = CellOutcome(cell, "ok", res)
        else:
            state[cell.index] = CellOutcome(
                cell, "failed", None, error=str(res.get("error")), bad_input=res.get("input_error") is True
            )
        if bar is not None:
            bar.update(1)
            postfix()
        if options.on_cell is not None:
            options.on_cell(state[cell.index])

    def postfix() -> None:
        if bar is not None:
            n_failed = sum(o.status == "failed" for o in state.values())
            bar.set_postfix_str(
                (f"sim {done_sims}/{n_sims}" if n_sims else "") + (f", {n_failed} failed" if n_failed else "")
            )

    source_hash = code_hash()
    interrupted: BaseException | None = None
    with open_backend(jobs=options.jobs, scheduler=options.scheduler) as backend:
        limit = 2 * backend.slots
        try:
            while ready or waiting_sims or inflight:
                while len(inflight) < limit and (ready or waiting_sims):
                    if ready:
                        cell = ready.pop(0)
                        inflight[backend.executor.submit(run_cell, job(cell))] = ("cell", cell)
                    else:
                        key = waiting_sims.pop(0)
                        inflight[backend.executor.submit(simulate_data, specs[key], data_dir[key])] = ("sim", key)
                finished, _ = wait(list(inflight), return_when=FIRST_COMPLETED)
                for fut in sorted(finished, key=lambda f: _order(inflight[f])):
                    what, item = inflight.pop(fut)
                    try:
                        res = fut.result()
                    except Exception as exc:  # the worker itself died (not an error of the cell)
                        res = {"ok": False, "status": "failed", "error": f"worker failed: {type(exc).__name__}: {exc}"}
                    if what == "sim":
                        done_sims += 1
                        sim_cpu += float(res.get("cpu_s", 0.0))
                        postfix()
                        if res.get("ok"):
                            ready.extend(todo[item])
                        else:
                            for cell in todo[item]:
                                why = {"error": res.get("error"), "input_error": res.get("input_error")}
                                finish(cell, {"status": "failed", **why})
                    else:
                        finish(item, res)
        except BaseException as exc:
            interrupted = exc
            for fut in inflight:
                fut.cancel()
    if interrupted is not None:  # the backend has closed: keep the cells that finished meanwhile
        for fut, (what, item) in inflight.items():
            if what == "cell" and fut.done() and not fut.cancelled() and fut.exception() is None:
                res = fut.result()
                if res.get("status") == "ok":
                    state[item.index] = CellOutcome(item, "ok", res)
        raise interrupted
    return done_sims, sim_cpu


def _order(entry: tuple[str, Any]) -> tuple[int, int]:
    what, item = entry
    return (0, 0) if what == "sim" else (1, item.index)


# ---- outputs ----------------------------------------------------------------------------------
def _columns(exp: Experiment) -> list[str]:
    axes = [a.path for a in exp.sweep]
    size = "frames" if exp.task == "detection" else "steps"
    return [
        "cell",
        "scenario",
        "method",
        "method_name",
        "seed",
        *axes,
        "status",
        *COUNTS[exp.task],
        *METRICS[exp.task],
        size,
        "error",
    ]


def _row(exp: Experiment, o: CellOutcome) -> dict[str, Any]:
    c = o.cell
    row: dict[str, Any] = {
        "cell": c.cell_id,
        "scenario": c.data.scenario,
        "method": c.variant.label,
        "method_name": c.variant.method,
        "seed": "" if c.data.seed is None else c.data.seed,
        "status": o.status,
        "error": (o.error or "").replace("\n", " "),
    }
    for path, v in (*c.data.sim_point, *c.variant.point):
        row[path] = format_value(v)
    if o.result is not None:
        for k, v in o.result.get("counts", {}).items():
            row[k] = v
        for k, v in o.result.get("metrics", {}).items():
            row[k] = float("nan") if v is None else float(v)
        row["frames" if exp.task == "detection" else "steps"] = o.result.get(
            "frames" if exp.task == "detection" else "steps", ""
        )
    return row


def _write_outputs(
    exp: Experiment,
    out: Path,
    cells: list[Cell],
    state: dict[int, CellOutcome],
    options: RunOptions,
    t0: float,
    n_reused: int,
    n_sim: int,
    sim_cpu: float,
) -> RunResult:
    from probdet.experiments.methods import resolved_params

    outcomes = tuple(state.get(c.index, CellOutcome(c, "pending", None)) for c in cells)
    write_csv_rows(out / "cells.csv", _columns(exp), [_row(exp, o) for o in outcomes])
    wall = time.perf_counter() - t0
    counts = {s: sum(o.status == s for o in outcomes) for s in ("ok", "failed", "pending")}
    summary = {
        "format": "probdet-experiment-summary/1",
        "experiment": exp.name,
        "config_file": exp.source,
        "config_hash": exp.digest(),
        "package": {"name": "probdet", "version": __version__, "revision": code_revision(), "source_hash": code_hash()},
        "python": sys.version.split()[0],
        "task": exp.task,
        "seeds": list(exp.seeds),
        "config": exp.to_mapping(),
        "method_parameters": {v.column: resolved_params(exp.task, v.method, v.params) for v in variants(exp)},
        "cells": {"total": len(outcomes), **counts},
        "last_run": {
            "computed": sum(1 for o in outcomes if o.status != "pending" and not o.reused),
            "reused": n_reused,
            "simulated": n_sim,
            "wall_s": round(wall, 2),
            "cpu_s": {
                "simulation": round(sim_cpu, 1),
                "cells": round(
                    sum(
                        float((o.result or {}).get("cpu_s", 0.0)) for o in outcomes if o.status == "ok" and not o.reused
                    ),
                    1,
                ),
            },
            "backend": options.scheduler or f"{options.jobs or 'all'} local",
        },
    }
    atomic_write_text(out / "summary.json", json.dumps(summary, indent=1, default=str) + "\n")
    cpu = summary["last_run"]["cpu_s"]
    result = RunResult(
        experiment=exp,
        out_dir=out,
        outcomes=outcomes,
        computed=summary["last_run"]["computed"],
        reused=n_reused,
        simulated=n_sim,
        wall_s=wall,
        cpu_s=cpu["simulation"] + cpu["cells"],
    )
    return result
