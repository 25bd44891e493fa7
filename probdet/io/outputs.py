"""The output guard: every path a command writes is checked before any work starts.

Each command module declares its ``INPUTS`` (the argument names that hold paths it reads) and its
``OUTPUTS`` (:class:`Output`: the argument names of the paths it writes, a file or a directory).
:func:`guard_outputs` checks them all before the command runs; the command line calls it for every
command, so a command cannot forget it. The rules:

- An output is never one of the command's inputs, and never lies inside an input directory
  (paths compared after resolving symlinks). An output directory never contains an input either.
- The folder an output goes into must be writable: the nearest existing folder on the way is
  checked with ``os.access`` and by creating and removing a probe file in it (a read-only file
  system, a missing permission, or a file where a folder should be are refused here, before any
  work).
- An output **file** that exists is replaced only when it is a previous result of the same kind:
  its first bytes match what the output writes (the CSV header of ``detections.csv`` or
  ``partners.csv``, the ``format: probdet-camera/`` line of a camera file, the PNG or GIF
  signature of an image, the "Regenerate with `probdet compare" line of a results page). Any
  other existing file, a directory, or anything that is not a regular file is refused. (Inputs
  are refused first, whatever their kind.)
- An output **directory** is recognised by the marker file ``.probdet-output`` the command writes
  into it: a JSON object naming the command and listing the files it wrote. A directory with the
  same command's marker is a previous result: its listed files are replaced (and those the new
  result no longer has are removed); any other file in it is left alone. A non-empty directory
  without that marker is refused, unless ``--force`` is given; then only the command's own files
  are written beside what is there, and a foreign file of the same name is refused, never
  replaced. Nothing is ever removed that the marker does not list (no ``rmtree`` of a user's
  folder).
- A **root** folder (``probdet run --results``) holds one workspace per experiment and may hold
  anything else; it must be a directory (or new) and writable. Each experiment's folder in it is a
  workspace (:func:`claim_workspace`): its marker names the config file that owns the experiment
  name, and another config file of the same name is refused, naming both files (``--force`` hands
  the name over). Its files are written one by one, atomically, so a run can resume.
- Files are written through :mod:`probdet.io.atomic`; a directory is built in a hidden staging
  folder beside it and committed by renames (:func:`staged_dir`) while Ctrl-C is held back, so an
  interrupted or failed run leaves the previous result, never a partial file or a half directory.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import tempfile
from collections.abc import Callable, Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from probdet.errors import InputError
from probdet.io import interrupt
from probdet.io.atomic import atomic_write_text

__all__ = ["MARKER", "Output", "Signature", "csv_header", "text_prefix", "contains_line", "IMAGE",
           "guard_outputs", "check_file", "check_dir", "check_root", "check_parent", "staged_dir",
           "commit_dir", "read_marker", "input_paths", "claim_workspace", "mark_workspace"]

MARKER = ".probdet-output"
MARKER_FORMAT = "probdet-output/1"
_HEAD_BYTES = 4096

Signature = Callable[[bytes], bool]
"""The first bytes of an existing file -> whether it is a previous result of this output's kind."""


def csv_header(*columns: str) -> Signature:
    """A CSV whose first line is exactly ``columns`` joined by commas."""
    line = ",".join(columns).encode()

    def sig(head: bytes) -> bool:
        return head.split(b"\n", 1)[0].rstrip(b"\r") == line
    return sig


def text_prefix(*prefixes: bytes) -> Signature:
    """A file starting with one of ``prefixes`` (file-type magic numbers)."""
    return lambda head: head.startswith(prefixes)


def contains_line(start: str) -> Signature:
    """A text file with a line (among its first 4 KiB) that starts with ``start``."""
    key = start.encode()
    return lambda head: any(ln.lstrip().startswith(key) for ln in head.splitlines())


IMAGE = text_prefix(b"\x89PNG\r\n\x1a\n", b"\xff\xd8\xff", b"BM", b"II*\x00", b"MM\x00*")


