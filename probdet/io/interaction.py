"""Interaction log directories, partner outputs and sensor-model files (FORMATS.md).

``RUN/interaction.yaml`` (``probdet-interaction/1``), ``events.csv`` (required), ``people.csv``
and ``labels.csv`` (optional truth); ``partners.csv`` (what ``probdet partner`` writes); and
``models/sensors/*.yaml`` (``probdet-sensors/1``). Degrees in files become radians here.
"""

from __future__ import annotations

import dataclasses
import math
import os
import shutil
import typing
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from probdet.errors import InputError, check_format
from probdet.io.atomic import atomic_write_text
from probdet.io.tables import Column, format_float, read_csv_table, write_csv_rows
from probdet.io.yamlio import dump_yaml, load_yaml
from probdet.partner.map_cells import Cells
from probdet.partner.model import (
    FUNCTIONS,
    MEASURES,
    SENSORS_FORMAT,
    STIMULI,
    Events,
    PartnerTrack,
    SensorModel,
)

__all__ = [
    "FORMAT",
    "InteractionMeta",
    "People",
    "Labels",
    "Interaction",
    "step_times",
    "read_interaction",
    "write_interaction",
    "read_events",
    "read_people",
    "read_labels",
    "read_partners",
    "write_partners",
    "load_sensor_model",
    "sensor_model_mapping",
    "people_positions",
    "label_matrix",
]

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
            raise InputError(f"duration_s / step_s = {self.duration_s / self.step_s:.3g} label steps; at most "
                             f"{MAX_STEPS:.0e} are supported", where="field 'step_s'")


@dataclass(frozen=True, slots=True)
class People:
    """``people.csv``: true positions, all arrays (M,); ``person_id`` an object array of str."""

    t: np.ndarray
    person_id: np.ndarray
    bearing_rad: np.ndarray
    range_m: np.ndarray


@dataclass(frozen=True, slots=True)
class Labels:
    """``labels.csv``: each labeler's choice per step; ``partner_id`` is ``""`` for nobody."""

    t: np.ndarray
    labeler: np.ndarray
    partner_id: np.ndarray


@dataclass(frozen=True, slots=True)
class Interaction:
    """A validated interaction directory."""

    root: Path
    meta: InteractionMeta
    events: Events
    people: People | None
    labels: Labels | None

    @property
    def steps_t(self) -> np.ndarray:
        """(K,) step times ``k * step_s`` [s] for ``k = 0, 1, ...`` while ``t <= duration_s``."""
        return step_times(self.meta.duration_s, self.meta.step_s)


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


# ---- interaction directories ------------------------------------------------------------------
def _bearing_check(deg: np.ndarray, path: Path, col: str, rows: np.ndarray | None = None) -> None:
    bad = np.isfinite(deg) & ((deg < -180.0) | (deg >= 180.0))
    if np.any(bad):
        i = int(np.flatnonzero(bad)[0])
        row = int(rows[i]) if rows is not None else i + 2
        raise InputError(
            f"bearing {deg[i]:g} deg is out of range [-180, 180)",
            source=path,
            where=f"row {row}, column '{col}'",
        )


