"""Output directories: the marker a command leaves in the folders it fills, and their staged commit.

The rules are those of :mod:`probdet.io.outputs` (which re-exports :func:`staged_dir`,
:func:`commit_dir` and :func:`read_marker`); this module holds the directory half of the guard.
A marker ``.probdet-output`` is a JSON object ``{"format", "command", "complete", "files"}``:
the command that wrote the folder and the files it wrote there (relative paths). ``complete`` is
false only while a commit into an existing folder is under way; a folder left so by a crash is
refused as an input (:func:`check_complete`) and re-committed whole by the next run.
"""

from __future__ import annotations

import json
import os
import shutil
import tempfile
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from fnmatch import fnmatchcase
from pathlib import Path

from probdet.errors import InputError
from probdet.io import interrupt
from probdet.io.atomic import atomic_write_text

__all__ = [
    "MARKER",
    "MARKER_FORMAT",
    "resolve_path",
    "inside",
    "nonempty",
    "read_marker",
    "owned_files",
    "check_complete",
    "find_clash",
    "commit_dir",
    "staged_dir",
]

MARKER = ".probdet-output"
MARKER_FORMAT = "probdet-output/1"


def resolve_path(path: str | Path) -> Path:
    """Absolute path as the OS will use it: symlinks followed before ``..`` (``realpath``), ``~`` expanded."""
    return Path(os.path.expanduser(str(path))).resolve()


def inside(path: Path, folder: Path) -> bool:
    """Whether ``path`` is ``folder`` or lies inside it (both resolved)."""
    return path == folder or folder in path.parents


def nonempty(folder: Path) -> bool:
    """Whether ``folder`` holds any entry (an unreadable folder is refused)."""
    try:
        with os.scandir(folder) as it:
            return any(True for _ in it)
    except OSError as exc:
        raise InputError(f"cannot list the directory: {exc.strerror or exc}", source=folder) from None


