"""Experiment configs (``format: probdet-experiment/1``): frozen dataclasses loaded from YAML.

Every mapping of the file loads into one frozen dataclass. Unknown keys, wrong types and
impossible values are refused with an :class:`~probdet.errors.InputError` naming the file, the
key path (``methods[1].params``, ``sweep.grid.probabilistic.confidence[2]``) and the reason.
Method parameter overrides and every sweep point are checked by the method itself at load time,
so a typo fails before anything runs. The file format is described in ``experiments/README.md``.
"""

from __future__ import annotations

import json
import re
from pathlib import Path
from typing import Any

from probdet.errors import InputError, check_format
from probdet.experiments.experiment_spec import (
    COUNTS,
    FORMAT,
    METRICS,
    Experiment,
    MethodSpec,
    OverlaySpec,
    ScenarioSpec,
    Scoring,
    SweepAxis,
)
from probdet.experiments.methods import TASKS, check_params, method_names, with_value
from probdet.experiments.simdata import SimChange, parse_sim_change
from probdet.io.yamlio import load_yaml

__all__ = [
    "FORMAT",
    "ScenarioSpec",
    "MethodSpec",
    "SweepAxis",
    "Scoring",
    "OverlaySpec",
    "Experiment",
    "load_experiment",
    "parse_experiment",
    "METRICS",
    "COUNTS",
]

_LABEL = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.+-]*$")


# ---- loading ----------------------------------------------------------------------------------
_TOP = (
    "format",
    "name",
    "description",
    "task",
    "scenarios",
    "methods",
    "seeds",
    "metrics",
    "sweep",
    "duration_s",
    "scoring",
    "interval",
    "report",
)


def load_experiment(path: str | Path) -> Experiment:
    """Read and validate an experiment file; errors name the file, the key path and the reason."""
    path = Path(path)
    data = load_yaml(path)
    try:
        return parse_experiment(data, base_dir=path.resolve().parent, default_name=path.stem, source=str(path))
    except InputError as exc:
        raise exc.with_source(path) from None


def _err(where: str, problem: str) -> InputError:
    return InputError(problem, where=f"key '{where}'")


def _keys(d: Any, allowed: tuple[str, ...], where: str, required: tuple[str, ...] = ()) -> dict:
    if not isinstance(d, dict):
        raise _err(where, f"must be a mapping, got {type(d).__name__} {d!r}")
    for k in d:
        if k not in allowed:
            raise _err(f"{where}.{k}" if where else str(k), f"unknown key; valid keys are {', '.join(allowed)}")
    for k in required:
        if k not in d:
            raise _err(f"{where}.{k}" if where else k, "missing (required)")
    return d


def _str(v: Any, where: str) -> str:
    if not isinstance(v, str) or not v:
        raise _err(where, f"must be a non-empty string, got {v!r}")
    return v


def _label(v: Any, where: str) -> str:
    s = _str(v, where)
    if not _LABEL.match(s) or s == "sim":
        raise _err(where, f"{s!r} must be letters, digits and _ . + - (and not 'sim')")
    return s


def _num(v: Any, where: str) -> float:
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise _err(where, f"must be a number, got {v!r}")
    return float(v)


def _nonneg_int(v: Any, where: str) -> int:
    if isinstance(v, bool) or not isinstance(v, int) or v < 0:
        raise _err(where, f"must be a non-negative integer, got {v!r}")
    return v


def _list(v: Any, where: str) -> list:
    if not isinstance(v, list) or not v:
        raise _err(where, f"must be a non-empty list, got {v!r}")
    return v


def _check_method(task: str, method: str, params: dict, where: str) -> None:
    try:
        check_params(task, method, params)
    except InputError as exc:
        raise _err(where, exc.problem + (f" ({exc.where})" if exc.where else "")) from None