def read_events(path: str | Path) -> Events:
    """Read and check ``events.csv`` (FORMATS.md); every problem names the file and row.

    Refused: missing columns, an unknown function, NaN or non-numeric values, time going
    backwards or negative, a bearing outside [-180, 180), a negative range, a field the function
    does not measure (it must be blank), a missing field it does measure, a tactile event
    without a stimulus and a stimulus on any other event.
    """
    path = Path(path)
    cols = read_csv_table(
        path,
        [
            Column("t"),
            Column("function", "str", choices=FUNCTIONS),
            Column("bearing_deg", "opt_float"),
            Column("range_m", "opt_float"),
            Column("stimulus", "opt_str", choices=tuple(STIMULI)),
        ],
        allow_empty=True,
    )
    t = cols["t"]
    if np.any(t < 0):
        i = int(np.flatnonzero(t < 0)[0])
        raise InputError(
            f"time {t[i]:g} is before the start (t must be >= 0)",
            source=path,
            where=f"row {i + 2}, column 't'",
        )
    back = np.flatnonzero(np.diff(t) < 0)
    if back.size:
        i = int(back[0]) + 1
        raise InputError(
            f"time goes backwards ({t[i - 1]:g} then {t[i]:g}); events must be in time order",
            source=path,
            where=f"row {i + 2}, column 't'",
        )
    func = np.array([FUNCTIONS.index(f) for f in cols["function"]], dtype=int)
    bearing_deg, range_m, stim = cols["bearing_deg"], cols["range_m"], cols["stimulus"]
    _bearing_check(bearing_deg, path, "bearing_deg")
    if np.any(range_m < 0):
        i = int(np.flatnonzero(range_m < 0)[0])
        raise InputError(
            f"range {range_m[i]:g} m is negative", source=path, where=f"row {i + 2}, column 'range_m'"
        )
    given = {
        "bearing": np.isfinite(bearing_deg),
        "range": np.isfinite(range_m),
        "stimulus": np.array([bool(s) for s in stim], dtype=bool),
    }
    column = {"bearing": "bearing_deg", "range": "range_m", "stimulus": "stimulus"}
    for k, name in enumerate(FUNCTIONS):
        mine = func == k
        for fld, has in given.items():
            if fld in MEASURES[name]:
                bad = mine & ~has
                why = (
                    f"a {name} event needs a {fld}"
                    if fld != "stimulus"
                    else "a tactile event needs a stimulus (comfortable or uncomfortable)"
                )
            else:
                bad = mine & has
                why = (
                    f"a {name} event has no {fld}: leave the field blank"
                    if fld != "stimulus"
                    else f"only tactile events carry a stimulus, this is a {name} event"
                )
            if np.any(bad):
                i = int(np.flatnonzero(bad)[0])
                raise InputError(why, source=path, where=f"row {i + 2}, column '{column[fld]}'")
    stimulus = np.array([STIMULI.get(s, 0) for s in stim], dtype=int)
    return Events(t=t, function=func, bearing_rad=np.deg2rad(bearing_deg), range_m=range_m, stimulus=stimulus)


def read_people(path: str | Path) -> People:
    """Read and check ``people.csv``: finite values, bearings in range, time increasing per person."""
    path = Path(path)
    cols = read_csv_table(
        path,
        [Column("t"), Column("person_id", "str"), Column("bearing_deg"), Column("range_m")],
        allow_empty=True,
    )
    _bearing_check(cols["bearing_deg"], path, "bearing_deg")
    if np.any(cols["range_m"] < 0):
        i = int(np.flatnonzero(cols["range_m"] < 0)[0])
        raise InputError("range must be >= 0", source=path, where=f"row {i + 2}, column 'range_m'")
    ids = cols["person_id"]
    for pid in dict.fromkeys(ids.tolist()):
        rows = np.flatnonzero(ids == pid)
        d = np.diff(cols["t"][rows])
        if np.any(d <= 0):
            j = int(np.flatnonzero(d <= 0)[0]) + 1
            raise InputError(
                f"time of person {pid!r} does not increase ({cols['t'][rows[j - 1]]:g} then "
                f"{cols['t'][rows[j]]:g})",
                source=path,
                where=f"row {rows[j] + 2}, column 't'",
            )
    return People(
        t=cols["t"], person_id=ids, bearing_rad=np.deg2rad(cols["bearing_deg"]), range_m=cols["range_m"]
    )


def read_labels(path: str | Path, *, duration_s: float, step_s: float) -> Labels:
    """Read and check ``labels.csv``: times on the step grid, one row per (step, labeler)."""
    path = Path(path)
    cols = read_csv_table(
        path, [Column("t"), Column("labeler", "str"), Column("partner_id", "opt_str")], allow_empty=True
    )
    k = _step_index(cols["t"], duration_s, step_s, path)
    seen: set[tuple[int, str]] = set()
    for i, (kk, lab) in enumerate(zip(k.tolist(), cols["labeler"].tolist(), strict=True)):
        if (kk, lab) in seen:
            raise InputError(
                f"labeler {lab!r} has two rows for t={cols['t'][i]:g}", source=path, where=f"row {i + 2}"
            )
        seen.add((kk, lab))
    return Labels(t=cols["t"], labeler=cols["labeler"], partner_id=cols["partner_id"])