def read_marker(folder: str | Path) -> dict | None:
    """The parsed :data:`MARKER` of ``folder``, or None when it has none (or an unreadable one).

    The mapping's ``complete`` is False when a commit into the folder was cut short.
    """
    try:
        data = json.loads((Path(folder) / MARKER).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("format") != MARKER_FORMAT or not isinstance(data.get("command"), str):
        return None
    data["complete"] = data.get("complete") is not False
    return data


def check_complete(path: Path, *, shown: str | Path) -> None:
    """Refuse an input that is, or lies in, a folder whose marker says a commit was cut short."""
    for folder in (path, *path.parents[:2]):
        marker = read_marker(folder) if folder.is_dir() else None
        if marker is not None and not marker["complete"]:
            raise InputError(
                f"was left half-written by an interrupted probdet {marker['command']} ({folder}): "
                f"run probdet {marker['command']} into it again to finish it",
                source=shown,
            )


def owned_files(folder: Path, marker: dict | None, owner: str) -> set[str]:
    """The files of ``folder`` the marker says ``owner`` wrote.

    Entries outside the folder, the folder itself, and entries that are directories now are ignored.
    """
    if marker is None or marker.get("command") != owner or not isinstance(marker.get("files"), list):
        return set()
    root = folder.resolve()
    owned = set()
    for f in marker["files"]:
        if not isinstance(f, str) or not f or os.path.isabs(f):
            continue
        p = root / f
        if inside(p.resolve(), root) and p.resolve() != root and not (p.is_dir() and not p.is_symlink()):
            owned.add(f)
    return owned


def find_clash(folder: Path, owned: set[str], names: Iterable[str]) -> str | None:
    """The first entry of ``folder`` the command would write over but does not own, or None.

    ``names`` are the relative (``/``-separated) paths of every file the command may write there,
    or glob patterns of them; a foreign file matching one, a foreign folder where a file goes, or
    a foreign file where a folder goes is a clash. Plain names are looked up in a set, so a commit
    of many files costs one pass over the folder.
    """
    literal = {n for n in names if not any(c in n for c in "*?[")}
    pats = tuple(n for n in names if n not in literal)
    if not literal and not pats:
        return None
    folders = {str(Path(n).parent.as_posix()) for n in literal} | {p.split("/", 1)[0] for p in pats if "/" in p}
    folders = {f for d in folders for f in _ancestors(d)}
    for dirpath, dirs, files in os.walk(folder):
        base = Path(dirpath).relative_to(folder)
        for name in sorted(dirs) + sorted(files):
            rel = (base / name).as_posix()
            if rel == MARKER or rel in owned:
                continue
            p = Path(dirpath) / name
            hit = rel in literal or any(fnmatchcase(rel, pat) for pat in pats)
            if p.is_dir() and not p.is_symlink():
                if hit:
                    return rel
            elif hit or rel in folders:
                return rel
    return None


def _ancestors(folder: str) -> list[str]:
    """``"a/b/c"`` -> ``["a", "a/b", "a/b/c"]`` (nothing for ``"."``)."""
    parts = [] if folder in ("", ".") else folder.split("/")
    return ["/".join(parts[: i + 1]) for i in range(len(parts))]


def _files(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*") if p.is_file() or p.is_symlink())


def _write_marker(folder: Path, owner: str, files: Iterable[str], *, complete: bool) -> None:
    doc = {"format": MARKER_FORMAT, "command": owner, "complete": complete, "files": sorted(files)}
    atomic_write_text(folder / MARKER, json.dumps(doc, indent=1) + "\n")


def commit_dir(work: Path, target: Path, *, owner: str, force: bool = False) -> None:
    """Move the finished directory ``work`` to ``target`` (see :mod:`probdet.io.outputs`).

    A new target is one rename. Into an existing target, every clash is looked for first (nothing
    is moved if there is one); then the marker is rewritten as incomplete (listing the old and the
    new files, so a later run knows them as its own), each file is renamed into place, the old
    files the new result lacks are removed, and the marker is written complete. Ctrl-C is held
    back meanwhile; after a crash the incomplete marker makes the next run re-commit every file.
    """
    files = [f for f in _files(work) if f != MARKER]
    with interrupt.deferred():
        if not os.path.lexists(target):
            _write_marker(work, owner, files, complete=True)
            target.parent.mkdir(parents=True, exist_ok=True)
            os.rename(work, target)
            return
        marker = read_marker(target)
        if (
            not (marker is not None and marker["command"] == owner)
            and not force
            and (marker is not None or nonempty(target))
        ):
            raise InputError(
                f"is not empty and was not written by probdet {owner}: refusing to write into it", source=target
            )
        owned = owned_files(target, marker, owner)
        clash = find_clash(target, owned, files)
        if clash is not None:
            raise InputError(
                f"holds {clash}, which probdet {owner} did not write: refusing to replace it", source=target
            )
        _write_marker(target, owner, owned | set(files), complete=False)
        for f in files:
            (target / f).parent.mkdir(parents=True, exist_ok=True)
            os.replace(work / f, target / f)
        for f in sorted(owned - set(files)):
            (target / f).unlink(missing_ok=True)
            _prune(target / f, target)
        _write_marker(target, owner, files, complete=True)


def _prune(path: Path, root: Path) -> None:
    """Remove the now-empty folders between ``path`` and ``root`` (rmdir: never a non-empty one)."""
    for d in path.parents:
        if d == root or not inside(d, root):
            return
        try:
            d.rmdir()
        except OSError:
            return


@contextmanager
def staged_dir(target: str | Path, *, owner: str, force: bool = False) -> Iterator[Path]:
    """Build an output directory in a hidden staging folder beside ``target``; commit it on success.

    Yields a path that does not exist yet, inside a private folder made by ``mkdtemp`` next to
    ``target``: the writer creates it and fills it. When the block ends normally (and no Ctrl-C
    was recorded) the result is committed by :func:`commit_dir`; in every case the staging folder,
    which holds only what this block wrote, is removed.
    """
    shown = str(target)
    target = resolve_path(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    stage = None
    work = None
    try:
        with interrupt.deferred():  # a Ctrl-C here is raised once ``stage`` is known, so it is removed
            stage = Path(tempfile.mkdtemp(prefix=f".{target.name}.", suffix=".partial", dir=target.parent))
        work = stage / target.name
        yield work
        interrupt.check()
        if not work.is_dir():
            work.mkdir()
        commit_dir(work, target, owner=owner, force=force)
    except InputError as exc:  # a writer's message names the staging folder: name the output instead
        if work is not None and exc.source is not None and exc.source.startswith(str(work)):
            raise InputError(exc.problem, source=shown + exc.source[len(str(work)) :], where=exc.where) from None
        raise
    finally:
        if stage is not None:
            with interrupt.deferred():
                shutil.rmtree(stage, ignore_errors=True)  # the private mkdtemp folder only