@dataclass(frozen=True, slots=True)
class Output:
    """One path a command writes, named by its argparse destination.

    Attributes
    ----------
    dest : str
        The ``argparse`` destination holding the path (None when the option is not given).
    kind : {"file", "dir", "root"}
        A single file, a directory the command fills (and marks with :data:`MARKER`), or a root
        folder of workspaces (see :func:`check_root`).
    what : str
        What the file is, for messages ("detections CSV").
    signature : Signature, optional
        Files: how an earlier result of this output is recognised (see :func:`check_file`).
    """

    dest: str
    kind: Literal["file", "dir", "root"]
    what: str
    signature: Signature | None = None


def _abs(path: str | Path) -> Path:
    """Absolute path with every existing symlink resolved."""
    return Path(os.path.abspath(os.path.expanduser(str(path)))).resolve()


def _inside(path: Path, folder: Path) -> bool:
    return path == folder or folder in path.parents


def input_paths(args: argparse.Namespace, dests: Iterable[str]) -> list[Path]:
    """The resolved input paths held by ``dests`` (a value may be a path or a list of paths)."""
    out: list[Path] = []
    for dest in dests:
        value = getattr(args, dest, None)
        for v in value if isinstance(value, list | tuple) else [value]:
            if v is not None and str(v) != "":
                out.append(_abs(v))
    return out


def check_parent(path: str | Path, *, shown: str | Path | None = None) -> None:
    """Refuse ``path`` when the folder it goes into cannot be created or written.

    ``shown`` is the path the message names (default: ``path``).

    The nearest existing ancestor must be a directory that ``os.access`` says is writable and in
    which a probe file can be created and removed (this also catches read-only file systems and
    permissions ``os.access`` cannot see).
    """
    p = Path(os.path.abspath(os.path.expanduser(str(path))))
    path = path if shown is None else shown
    anc = p.parent
    while not os.path.lexists(anc) and anc != anc.parent:
        anc = anc.parent
    if not anc.is_dir():
        raise InputError(f"cannot write here: {anc} is not a folder", source=path)
    if not os.access(anc, os.W_OK | os.X_OK):
        raise InputError(f"cannot write here: the folder {anc} is not writable", source=path)
    try:
        with interrupt.deferred():  # never leave the probe behind
            fd, probe = tempfile.mkstemp(prefix=".probdet-probe-", dir=anc)
            os.close(fd)
            os.unlink(probe)
    except OSError as exc:
        raise InputError(f"cannot write here: {exc.strerror or exc} in the folder {anc}", source=path) from None


def _check_not_input(path: str | Path, out: Path, inputs: Sequence[Path], *, is_dir: bool) -> None:
    for inp in inputs:
        if _inside(out, inp):
            what = "is an input" if out == inp else f"lies inside the input {inp}"
            raise InputError(f"the output {what}: refusing to overwrite it", source=path)
        if is_dir and _inside(inp, out):
            raise InputError(f"the output directory contains the input {inp}: refusing to write into it",
                             source=path)


def check_file(path: str | Path, *, inputs: Sequence[Path] = (), what: str = "result",
               signature: Signature | None = None) -> Path:
    """Check an output file before any work; return its resolved path. See the module docstring.

    Raises
    ------
    InputError
        The path is an input or inside one, a directory, a special file, a file that is not a
        previous result of this kind, or in a folder that cannot be written.
    """
    out = _abs(path)
    _check_not_input(path, out, inputs, is_dir=False)
    if os.path.lexists(out) or os.path.lexists(path):
        if out.is_dir():
            raise InputError(f"is a directory; give the name of the {what} to write", source=path)
        if not out.is_file():
            raise InputError(f"exists and is not a regular file: refusing to replace it with the {what}",
                             source=path)
        try:
            with open(out, "rb") as fh:
                head = fh.read(_HEAD_BYTES)
        except OSError as exc:
            raise InputError(f"cannot read the existing file: {exc.strerror or exc}", source=path) from None
        if signature is None or not signature(head):
            raise InputError(f"exists and is not a {what} written by probdet: refusing to replace it "
                             "(remove it or choose another name)", source=path)
    check_parent(out, shown=path)
    return out