def parse_experiment(
    data: Any, *, base_dir: Path, default_name: str = "experiment", source: str | None = None
) -> Experiment:
    """Validate a loaded experiment mapping; relative paths are taken from ``base_dir``."""
    from probdet.sim import all_scenarios
    from probdet.sim.scenarios import SCENARIOS

    d = _keys(data, _TOP, "", required=("format", "scenarios", "methods"))
    try:
        check_format(d["format"], FORMAT)
    except InputError as exc:
        raise _err("format", exc.problem) from None
    name = _label(d.get("name", default_name), "name")
    description = d.get("description", "")
    if not isinstance(description, str):
        raise _err("description", f"must be a string, got {description!r}")
    task = d.get("task", "detection")
    if task not in TASKS:
        raise _err("task", f"must be one of {', '.join(TASKS)}, got {task!r}")

    # scenarios
    builtin = all_scenarios()
    scenarios: list[ScenarioSpec] = []
    for i, item in enumerate(_list(d["scenarios"], "scenarios")):
        w = f"scenarios[{i}]"
        if isinstance(item, str):
            item = {"scenario": item}
        s = _keys(item, ("scenario", "path", "label", "sim"), w)
        if ("scenario" in s) == ("path" in s):
            raise _err(w, "needs exactly one of 'scenario' (a built-in name) and 'path' (a directory)")
        sim = parse_sim_change(s["sim"], where=f"{w}.sim") if "sim" in s else SimChange()
        if "scenario" in s:
            sname = _str(s["scenario"], f"{w}.scenario")
            if sname not in builtin:
                raise _err(f"{w}.scenario", f"unknown scenario {sname!r}; valid: {', '.join(builtin)}")
            kind = "sequence" if sname in SCENARIOS else "interaction"
            if kind == "interaction" and "sim" in s:
                raise _err(f"{w}.sim", "applies to simulated sequences, not to interaction scenarios")
            if sim.random and sname != "random":
                raise _err(f"{w}.sim.random", f"sets the factor ranges of the 'random' scenario, not of {sname!r}")
            spec = ScenarioSpec(label=_label(s.get("label", sname), f"{w}.label"), kind=kind, name=sname, sim=sim)
        else:
            p = Path(_str(s["path"], f"{w}.path"))
            p = p if p.is_absolute() else (base_dir / p)
            if "sim" in s:
                raise _err(f"{w}.sim", "applies to simulated scenarios, not to a directory on disk")
            if (p / "sequence.yaml").is_file():
                kind = "sequence"
            elif (p / "interaction.yaml").is_file():
                kind = "interaction"
            else:
                raise _err(
                    f"{w}.path",
                    f"{p} is not a sequence directory (sequence.yaml) nor an interaction directory (interaction.yaml)",
                )
            spec = ScenarioSpec(label=_label(s.get("label", p.name), f"{w}.label"), kind=kind, path=str(p.resolve()))
        want = "sequence" if task == "detection" else "interaction"
        if spec.kind != want:
            raise _err(
                w,
                f"{spec.label!r} is an {spec.kind} scenario but the task is {task} "
                f"(task: {'partner' if spec.kind == 'interaction' else 'detection'} runs those)",
            )
        if any(o.label == spec.label for o in scenarios):
            raise _err(f"{w}.label", f"scenario label {spec.label!r} is used twice; give one a 'label'")
        scenarios.append(spec)

    # methods
    valid_methods = method_names(task)
    methods: list[MethodSpec] = []
    for i, item in enumerate(_list(d["methods"], "methods")):
        w = f"methods[{i}]"
        if isinstance(item, str):
            item = {"method": item}
        m = _keys(item, ("method", "label", "params"), w, required=("method",))
        mname = _str(m["method"], f"{w}.method")
        if mname not in valid_methods:
            raise _err(f"{w}.method", f"unknown {task} method {mname!r}; valid: {', '.join(valid_methods)}")
        params = m.get("params") or {}
        if not isinstance(params, dict):
            raise _err(f"{w}.params", f"must be a mapping of parameter overrides, got {params!r}")
        _check_method(task, mname, params, f"{w}.params")
        spec = MethodSpec(label=_label(m.get("label", mname), f"{w}.label"), method=mname, params=params)
        if any(o.label == spec.label for o in methods):
            raise _err(f"{w}.label", f"method label {spec.label!r} is used twice; give one a 'label'")
        methods.append(spec)

    # seeds
    seeds = tuple(_nonneg_int(v, f"seeds[{i}]") for i, v in enumerate(_list(d.get("seeds", [0]), "seeds")))
    if len(set(seeds)) != len(seeds):
        raise _err("seeds", f"repeats a seed: {list(seeds)}")

    metrics_ok = METRICS[task] + COUNTS[task]
    metrics = tuple(
        _str(v, f"metrics[{i}]") for i, v in enumerate(_list(d.get("metrics", list(METRICS[task])), "metrics"))
    )
    for i, mt in enumerate(metrics):
        if mt not in metrics_ok:
            raise _err(f"metrics[{i}]", f"unknown {task} metric {mt!r}; valid: {', '.join(metrics_ok)}")

    duration_s = None
    if d.get("duration_s") is not None:
        if task != "detection":
            raise _err("duration_s", "applies to simulated sequences; interaction scenarios have their own length")
        duration_s = _num(d["duration_s"], "duration_s")
        if not duration_s > 0:
            raise _err("duration_s", f"must be > 0 s, got {duration_s}")

    scoring = Scoring()
    if "scoring" in d:
        if task != "detection":
            raise _err("scoring", "applies to detection experiments only")
        sc = _keys(d["scoring"], ("max_range_m", "match_deg", "range_bin_m"), "scoring")
        scoring = Scoring(**{k: _num(v, f"scoring.{k}") for k, v in sc.items()})

    interval = d.get("interval", "t")
    if interval not in ("t", "bootstrap"):
        raise _err("interval", f"must be 't' or 'bootstrap', got {interval!r}")

    sweep = _parse_sweep(d.get("sweep"), task, scenarios, methods)
    overlay = _parse_report(d.get("report"), scenarios, methods, seeds)
    return Experiment(
        name=name,
        task=task,
        scenarios=tuple(scenarios),
        methods=tuple(methods),
        seeds=seeds,
        metrics=metrics,
        sweep=sweep,
        duration_s=duration_s,
        scoring=scoring,
        interval=interval,
        overlay=overlay,
        description=description.strip(),
        source=source,
    )


