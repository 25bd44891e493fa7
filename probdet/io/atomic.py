"""Atomic writes: a result is either complete or absent, never half-written.

One mechanism for files and one for directories, both built beside the target in a private
temporary name (``tempfile``: never a name a user could own) and moved into place by rename:

- :func:`atomic_path` yields a temporary file path beside ``path`` and moves it to ``path`` with
  ``os.replace`` when the block ends normally (:func:`atomic_write_bytes` and
  :func:`atomic_write_text` use it; so does any writer that needs a file name, e.g. an encoder);
- :func:`building_dir` yields a directory path to fill inside a private ``mkdtemp`` folder beside
  ``root`` and swaps it in by renames (the previous ``root`` first to a hidden name in that private
  folder, then the new one to ``root``, then the previous one removed), for library writers of
  whole directories. Callers decide whether ``root`` may be replaced (:mod:`probdet.io.outputs`).

A Ctrl-C recorded by :mod:`probdet.io.interrupt` (even one a ctypes callback swallowed) stops the
write before anything is moved into place, and the moves themselves run with Ctrl-C held back:
an interrupted command leaves the previous file or directory and no temporary one.
"""

from __future__ import annotations

import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from fnmatch import fnmatchcase
from pathlib import Path

from probdet.errors import InputError
from probdet.io import interrupt

__all__ = ["atomic_path", "atomic_write_bytes", "atomic_write_text", "building_dir", "foreign_entry"]


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


@contextmanager
def atomic_path(path: str | Path, *, suffix: str = ".part") -> Iterator[Path]:
    """A temporary file beside ``path`` to write; moved to ``path`` when the block ends normally.

    Parameters
    ----------
    path : str or Path
        The file to write (its folder is created if needed).
    suffix : str
        End of the temporary name (an encoder that picks its format by extension needs it, e.g.
        ``".partial.gif"``).

    Yields
    ------
    Path
        An existing empty file (mode 0666 minus the umask) in the same folder as ``path``. On an
        exception or a recorded Ctrl-C it is removed and ``path`` is left as it was.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp: Path | None = None
    try:
        with interrupt.deferred():  # raised once ``tmp`` is known, so the temporary file is removed
            fd, name = tempfile.mkstemp(prefix=f".{path.name}.", suffix=suffix, dir=path.parent)
            tmp = Path(name)
            try:
                os.fchmod(fd, 0o666 & ~_umask())  # mkstemp makes 0600; results are ordinary files
            finally:
                os.close(fd)
        yield tmp
        fd = os.open(tmp, os.O_RDONLY)
        try:
            os.fsync(fd)
        finally:
            os.close(fd)
        interrupt.check()
        with interrupt.deferred():
            os.replace(tmp, path)
            tmp = None
    finally:
        if tmp is not None:
            with interrupt.deferred():
                tmp.unlink(missing_ok=True)


def atomic_write_bytes(path: str | Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder (:func:`atomic_path`)."""
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as fh:
            fh.write(data)


def atomic_write_text(path: str | Path, text: str) -> None:
    """Write UTF-8 ``text`` to ``path`` atomically (see :func:`atomic_path`)."""
    atomic_write_bytes(path, text.encode("utf-8"))


def foreign_entry(root: str | Path, writes: tuple[str, ...]) -> str | None:
    """The first entry of the directory ``root`` (a ``/``-separated path relative to it) that matches none of the
    glob patterns ``writes`` (every file and folder a writer may leave there), or None.

    Examples
    --------
    >>> import tempfile
    >>> tmp = tempfile.TemporaryDirectory(); d = Path(tmp.name)
    >>> (d / "frames").mkdir(); _ = (d / "frames" / "000000.png").write_bytes(b"")
    >>> foreign_entry(d, ("frames", "frames/*.png")) is None
    True
    >>> _ = (d / "frames" / "notes.txt").write_text("mine")
    >>> foreign_entry(d, ("frames", "frames/*.png"))
    'frames/notes.txt'
    >>> tmp.cleanup()
    """
    root = Path(root)
    for dirpath, dirs, files in os.walk(root):
        base = Path(dirpath).relative_to(root)
        dirs.sort()
        for name in dirs + sorted(files):
            rel = (base / name).as_posix()
            if not any(fnmatchcase(rel, pat) for pat in writes):
                return rel
    return None


@contextmanager
def building_dir(root: str | Path, *, own: str, writes: tuple[str, ...] = ()) -> Iterator[Path]:
    """A directory to build in a private folder beside ``root``; swapped in when the block ends normally.

    Yields a path that does not exist yet (the writer creates and fills it). On success an
    existing ``root`` is renamed into the private folder, the new directory renamed to ``root``,
    and the private folder (the previous ``root`` only) removed; Ctrl-C is held back between the
    renames. On an exception or a recorded Ctrl-C only the private folder is removed.

    Parameters
    ----------
    root : str or Path
        The directory to write.
    own : str
        The file every result of this writer holds (``"sequence.yaml"``): an existing ``root`` is
        replaced only when it is empty or holds that file; any other is refused before the build.
    writes : tuple of str
        Glob patterns (relative, ``/``-separated) of every file and folder this writer may have left in a
        previous ``root``; when given, a previous ``root`` holding anything else (a user's file) is refused
        before the build, since the swap would remove it.
    """
    shown = root
    root = Path(os.path.abspath(root))
    if os.path.lexists(root) and (root.is_symlink() or not root.is_dir()):
        raise InputError("exists and is not a directory: refusing to replace it", source=shown)
    if root.is_dir() and any(root.iterdir()) and not (root / own).is_file():
        raise InputError(f"is not empty and holds no {own}: refusing to replace it", source=shown)
    if writes and root.is_dir() and (extra := foreign_entry(root, writes)) is not None:
        raise InputError(f"holds {extra}, which probdet did not write: refusing to replace it", source=shown)
    root.parent.mkdir(parents=True, exist_ok=True)
    stage: Path | None = None
    try:
        with interrupt.deferred():  # raised once ``stage`` is known, so it is removed
            stage = Path(tempfile.mkdtemp(prefix=f".{root.name}.", suffix=".partial", dir=root.parent))
        work = stage / root.name
        yield work
        interrupt.check()
        if not work.is_dir():
            work.mkdir()
        with interrupt.deferred():
            if os.path.lexists(root):
                os.rename(root, stage / ".previous")
            os.rename(work, root)
    finally:
        if stage is not None:
            with interrupt.deferred():
                shutil.rmtree(stage, ignore_errors=True)  # the private mkdtemp folder only
