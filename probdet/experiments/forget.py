"""What ``--fresh`` and ``--resimulate`` remove from an experiment's folder: only what the runner wrote.

``--fresh`` removes each cell's result files (and the cell's folder when that leaves it empty);
``--resimulate`` also removes the simulated data folders of ``sequences/``, after checking every one of
them (of every experiment of the command) for a file the simulator does not write.
"""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

from probdet.errors import InputError
from probdet.experiments.cells import Cell, DataSpec
from probdet.experiments.worker import ERROR_FILE, RESULT_FILE
from probdet.io.atomic import foreign_entry
from probdet.io.interaction import INTERACTION_WRITES
from probdet.io.sequence import SEQUENCE_WRITES

__all__ = ["data_key", "forget_cells", "simulated_dirs", "forget_sequences"]

CELL_FILES = (RESULT_FILE, ERROR_FILE, "detections.csv", "partners.csv")
DATA_META = ("sequence.yaml", "interaction.yaml")


def data_key(ds: DataSpec) -> str:
    """The name of a cell's data: its folder under ``sequences/`` when simulated, else the data's path."""
    return ds.path if ds.path is not None else ds.key


def forget_cells(out: Path, cells: list[Cell]) -> None:
    """--fresh: remove the files the runner wrote for ``cells`` (nothing else, and no folder a user filled)."""
    for cell in cells:
        cdir = out / "cells" / cell.cell_id
        for name in CELL_FILES:
            p = cdir / name
            if p.is_file() and not p.is_symlink():
                p.unlink()
        try:
            cdir.rmdir()  # only when now empty
        except OSError:
            pass


def simulated_dirs(out: Path, cells: list[Cell]) -> list[Path]:
    """--resimulate: the folders of ``out/sequences/`` holding the simulated data of ``cells``, each checked.

    A folder counts only when it holds a sequence or an interaction log's metadata file (the simulator's
    output); one that also holds anything the simulator does not write (a user's file) is refused with an
    InputError, so that nothing is removed when any folder would take a user's file with it.
    """
    seqs = out / "sequences"
    keys = sorted({data_key(c.data) for c in cells if c.data.path is None})
    dirs = [seqs / k for k in keys]
    dirs = [d for d in dirs if not d.is_symlink() and d.is_dir() and any((d / m).is_file() for m in DATA_META)]
    for d in dirs:
        extra = foreign_entry(d, SEQUENCE_WRITES if (d / DATA_META[0]).is_file() else INTERACTION_WRITES)
        if extra is not None:
            raise InputError(
                f"holds {extra}, which probdet did not write: refusing to remove it (--resimulate)", source=d
            )
    return dirs


def forget_sequences(dirs: list[Path]) -> None:
    """--resimulate: remove the checked folders ``dirs`` (from :func:`simulated_dirs`).

    Each is first renamed to a private hidden name beside it, so a crash never leaves half a sequence
    that would count as present.
    """
    for d in dirs:
        key = d.name
        trash = Path(tempfile.mkdtemp(prefix=f".{key}.", suffix=".old", dir=d.parent))
        d.rename(trash / key)
        shutil.rmtree(trash)
