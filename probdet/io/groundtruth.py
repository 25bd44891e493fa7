"""``groundtruth.csv`` of a sequence directory (FORMATS.md): true object positions per frame."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from probdet.errors import InputError
from probdet.io.tables import Column, read_csv_table

__all__ = ["GT_KINDS", "GroundTruth", "read_groundtruth"]

GT_KINDS = ("person", "robot", "box", "other")


@dataclass(frozen=True, slots=True)
class GroundTruth:
    """True object positions in the robot frame, one row per (frame, object); all arrays (M,)."""

    frame: np.ndarray
    object_id: np.ndarray
    kind: np.ndarray
    moving: np.ndarray  # bool
    x: np.ndarray  # [m]
    y: np.ndarray  # [m]
    radius: np.ndarray  # [m]


def _first_repeat(frame: np.ndarray, object_id: np.ndarray) -> int | None:
    """The index of the first row whose (frame, object_id) an earlier row already has, or None.

    ``frame`` (N,) int and ``object_id`` (N,) str are the columns of the rows in file order.
    """
    if frame.size == 0:
        return None
    _, code = np.unique(object_id, return_inverse=True)
    key = np.stack([frame.astype(np.int64), code.astype(np.int64)], axis=1)
    _, first = np.unique(key, axis=0, return_index=True)
    seen = np.zeros(frame.size, bool)
    seen[first] = True
    return None if seen.all() else int(np.flatnonzero(~seen)[0])


def read_groundtruth(path: Path, n_frames: int | None = None) -> GroundTruth:
    """Read ``groundtruth.csv`` (FORMATS.md)."""
    cols = read_csv_table(
        path,
        [
            Column("frame", "int"),
            Column("object_id", "str"),
            Column("kind", "str", choices=GT_KINDS),
            Column("moving", "int"),
            Column("x"),
            Column("y"),
            Column("radius"),
        ],
        allow_empty=True,
    )
    bad = ~np.isin(cols["moving"], (0, 1))
    if np.any(bad):
        i = int(np.flatnonzero(bad)[0])
        raise InputError("moving must be 0 or 1", source=path, where=f"row {i + 2}, column 'moving'")
    if n_frames is not None and np.any((cols["frame"] < 0) | (cols["frame"] >= n_frames)):
        i = int(np.flatnonzero((cols["frame"] < 0) | (cols["frame"] >= n_frames))[0])
        raise InputError(
            f"frame {int(cols['frame'][i])} is not in the sequence (0..{n_frames - 1})",
            source=path,
            where=f"row {i + 2}, column 'frame'",
        )
    if np.any(cols["radius"] < 0):
        i = int(np.flatnonzero(cols["radius"] < 0)[0])
        raise InputError("radius must be >= 0", source=path, where=f"row {i + 2}, column 'radius'")
    if (i := _first_repeat(cols["frame"], cols["object_id"])) is not None:
        raise InputError(
            f"object {cols['object_id'][i]} appears twice in frame {int(cols['frame'][i])} (one row per object, frame)",
            source=path,
            where=f"row {i + 2}",
        )
    return GroundTruth(
        frame=cols["frame"],
        object_id=cols["object_id"],
        kind=cols["kind"],
        moving=cols["moving"].astype(bool),
        x=cols["x"],
        y=cols["y"],
        radius=cols["radius"],
    )
