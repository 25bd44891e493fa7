"""``detections.csv`` (FORMATS.md): one row per moving-obstacle detection after grouping."""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from probdet.detectors.base import Detection
from probdet.errors import InputError
from probdet.geometry import wrap_angle_rad
from probdet.io.tables import Column, format_float, read_csv_table, write_csv_rows

__all__ = ["DETECTION_HEADER", "DetectionTable", "read_detections", "write_detections", "detection_rows"]

DETECTION_HEADER = ["frame", "t", "bearing_deg", "range_m", "x", "y", "score"]


@dataclass(frozen=True, slots=True)
class DetectionTable:
    """Detections as columns, all (M,): frame, t [s], bearing [rad], range [m], x, y [m], score."""

    frame: np.ndarray
    t: np.ndarray
    bearing_rad: np.ndarray
    range_m: np.ndarray
    x: np.ndarray
    y: np.ndarray
    score: np.ndarray


def detection_rows(frame: int, t: float, detections: Iterable[Detection]) -> list[list[object]]:
    """CSV rows of one frame's detections (bearings converted to degrees here, once)."""
    rows = []
    for d in detections:
        b = float(np.degrees(wrap_angle_rad(d.bearing_rad)))
        rows.append(
            [
                frame,
                format_float(t, 4),
                format_float(b, 3),
                format_float(d.range_m, 4),
                format_float(d.x_m, 4),
                format_float(d.y_m, 4),
                format_float(d.score, 4),
            ]
        )
    return rows


def write_detections(path: str | Path, rows: Iterable[list[object]]) -> None:
    """Write ``detections.csv`` atomically from rows made by :func:`detection_rows`."""
    write_csv_rows(path, DETECTION_HEADER, rows)


def read_detections(path: str | Path) -> DetectionTable:
    """Read and check a ``detections.csv`` (an empty table with only the header is valid)."""
    cols = read_csv_table(
        path,
        [
            Column("frame", "int"),
            Column("t"),
            Column("bearing_deg"),
            Column("range_m"),
            Column("x"),
            Column("y"),
            Column("score"),
        ],
        allow_empty=True,
    )
    checks = [
        ("frame", cols["frame"] < 0, "frame must be >= 0"),
        ("bearing_deg", (cols["bearing_deg"] < -180) | (cols["bearing_deg"] > 180), "bearing must be in [-180, 180]"),
        ("range_m", cols["range_m"] < 0, "range must be >= 0"),
        ("score", (cols["score"] < 0) | (cols["score"] > 1), "score must be in [0, 1]"),
    ]
    for name, bad, problem in checks:
        if np.any(bad):
            i = int(np.flatnonzero(bad)[0])
            raise InputError(problem, source=path, where=f"row {i + 2}, column '{name}'")
    return DetectionTable(
        frame=cols["frame"],
        t=cols["t"],
        bearing_rad=wrap_angle_rad(np.radians(cols["bearing_deg"])),
        range_m=cols["range_m"],
        x=cols["x"],
        y=cols["y"],
        score=cols["score"],
    )