def _step_index(t: np.ndarray, duration_s: float, step_s: float, path: Path) -> np.ndarray:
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
            f"t={t[i]:g} is outside the run (0 .. {duration_s:g} s)",
            source=path,
            where=f"row {i + 2}, column 't'",
        )
    return k.astype(int)


def _read_meta(path: Path) -> InteractionMeta:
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
            raise InputError(
                f"unknown field; known fields are {', '.join(known)}", source=path, where=f"field '{k}'"
            )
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


def read_interaction(root: str | Path) -> Interaction:
    """Open and validate an interaction directory; every problem is one InputError line."""
    root = Path(root)
    if not root.is_dir():
        raise InputError(
            "not an interaction directory (does not exist)" if not root.exists() else "not a directory",
            source=root,
        )
    meta = _read_meta(root / "interaction.yaml")
    events = read_events(root / "events.csv")
    people = read_people(root / "people.csv") if (root / "people.csv").exists() else None
    labels = (
        read_labels(root / "labels.csv", duration_s=meta.duration_s, step_s=meta.step_s)
        if (root / "labels.csv").exists()
        else None
    )
    if labels is not None and people is not None:
        known = set(people.person_id.tolist())
        for i, pid in enumerate(labels.partner_id.tolist()):
            if pid and pid not in known:
                raise InputError(
                    f"partner {pid!r} is not in people.csv",
                    source=root / "labels.csv",
                    where=f"row {i + 2}, column 'partner_id'",
                )
    return Interaction(root=root, meta=meta, events=events, people=people, labels=labels)


def _deg_text(rad: float) -> str:
    if not math.isfinite(rad):
        return ""
    d = float(format_float(math.degrees(math.remainder(rad, 2 * math.pi))))
    if d >= 180.0:
        d -= 360.0
    return format_float(d)


def write_interaction(
    root: str | Path,
    meta: InteractionMeta,
    events: Events,
    *,
    people: People | None = None,
    labels: Labels | None = None,
) -> Path:
    """Write an interaction directory atomically (built in ``ROOT.partial``, then renamed)."""
    root = Path(root)
    tmp = root.with_name(root.name + ".partial")
    if tmp.exists():
        shutil.rmtree(tmp)
    tmp.mkdir(parents=True)
    doc: dict[str, Any] = {
        "format": FORMAT,
        "name": meta.name,
        "duration_s": float(meta.duration_s),
        "step_s": float(meta.step_s),
        **meta.cells.to_spec(),
    }
    atomic_write_text(tmp / "interaction.yaml", dump_yaml(doc))
    stim_name = {v: k for k, v in STIMULI.items()}
    write_csv_rows(
        tmp / "events.csv",
        ["t", "function", "bearing_deg", "range_m", "stimulus"],
        (
            [
                format_float(float(events.t[i])),
                FUNCTIONS[int(events.function[i])],
                _deg_text(float(events.bearing_rad[i])),
                format_float(float(events.range_m[i])),
                stim_name.get(int(events.stimulus[i]), ""),
            ]
            for i in range(len(events))
        ),
    )
    if people is not None:
        write_csv_rows(
            tmp / "people.csv",
            ["t", "person_id", "bearing_deg", "range_m"],
            (
                [
                    format_float(float(people.t[i])),
                    people.person_id[i],
                    _deg_text(float(people.bearing_rad[i])),
                    format_float(float(people.range_m[i])),
                ]
                for i in range(len(people.t))
            ),
        )
    if labels is not None:
        write_csv_rows(
            tmp / "labels.csv",
            ["t", "labeler", "partner_id"],
            (
                [format_float(float(labels.t[i])), labels.labeler[i], labels.partner_id[i]]
                for i in range(len(labels.t))
            ),
        )
    if root.exists():
        shutil.rmtree(root)
    os.replace(tmp, root)
    return root