def _parse_sweep(
    raw: Any, task: str, scenarios: list[ScenarioSpec], methods: list[MethodSpec]
) -> tuple[SweepAxis, ...]:
    if raw is None:
        return ()
    s = _keys(raw, ("parameter", "values", "grid"), "sweep")
    if "grid" in s:
        if "parameter" in s or "values" in s:
            raise _err("sweep", "give either 'parameter' with 'values', or 'grid', not both")
        grid = s["grid"]
        if not isinstance(grid, dict) or not grid:
            raise _err("sweep.grid", f"must be a mapping of parameter paths to lists of values, got {grid!r}")
        items = [(str(k), v, f"sweep.grid.{k}") for k, v in grid.items()]
    else:
        if "parameter" not in s or "values" not in s:
            raise _err("sweep", "needs 'parameter' and 'values' (or a 'grid' of parameters)")
        items = [(_str(s["parameter"], "sweep.parameter"), s["values"], "sweep.values")]
    labels = [m.label for m in methods]
    axes: list[SweepAxis] = []
    for path, values, w in items:
        pw = "sweep.parameter" if w == "sweep.values" else w
        parts = path.split(".")
        if len(parts) < 2 or not all(parts):
            raise _err(pw, f"{path!r} must be TARGET.PARAMETER, e.g. probabilistic.confidence or sim.pixel_noise_sigma")
        if parts[0] != "sim" and parts[0] not in labels:
            raise _err(pw, f"{parts[0]!r} is neither a method label ({', '.join(labels)}) nor 'sim'")
        if parts[0] == "sim":
            if task != "detection":
                raise _err(pw, "sim.* sweeps change simulated sequences; this is a partner experiment")
            on_disk = [sc.label for sc in scenarios if sc.name is None]
            if on_disk:
                raise _err(pw, f"sim.* sweeps need simulated scenarios; {on_disk[0]!r} is a directory on disk")
            if parts[1] == "contrast":
                from probdet.sim.scenarios import CONTRAST_SCENARIOS

                plain = [sc.label for sc in scenarios if sc.name not in CONTRAST_SCENARIOS]
                if plain:
                    raise _err(pw, f"{plain[0]!r} has no floor-like bases to set a contrast on")
        vals = _list(values, w)
        for j, v in enumerate(vals):
            if isinstance(v, dict | list) or v is None:
                raise _err(f"{w}[{j}]", f"must be a number, true/false or a string, got {v!r}")
        if len({json.dumps(v) for v in vals}) != len(vals):
            raise _err(w, f"repeats a value: {vals}")
        if any(a.path == path for a in axes):
            raise _err(pw, f"{path!r} is swept twice")
        # every value must be a valid setting of its target
        for j, v in enumerate(vals):
            vw = f"{w}[{j}]"
            try:
                if parts[0] == "sim":
                    for sc in scenarios:
                        parse_sim_change(with_value(sc.sim.to_mapping(), tuple(parts[1:]), v))
                else:
                    m = next(m for m in methods if m.label == parts[0])
                    check_params(task, m.method, with_value(m.params, tuple(parts[1:]), v))
            except InputError as exc:
                raise _err(vw, f"{path} = {v!r}: {exc.problem}" + (f" ({exc.where})" if exc.where else "")) from None
        axes.append(SweepAxis(path=path, values=tuple(vals)))
    return tuple(axes)


def _parse_report(
    raw: Any, scenarios: list[ScenarioSpec], methods: list[MethodSpec], seeds: tuple[int, ...]
) -> OverlaySpec:
    if raw is None:
        return OverlaySpec()
    r = _keys(raw, ("overlay",), "report")
    o = _keys(r.get("overlay") or {}, ("scenario", "seed", "methods", "frames"), "report.overlay")
    scen = o.get("scenario")
    if scen is not None:
        scen = _str(scen, "report.overlay.scenario")
        match = [s for s in scenarios if s.label == scen]
        if not match:
            raise _err("report.overlay.scenario", f"{scen!r} is not a scenario label of this experiment")
        if match[0].kind != "sequence":
            raise _err("report.overlay.scenario", f"{scen!r} is not a sequence: overlays need camera frames")
    seed = o.get("seed")
    if seed is not None:
        seed = _nonneg_int(seed, "report.overlay.seed")
        if seed not in seeds:
            raise _err("report.overlay.seed", f"{seed} is not one of the seeds {list(seeds)}")
    labels = [m.label for m in methods]
    ms = tuple(_str(v, f"report.overlay.methods[{i}]") for i, v in enumerate(o.get("methods") or []))
    for i, lab in enumerate(ms):
        if lab not in labels:
            raise _err(f"report.overlay.methods[{i}]", f"{lab!r} is not a method label ({', '.join(labels)})")
    frames = o.get("frames", 6)
    if isinstance(frames, bool) or not isinstance(frames, int):
        raise _err("report.overlay.frames", f"must be an integer, got {frames!r}")
    return OverlaySpec(scenario=scen, seed=seed, methods=ms, frames=frames)
