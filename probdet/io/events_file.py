"""``events.csv`` of an interaction log (FORMATS.md): what each sensor function reported; degrees become radians."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from probdet.errors import InputError
from probdet.io.tables import Column, check_bearing_deg, read_csv_table
from probdet.partner.model import FUNCTIONS, MEASURES, STIMULI, Events

__all__ = ["read_events"]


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
            f"time {t[i]:g} is before the start (t must be >= 0)", source=path, where=f"row {i + 2}, column 't'"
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
    check_bearing_deg(bearing_deg, path, "bearing_deg")
    if np.any(range_m < 0):
        i = int(np.flatnonzero(range_m < 0)[0])
        raise InputError(f"range {range_m[i]:g} m is negative", source=path, where=f"row {i + 2}, column 'range_m'")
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
