"""``interaction.yaml`` (``probdet-interaction/1``, FORMATS.md) and the label-step grid of every interaction file."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from probdet.errors import InputError, check_format
from probdet.io.yamlio import load_yaml
from probdet.partner.map_cells import Cells

__all__ = ["FORMAT", "MAX_STEPS", "InteractionMeta", "step_times", "n_steps", "step_index", "read_meta"]

FORMAT = "probdet-interaction/1"
_STEP_TOL_S = 1e-4


MAX_STEPS = 10_000_000  # label steps of one interaction log (a week at 0.1 s)


@dataclass(frozen=True, slots=True)
class InteractionMeta:
    """``interaction.yaml``: name, duration [s], label step [s] and the map's cells."""

    name: str
    duration_s: float
    step_s: float
    cells: Cells = dataclasses.field(default_factory=Cells.default)

    def __post_init__(self) -> None:
        for n in ("duration_s", "step_s"):
            v = getattr(self, n)
            if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) or v <= 0:
                raise InputError(f"must be a positive number of seconds, got {v!r}", where=f"field '{n}'")
        if self.duration_s / self.step_s > MAX_STEPS:
            raise InputError(
                f"duration_s / step_s = {self.duration_s / self.step_s:.3g} label steps; at most "
                f"{MAX_STEPS:.0e} are supported",
                where="field 'step_s'",
            )


def step_times(duration_s: float, step_s: float) -> np.ndarray:
    """(K,) times ``k * step_s`` [s] for ``k = 0, 1, ...`` while ``t <= duration_s``.

    Examples
    --------
    >>> step_times(3.0, 1.0).tolist()
    [0.0, 1.0, 2.0, 3.0]
    """
    return np.arange(n_steps(duration_s, step_s)) * float(step_s)


def n_steps(duration_s: float, step_s: float) -> int:
    """Number of label steps ``k * step_s <= duration_s`` (k = 0, 1, ...)."""
    return int(math.floor(duration_s / step_s + 1e-9)) + 1


def step_index(t: np.ndarray, duration_s: float, step_s: float, path: Path) -> np.ndarray:
    k = np.round(t / step_s)
    off = np.abs(t - k * step_s) > _STEP_TOL_S
    if np.any(off):
        i = int(np.flatnonzero(off)[0])
        raise InputError(
            f"t={t[i]:g} is not a step time (a multiple of step_s = {step_s:g} s)",
            source=path,
            where=f"row {i + 2}, column 't'",
        )
    out = (k < 0) | (k >= n_steps(duration_s, step_s))
    if np.any(out):
        i = int(np.flatnonzero(out)[0])
        raise InputError(
            f"t={t[i]:g} is outside the run (0 .. {duration_s:g} s)", source=path, where=f"row {i + 2}, column 't'"
        )
    return k.astype(int)


def read_meta(path: Path) -> InteractionMeta:
    meta = load_yaml(path)
    if "format" not in meta:
        raise InputError(f"missing 'format: {FORMAT}'", source=path, where="field 'format'")
    try:
        check_format(meta["format"], FORMAT)
    except InputError as exc:
        raise exc.with_source(path) from None
    known = ("format", "name", "duration_s", "step_s", "bands_m", "sector_deg")
    for k in meta:
        if k not in known:
            raise InputError(f"unknown field; known fields are {', '.join(known)}", source=path, where=f"field '{k}'")
    for k in ("name", "duration_s", "step_s"):
        if k not in meta:
            raise InputError("missing required field", source=path, where=f"field '{k}'")
    try:
        cells = Cells.from_spec(meta.get("bands_m"), meta.get("sector_deg"))
        return InteractionMeta(
            name=str(meta["name"]), duration_s=meta["duration_s"], step_s=meta["step_s"], cells=cells
        )
    except InputError as exc:
        raise exc.with_source(path) from None