def read_marker(folder: str | Path) -> dict | None:
    """The parsed :data:`MARKER` of ``folder``, or None when it has none (or an unreadable one)."""
    try:
        data = json.loads((Path(folder) / MARKER).read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if not isinstance(data, dict) or data.get("format") != MARKER_FORMAT or not isinstance(data.get("command"), str):
        return None
    return data


def _owned(folder: Path, marker: dict | None, owner: str) -> set[str]:
    """The files of ``folder`` the marker says ``owner`` wrote (entries outside the folder ignored)."""
    if marker is None or marker.get("command") != owner or not isinstance(marker.get("files"), list):
        return set()
    root = folder.resolve()
    owned = set()
    for f in marker["files"]:
        if isinstance(f, str) and f and not os.path.isabs(f) and _inside((root / f).resolve(), root) \
                and (root / f).resolve() != root:
            owned.add(f)
    return owned


def check_dir(path: str | Path, *, owner: str, inputs: Sequence[Path] = (), force: bool = False) -> Path:
    """Check an output directory before any work; return its resolved path. See the module docstring.

    Parameters
    ----------
    owner : str
        The command as the marker names it (``"simulate"``, ``"detect --overlay"``).
    force : bool
        Accept a non-empty directory without ``owner``'s marker (only the command's files are
        written into it).
    """
    out = _abs(path)
    _check_not_input(path, out, inputs, is_dir=True)
    if os.path.lexists(out):
        if not out.is_dir():
            raise InputError("exists and is not a directory", source=path)
        marker = read_marker(out)
        if marker is not None and marker["command"] == owner:
            pass
        elif not force and marker is not None:
            raise InputError(f"was written by probdet {marker['command']}, not probdet {owner}: refusing to "
                             "write into it (--force writes only this command's files beside what is there)",
                             source=path)
        elif not force and _nonempty(out):
            raise InputError(f"is not empty and was not written by probdet {owner}: refusing to write into it "
                             "(choose a new directory, or --force to add this command's files beside what "
                             "is there)", source=path)
    check_parent(out, shown=path)
    return out


def check_root(path: str | Path, *, inputs: Sequence[Path] = ()) -> Path:
    """Check a root folder of workspaces: not an input nor inside one, a directory or new, writable."""
    out = _abs(path)
    _check_not_input(path, out, inputs, is_dir=False)
    if os.path.lexists(out) and not out.is_dir():
        raise InputError("exists and is not a directory", source=path)
    check_parent(out / MARKER, shown=path)
    return out


def claim_workspace(folder: str | Path, *, owner: str, source: str | Path, digest: str | None = None,
                    inputs: Sequence[Path] = (), force: bool = False, legacy: str | None = None) -> Path:
    """Check that ``folder`` may be the workspace of ``source`` (an experiment config); return it resolved.

    Accepted: a new or empty folder, or one whose marker names ``owner`` and either ``source`` or
    the same ``digest`` (the same config, copied or moved). A marker naming another source of
    another digest is refused, naming both files, unless ``force``. A folder without a
    marker is accepted when it holds the file ``legacy`` (written by earlier versions); any other
    non-empty folder is refused, ``force`` or not (a workspace's files are rewritten as it runs).
    """
    out = _abs(folder)
    src = _abs(source)
    _check_not_input(folder, out, inputs, is_dir=True)
    if os.path.lexists(out):
        if not out.is_dir():
            raise InputError("exists and is not a directory", source=folder)
        marker = read_marker(out)
        if marker is not None and marker["command"] != owner:
            raise InputError(f"was written by probdet {marker['command']}, not probdet {owner}: refusing to "
                             "write into it", source=folder)
        if marker is not None:
            prev = marker.get("source")
            same = Path(str(prev)) == src or (digest is not None and marker.get("digest") == digest)
            if isinstance(prev, str) and not same and not force:
                raise InputError(f"holds the results of {prev}, and {source} has the same experiment name: "
                                 "rename one, choose another --results, or --force to hand the name to "
                                 f"{source}", source=folder)
        elif _nonempty(out) and not (legacy is not None and (out / legacy).is_file()):
            raise InputError(f"is not empty and was not written by probdet {owner}: refusing to write into it "
                             "(move it away or choose another --results)", source=folder)
    check_parent(out / MARKER, shown=folder)
    return out


def mark_workspace(folder: str | Path, *, owner: str, source: str | Path, digest: str | None = None) -> None:
    """Create ``folder`` if needed and write its marker naming ``owner``, the ``source`` file and its digest."""
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    doc = {"format": MARKER_FORMAT, "command": owner, "complete": True, "source": str(_abs(source)),
           "digest": digest, "files": []}
    atomic_write_text(out / MARKER, json.dumps(doc, indent=1) + "\n")


def _nonempty(folder: Path) -> bool:
    try:
        with os.scandir(folder) as it:
            return any(True for _ in it)
    except OSError as exc:
        raise InputError(f"cannot list the directory: {exc.strerror or exc}", source=folder) from None


def _files(root: Path) -> list[str]:
    return sorted(str(p.relative_to(root)) for p in root.rglob("*") if p.is_file() or p.is_symlink())


def _write_marker(folder: Path, owner: str, files: Iterable[str], *, complete: bool) -> None:
    doc = {"format": MARKER_FORMAT, "command": owner, "complete": complete, "files": sorted(files)}
    atomic_write_text(folder / MARKER, json.dumps(doc, indent=1) + "\n")


def commit_dir(work: Path, target: Path, *, owner: str, force: bool = False) -> None:
    """Move the finished directory ``work`` to ``target`` (see the module docstring).

    A new target is one rename. Into an existing target, the marker is first rewritten as
    incomplete (listing the old and the new files, so a later run knows them as its own), each
    file is renamed into place, the old files the new result lacks are removed, and the marker is
    written complete. Ctrl-C is held back meanwhile.
    """
    files = [f for f in _files(work) if f != MARKER]
    with interrupt.deferred():
        if not os.path.lexists(target):
            _write_marker(work, owner, files, complete=True)
            target.parent.mkdir(parents=True, exist_ok=True)
            os.rename(work, target)
            return
        marker = read_marker(target)
        if not (marker is not None and marker["command"] == owner) and not force and \
                (marker is not None or _nonempty(target)):
            raise InputError(f"is not empty and was not written by probdet {owner}: refusing to write into it",
                             source=target)
        owned = _owned(target, marker, owner)
        for f in files:
            dest = target / f
            clash = (os.path.lexists(dest) and (f not in owned or dest.is_dir())) or any(
                os.path.lexists(a) and not a.is_dir() for a in dest.parents if _inside(a, target) and a != target)
            if clash:
                raise InputError(f"holds {f}, which probdet {owner} did not write: refusing to replace it",
                                 source=target)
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
        if d == root or not _inside(d, root):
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
    target = _abs(target)
    target.parent.mkdir(parents=True, exist_ok=True)
    stage = None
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
        if exc.source is not None and exc.source.startswith(str(work)):
            raise InputError(exc.problem, source=shown + exc.source[len(str(work)):], where=exc.where) from None
        raise
    finally:
        if stage is not None:
            with interrupt.deferred():
                shutil.rmtree(stage, ignore_errors=True)  # the private mkdtemp folder only


def guard_outputs(args: argparse.Namespace, *, command: str, inputs: Sequence[str],
                  outputs: Sequence[Output]) -> dict[str, Path]:
    """Check every output of a command before it runs; the resolved paths, by destination.

    The result is cached on ``args`` (``args._guarded``), so the command line's check and the
    command's own call agree and run once. ``args.force`` (when the command has ``--force``) is
    passed to directory checks. Two outputs of one command may not be the same path.
    """
    cached = getattr(args, "_guarded", None)
    if cached is not None:
        return cached
    ins = input_paths(args, inputs)
    force = bool(getattr(args, "force", False))
    done: dict[str, Path] = {}
    for o in outputs:
        value = getattr(args, o.dest, None)
        if value is None or str(value) == "":
            continue
        if o.kind == "file":
            p = check_file(value, inputs=ins, what=o.what, signature=o.signature)
        elif o.kind == "root":
            p = check_root(value, inputs=ins)
        else:
            p = check_dir(value, owner=command, inputs=ins, force=force)
        for other, q in done.items():
            if p == q:
                raise InputError(f"is given for both --{o.dest.replace('_', '-')} and "
                                 f"--{other.replace('_', '-')}", source=value)
        done[o.dest] = p
    args._guarded = done
    return done
