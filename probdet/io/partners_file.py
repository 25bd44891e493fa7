"""``partners.csv`` (FORMATS.md): the partner a method chose at each label step, what ``probdet partner`` writes."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from probdet.errors import InputError
from probdet.io.interaction_meta import step_index, step_times
from probdet.io.tables import Column, bearing_deg_text, check_bearing_deg, format_float, read_csv_table, write_csv_rows
from probdet.partner.map_cells import Cells
from probdet.partner.model import PartnerTrack

__all__ = ["PARTNER_HEADER", "write_partners", "read_partners"]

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
                    bearing_deg_text(float(track.bearing_rad[i])),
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
    k = step_index(cols["t"], duration_s, step_s, path)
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
            "band and sector_deg must both be given or both be blank (nobody)", source=path, where=f"row {i + 2}"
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
    check_bearing_deg(cols["bearing_deg"], path, "bearing_deg")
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
