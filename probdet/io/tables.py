"""Strict CSV tables: header required, typed columns, one-line errors naming file, row and column."""

from __future__ import annotations

import csv
import io
import math
import re
from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from probdet.errors import InputError
from probdet.io.atomic import atomic_write_text

__all__ = ["Column", "read_csv_table", "write_csv_rows", "format_float", "check_bearing_deg", "bearing_deg_text"]

Kind = Literal["int", "float", "str", "opt_float", "opt_str"]
_INT = re.compile(r"[+-]?\d{1,30}", re.ASCII)
_FLOAT = re.compile(r"[+-]?(\d+\.?\d*|\.\d+)([eE][+-]?\d+)?", re.ASCII)


@dataclass(frozen=True, slots=True)
class Column:
    """One column of a table: its name, its kind, whether it must be present.

    ``opt_float`` and ``opt_str`` allow a blank cell (NaN / ``""``); ``float`` and ``int`` do not.
    """

    name: str
    kind: Kind = "float"
    required: bool = True
    choices: tuple[str, ...] | None = None


def read_csv_table(
    path: str | Path, columns: Sequence[Column], *, allow_extra: bool = False, allow_empty: bool = False
) -> dict[str, np.ndarray]:
    """Read a CSV file with a header into named columns.

    Parameters
    ----------
    path : str or Path
        The file.
    columns : sequence of Column
        Expected columns. Missing required columns, unparseable or non-finite numbers, blank
        required cells, values outside ``choices`` and (unless ``allow_extra``) unknown columns are
        refused with :class:`InputError` naming file, row (1-based, header = row 1) and column.
    allow_empty : bool
        Accept a header with no data rows.

    Returns
    -------
    dict of str to ndarray, shape (N,)
        ``int`` columns as int64, float columns as float64 (NaN for blank ``opt_float``),
        string columns as object arrays. Absent optional columns are absent from the dict.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8-sig")
    except FileNotFoundError:
        raise InputError("file not found", source=path) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read: {exc}", source=path) from None
    reader = csv.reader(io.StringIO(text))
    try:
        rows = list(reader)
    except csv.Error as exc:
        raise InputError(f"not valid CSV: {exc}", source=path, where=f"line {reader.line_num}") from None
    while rows and not any(cell.strip() for cell in rows[-1]):
        rows.pop()
    if not rows:
        raise InputError(
            f"empty file: expected a header line '{','.join(c.name for c in columns if c.required)}'", source=path
        )
    header = [h.strip() for h in rows[0]]
    by_name = {c.name: c for c in columns}
    if "" in header:
        raise InputError(
            f"column {header.index('') + 1} of the header has no name (header is '{','.join(header)}')",
            source=path,
            where="row 1",
        )
    if len(set(header)) != len(header):
        dup = next(h for h in header if header.count(h) > 1)
        raise InputError(f"column '{dup}' appears twice in the header", source=path, where="row 1")
    missing = [c.name for c in columns if c.required and c.name not in header]
    if missing:
        raise InputError(
            f"missing column(s) {', '.join(missing)} (header is '{','.join(header)}')", source=path, where="row 1"
        )
    extra = [h for h in header if h not in by_name]
    if extra and not allow_extra:
        raise InputError(
            f"unknown column(s) {', '.join(extra)}; expected {', '.join(by_name)}", source=path, where="row 1"
        )
    body = rows[1:]
    if not body and not allow_empty:
        raise InputError("no data rows after the header", source=path)
    width = len(header)
    for i, row in enumerate(body):
        if len(row) != width:
            raise InputError(f"has {len(row)} fields, the header has {width}", source=path, where=f"row {i + 2}")
    out: dict[str, np.ndarray] = {}
    for j, name in enumerate(header):
        col = by_name.get(name)
        if col is None:
            continue
        cells = [row[j].strip() for row in body]
        out[name] = _parse(cells, col, path)
    return out


def _parse(cells: list[str], col: Column, path: Path) -> np.ndarray:
    def fail(i: int, problem: str) -> InputError:
        return InputError(problem, source=path, where=f"row {i + 2}, column '{col.name}'")

    if col.kind in ("str", "opt_str"):
        for i, s in enumerate(cells):
            if not s and col.kind == "str":
                raise fail(i, "blank value")
            if s and col.choices is not None and s not in col.choices:
                raise fail(i, f"unknown value {s!r}; expected one of {', '.join(col.choices)}")
        return np.array(cells, dtype=object)
    if col.kind == "int":
        vals = np.empty(len(cells), dtype=np.int64)
        for i, s in enumerate(cells):
            if not _INT.fullmatch(s):
                raise fail(i, f"expected an integer, got {s!r}")
            v = int(s)
            if not -(2**63) <= v < 2**63:
                raise fail(i, f"integer {s} is out of range")
            vals[i] = v
        return vals
    vals = np.empty(len(cells), dtype=float)
    for i, s in enumerate(cells):
        if not s:
            if col.kind == "opt_float":
                vals[i] = math.nan
                continue
            raise fail(i, "blank value")
        if not _FLOAT.fullmatch(s):
            if s.lower().lstrip("+-") in ("nan", "inf", "infinity"):
                raise fail(i, f"non-finite value {s!r}")
            raise fail(i, f"expected a number, got {s!r}")
        v = float(s)
        if not math.isfinite(v):
            raise fail(i, f"non-finite value {s!r}")
        vals[i] = v
    return vals


def format_float(v: float, digits: int = 6) -> str:
    """Compact, reproducible text of a float; blank for NaN (a blank CSV field)."""
    if v is None or (isinstance(v, float) and math.isnan(v)):
        return ""
    s = f"{v:.{digits}f}".rstrip("0").rstrip(".")
    return "0" if s in ("-0", "") else s


def write_csv_rows(
    path: str | Path, header: Sequence[str], rows: Iterable[Sequence[object] | Mapping[str, object]]
) -> None:
    """Write a CSV with ``header`` atomically; floats through :func:`format_float`."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(header)
    for row in rows:
        values = [row.get(h, "") for h in header] if isinstance(row, Mapping) else list(row)
        w.writerow([format_float(v) if isinstance(v, float) else v for v in values])
    atomic_write_text(path, buf.getvalue())


def check_bearing_deg(deg: np.ndarray, path: Path, col: str, rows: np.ndarray | None = None) -> None:
    """Refuse a bearing column (degrees, NaN for blank) outside [-180, 180), naming file, row and column."""
    bad = np.isfinite(deg) & ((deg < -180.0) | (deg >= 180.0))
    if np.any(bad):
        i = int(np.flatnonzero(bad)[0])
        row = int(rows[i]) if rows is not None else i + 2
        raise InputError(
            f"bearing {deg[i]:g} deg is out of range [-180, 180)", source=path, where=f"row {row}, column '{col}'"
        )


def bearing_deg_text(rad: float) -> str:
    """A bearing [rad] as the degrees text of the files, wrapped to [-180, 180); blank for NaN."""
    if not math.isfinite(rad):
        return ""
    d = float(format_float(math.degrees(math.remainder(rad, 2 * math.pi))))
    if d >= 180.0:
        d -= 360.0
    return format_float(d)