# ---- truth at the steps -----------------------------------------------------------------------
def people_positions(people: People, steps_t: np.ndarray) -> tuple[tuple[str, ...], np.ndarray, np.ndarray]:
    """Each person's true position at the steps, interpolated linearly on the floor.

    Returns
    -------
    ids : tuple of str, length P
    bearing_rad, range_m : ndarray, shape (P, K)
        NaN where the step lies outside the person's first and last sample.
    """
    steps = np.asarray(steps_t, dtype=float)
    ids = tuple(dict.fromkeys(people.person_id.tolist()))
    B = np.full((len(ids), steps.size), np.nan)
    R = np.full((len(ids), steps.size), np.nan)
    x = people.range_m * np.cos(people.bearing_rad)
    y = people.range_m * np.sin(people.bearing_rad)
    for p, pid in enumerate(ids):
        rows = people.person_id == pid
        t = people.t[rows]
        inside = (steps >= t[0] - 1e-6) & (steps <= t[-1] + 1e-6)
        xi = np.interp(steps, t, x[rows])
        yi = np.interp(steps, t, y[rows])
        B[p] = np.where(inside, np.arctan2(yi, xi), np.nan)
        R[p] = np.where(inside, np.hypot(xi, yi), np.nan)
    return ids, B, R


def label_matrix(labels: Labels, steps_t: np.ndarray, step_s: float) -> tuple[tuple[str, ...], np.ndarray]:
    """(L, K) object array: each labeler's partner id per step; ``""`` nobody, ``None`` no row."""
    labelers = tuple(sorted(dict.fromkeys(labels.labeler.tolist())))
    M = np.full((len(labelers), len(steps_t)), None, dtype=object)
    k = np.round(labels.t / step_s).astype(int)
    li = np.array([labelers.index(lab) for lab in labels.labeler.tolist()], dtype=int)
    M[li, k] = labels.partner_id
    return labelers, M


# ---- partners.csv -----------------------------------------------------------------------------
PARTNER_HEADER = ["t", "band", "sector_deg", "bearing_deg", "range_m", "friendliness"]


def write_partners(path: str | Path, track: PartnerTrack, cells: Cells) -> None:
    """Write ``partners.csv`` atomically, one row per step, blank fields for nobody."""
    rows = []
    for i in range(len(track.t)):
        b, s = int(track.band[i]), int(track.sector[i])
        if b < 0:
            rows.append([format_float(float(track.t[i])), "", "", "", "", ""])
        else:
            rows.append(
                [
                    format_float(float(track.t[i])),
                    cells.band_names[b],
                    format_float(float(cells.sector_centres_deg[s])),
                    _deg_text(float(track.bearing_rad[i])),
                    format_float(float(track.range_m[i]), 3),
                    format_float(float(track.friendliness[i])),
                ]
            )
    write_csv_rows(path, PARTNER_HEADER, rows)


def read_partners(path: str | Path, cells: Cells, *, duration_s: float, step_s: float) -> PartnerTrack:
    """Read ``partners.csv`` onto the full step grid (a missing step selects nobody)."""
    path = Path(path)
    cols = read_csv_table(
        path,
        [
            Column("t"),
            Column("band", "opt_str", choices=cells.band_names),
            Column("sector_deg", "opt_float"),
            Column("bearing_deg", "opt_float"),
            Column("range_m", "opt_float"),
            Column("friendliness", "opt_float"),
        ],
        allow_empty=True,
    )
    k = _step_index(cols["t"], duration_s, step_s, path)
    _, first = np.unique(k, return_index=True)
    if first.size != k.size:
        i = int(np.setdiff1d(np.arange(k.size), first)[0])
        raise InputError(f"two rows for t={cols['t'][i]:g}", source=path, where=f"row {i + 2}, column 't'")
    has_band = np.array([bool(b) for b in cols["band"]], dtype=bool)
    sector_deg = cols["sector_deg"]
    bad = has_band != np.isfinite(sector_deg)
    if np.any(bad):
        i = int(np.flatnonzero(bad)[0])
        raise InputError(
            "band and sector_deg must both be given or both be blank (nobody)",
            source=path,
            where=f"row {i + 2}",
        )
    sector = np.where(has_band, cells.sector_index_of_centre(sector_deg), -1)
    bad = has_band & (sector < 0)
    if np.any(bad):
        i = int(np.flatnonzero(bad)[0])
        raise InputError(
            f"{sector_deg[i]:g} is not a sector centre (a multiple of {cells.sector_deg:g} in [-180, 180))",
            source=path,
            where=f"row {i + 2}, column 'sector_deg'",
        )
    _bearing_check(cols["bearing_deg"], path, "bearing_deg")
    steps = step_times(duration_s, step_s)
    K = steps.size
    band = np.full(K, -1)
    sec = np.full(K, -1)
    br, rr, fr = np.full(K, np.nan), np.full(K, np.nan), np.full(K, np.nan)
    band[k] = np.array([cells.band_names.index(b) if b else -1 for b in cols["band"]], dtype=int)
    sec[k] = sector
    br[k] = np.where(has_band, np.deg2rad(cols["bearing_deg"]), np.nan)
    rr[k] = np.where(has_band, cols["range_m"], np.nan)
    fr[k] = np.where(has_band, cols["friendliness"], np.nan)
    return PartnerTrack(t=steps, band=band, sector=sec, bearing_rad=br, range_m=rr, friendliness=fr)


# ---- sensor models ----------------------------------------------------------------------------
def _file_key(field_name: str) -> str:
    return field_name[:-4] + "_deg" if field_name.endswith("_rad") else field_name


def _build(cls: type, data: Any, where: str, base: Any) -> Any:
    """Dataclass ``cls`` from a file mapping over the defaults ``base`` (an instance of ``cls``).

    ``*_deg`` keys fill ``*_rad`` fields (converted once, here); unknown keys are refused.
    """
    if not isinstance(data, dict):
        raise InputError("must be a mapping", where=f"field '{where}'" if where else None)
    hints = typing.get_type_hints(cls)
    by_key = {_file_key(f.name): f.name for f in dataclasses.fields(cls)}
    kwargs: dict[str, Any] = {f.name: getattr(base, f.name) for f in dataclasses.fields(cls)}
    for key, value in data.items():
        path = f"{where}.{key}" if where else str(key)
        if key not in by_key:
            raise InputError(f"unknown key; valid keys are {', '.join(by_key)}", where=f"field '{path}'")
        name = by_key[key]
        hint = hints[name]
        scale = math.pi / 180.0 if name.endswith("_rad") else 1.0
        if dataclasses.is_dataclass(hint):
            kwargs[name] = _build(hint, value, path, getattr(base, name))
        elif typing.get_origin(hint) is tuple:
            if not isinstance(value, list) or not all(_is_number(v) for v in value):
                raise InputError(f"must be a list of numbers, got {value!r}", where=f"field '{path}'")
            kwargs[name] = tuple(float(v) * scale for v in value)
        else:
            if not _is_number(value):
                raise InputError(f"must be a number, got {value!r}", where=f"field '{path}'")
            kwargs[name] = float(value) * scale
    try:
        return cls(**kwargs)
    except InputError as exc:
        inner = exc.where[len("field '") : -1] if exc.where and exc.where.startswith("field '") else None
        full = ".".join(p for p in (where, _file_key(inner) if inner else None) if p)
        raise InputError(exc.problem, where=f"field '{full}'" if full else None) from None


def _is_number(v: Any) -> bool:
    return isinstance(v, int | float) and not isinstance(v, bool)


def load_sensor_model(path: str | Path) -> SensorModel:
    """Read a ``probdet-sensors/1`` file into a :class:`SensorModel`; errors name file and key.

    Keys left out keep the defaults of ``SensorModel()``; unknown keys are refused.
    """
    path = Path(path)
    data = load_yaml(path)
    if "format" not in data:
        raise InputError(f"missing 'format: {SENSORS_FORMAT}'", source=path, where="field 'format'")
    try:
        check_format(data["format"], SENSORS_FORMAT)
        return _build(SensorModel, {k: v for k, v in data.items() if k != "format"}, "", SensorModel())
    except InputError as exc:
        raise exc.with_source(path) from None


def sensor_model_mapping(model: SensorModel) -> dict[str, Any]:
    """The ``probdet-sensors/1`` mapping of ``model`` (degrees where the file uses them)."""

    def conv(obj: Any) -> Any:
        out: dict[str, Any] = {}
        for f in dataclasses.fields(obj):
            v = getattr(obj, f.name)
            scale = 180.0 / math.pi if f.name.endswith("_rad") else 1.0
            if dataclasses.is_dataclass(v):
                out[_file_key(f.name)] = conv(v)
            elif isinstance(v, tuple):
                out[_file_key(f.name)] = [round(x * scale, 9) for x in v]
            else:
                out[_file_key(f.name)] = round(v * scale, 9) if math.isfinite(v) else v
        return out

    return {"format": SENSORS_FORMAT, **conv(model)}
