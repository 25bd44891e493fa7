"""The output guard: every path a command writes is checked before any work starts.

Each command module declares its ``INPUTS`` (the argument names that hold paths it reads) and its
``OUTPUTS`` (:class:`Output`: the argument names of the paths it writes, a file or a directory).
:func:`guard_outputs` checks them all before the command runs; the command line calls it for every
command, so a command cannot forget it. The principle: no command ever deletes or overwrites
anything the user had, and a refused case is one line naming the path and the problem, exit
status 2, before any work. The rules:

- **One path.** Every path is resolved as the OS will open it: ``~`` expanded, then symlinks
  followed *before* ``..`` is applied (``realpath``), so ``L/../x.csv`` with ``L`` a symlink is
  the file in the folder above ``L``'s target. The guard returns the resolved paths and the
  command writes to them (:func:`target`), never to its raw argument, so the file checked is the
  file written.
- An output is never one of the command's inputs, and never lies inside an input directory. An
  output directory never contains an input either. An input whose folder's marker says a commit
  was cut short (``complete: false``) is refused as half-written.
- The folder an output goes into must be writable: the nearest existing folder on the way is
  checked with ``os.access`` and by creating and removing a probe file in it (a read-only file
  system, a missing permission, or a file where a folder should be are refused here).
- An output **file** that exists is replaced only when it is a previous result of the same kind,
  known by a mark only probdet writes: the exact CSV header of ``detections.csv``,
  ``partners.csv`` or a corner CSV; the first line ``# written by probdet`` of a camera or
  unified-model file (:func:`marked_yaml`); the probdet mark inside a PNG, JPEG or GIF
  (:mod:`probdet.io.marks`); the "Regenerate with `probdet compare" line of a results page. A
  look-alike (a photo, a hand-made camera file), any other file, a directory, or anything that
  is not a regular file is refused. An empty file (0 bytes, as ``mktemp`` leaves one) holds
  nothing to lose and is replaced. (Inputs are refused first, whatever their kind.)
- An output **directory** is recognised by the marker file ``.probdet-output`` the command writes
  into it (:mod:`probdet.io.output_dirs`): a JSON object naming the command and listing the files
  it wrote. A directory with the same command's marker is a previous result: its listed files are
  replaced (and those the new result no longer has are removed); any other file in it is left
  alone. A non-empty directory without that marker is refused, unless ``--force`` is given; then
  only the command's own files are written beside what is there. A foreign file of a name the
  command writes (:attr:`Output.names`) is refused before any work, with or without ``--force``,
  and checked again before anything is moved. Nothing is ever removed that the marker does not
  list, and a listed entry that is a directory now is ignored (no ``rmtree`` of a user's folder).
- A **root** folder (``probdet run --results``) holds one workspace per experiment and may hold
  anything else; it must be a directory (or new) and writable. Each experiment's folder in it is a
  workspace (:func:`claim_workspace`): its marker names the config file that owns the experiment
  name, and another config file of the same name is refused, naming both files (``--force`` hands
  the name over). A folder without a marker is refused unless it is, by its files' formats, a
  workspace an earlier version wrote.
- **Atomic and interruptible.** Files are written through :func:`probdet.io.atomic.atomic_path`;
  a directory is built in a private ``mkdtemp`` folder beside it and committed by renames
  (:func:`staged_dir`) while Ctrl-C is held back. A commit into an existing directory marks it
  incomplete first and complete last, so a crash half-way is seen (and refused as an input, and
  re-committed whole by the next run). An interrupted or failed run exits 130 (or 2) and leaves
  the previous result, never a partial file or a staging folder.
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Literal

from probdet.errors import InputError
from probdet.io import interrupt
from probdet.io.atomic import atomic_write_text
from probdet.io.marks import MARK, is_marked_image
from probdet.io.output_dirs import (
    MARKER,
    MARKER_FORMAT,
    check_complete,
    commit_dir,
    find_clash,
    inside,
    nonempty,
    owned_files,
    read_marker,
    resolve_path,
    staged_dir,
)

__all__ = [
    "MARKER",
    "Output",
    "Signature",
    "csv_header",
    "text_prefix",
    "contains_line",
    "marked_yaml",
    "IMAGE",
    "guard_outputs",
    "target",
    "check_file",
    "check_dir",
    "check_root",
    "check_parent",
    "staged_dir",
    "commit_dir",
    "read_marker",
    "input_paths",
    "claim_workspace",
    "mark_workspace",
]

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


def marked_yaml(fmt: str) -> Signature:
    """A YAML file of format ``fmt`` (a ``format: FMT`` line) whose first line is probdet's mark.

    See :func:`probdet.io.marks.yaml_mark`: a hand-made file of the same format is never replaced.
    """
    has_format = contains_line(f"format: {fmt}")
    mark = b"# " + MARK

    def sig(head: bytes) -> bool:
        return head.lstrip().startswith(mark) and has_format(head)

    return sig


IMAGE: Signature = is_marked_image
"""A PNG, JPEG or GIF carrying probdet's mark (:func:`probdet.io.marks.mark_image`); no other picture."""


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
    names : tuple of str
        Directories: glob patterns of every file the command may write into it (``"frames/*"``),
        so a foreign file of such a name is refused before any work (see :func:`check_dir`).
    """

    dest: str
    kind: Literal["file", "dir", "root"]
    what: str
    signature: Signature | None = None
    names: tuple[str, ...] = ()


_abs = resolve_path
_inside = inside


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
    p = _abs(path)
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
            raise InputError(f"the output directory contains the input {inp}: refusing to write into it", source=path)


def check_file(
    path: str | Path, *, inputs: Sequence[Path] = (), what: str = "result", signature: Signature | None = None
) -> Path:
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
            raise InputError(f"exists and is not a regular file: refusing to replace it with the {what}", source=path)
        try:
            with open(out, "rb") as fh:
                head = fh.read(_HEAD_BYTES)
        except OSError as exc:
            raise InputError(f"cannot read the existing file: {exc.strerror or exc}", source=path) from None
        if head and (signature is None or not signature(head)):  # an empty file holds nothing to lose
            raise InputError(
                f"exists and is not a {what} written by probdet: refusing to replace it "
                "(remove it or choose another name)",
                source=path,
            )
    check_parent(out, shown=path)
    return out


def check_dir(
    path: str | Path, *, owner: str, inputs: Sequence[Path] = (), force: bool = False, names: Sequence[str] = ()
) -> Path:
    """Check an output directory before any work; return its resolved path. See the module docstring.

    Parameters
    ----------
    owner : str
        The command as the marker names it (``"simulate"``, ``"detect --overlay"``).
    force : bool
        Accept a non-empty directory without ``owner``'s marker (only the command's files are
        written into it).
    names : sequence of str
        Glob patterns of the files the command writes there: a file of such a name that the
        marker does not list (a foreign file) is refused now, not when the result is committed.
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
            raise InputError(
                f"was written by probdet {marker['command']}, not probdet {owner}: refusing to "
                "write into it (--force writes only this command's files beside what is there)",
                source=path,
            )
        elif not force and nonempty(out):
            raise InputError(
                f"is not empty and was not written by probdet {owner}: refusing to write into it "
                "(choose a new directory, or --force to add this command's files beside what "
                "is there)",
                source=path,
            )
        clash = find_clash(out, owned_files(out, marker, owner), names)
        if clash is not None:
            raise InputError(
                f"holds {clash}, which probdet {owner} did not write but would write: refusing to "
                "replace it (move it away or choose another directory)",
                source=path,
            )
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


def claim_workspace(
    folder: str | Path,
    *,
    owner: str,
    source: str | Path,
    digest: str | None = None,
    inputs: Sequence[Path] = (),
    force: bool = False,
    legacy: Callable[[Path], bool] | None = None,
) -> Path:
    """Check that ``folder`` may be the workspace of ``source`` (an experiment config); return it resolved.

    Accepted: a new or empty folder, or one whose marker names ``owner`` and either ``source`` or
    the same ``digest`` (the same config, copied or moved). A marker naming another source of
    another digest is refused, naming both files, unless ``force``. A folder without a
    marker is accepted only when ``legacy(folder)`` says it is a workspace written by an earlier
    version (which wrote no marker); any other non-empty folder is refused, ``force`` or not (a
    workspace's files are rewritten as it runs).
    """
    out = _abs(folder)
    src = _abs(source)
    _check_not_input(folder, out, inputs, is_dir=True)
    if os.path.lexists(out):
        if not out.is_dir():
            raise InputError("exists and is not a directory", source=folder)
        marker = read_marker(out)
        if marker is not None and marker["command"] != owner:
            raise InputError(
                f"was written by probdet {marker['command']}, not probdet {owner}: refusing to write into it",
                source=folder,
            )
        if marker is not None:
            prev = marker.get("source")
            same = Path(str(prev)) == src or (digest is not None and marker.get("digest") == digest)
            if isinstance(prev, str) and not same and not force:
                raise InputError(
                    f"holds the results of {prev}, and {source} has the same experiment name: "
                    "rename one, choose another --results, or --force to hand the name to "
                    f"{source}",
                    source=folder,
                )
        elif nonempty(out) and not (legacy is not None and legacy(out)):
            raise InputError(
                f"is not empty and was not written by probdet {owner}: refusing to write into it "
                "(move it away or choose another --results)",
                source=folder,
            )
    check_parent(out / MARKER, shown=folder)
    return out


def mark_workspace(folder: str | Path, *, owner: str, source: str | Path, digest: str | None = None) -> None:
    """Create ``folder`` if needed and write its marker naming ``owner``, the ``source`` file and its digest."""
    out = Path(folder)
    out.mkdir(parents=True, exist_ok=True)
    doc = {
        "format": MARKER_FORMAT,
        "command": owner,
        "complete": True,
        "source": str(_abs(source)),
        "digest": digest,
        "files": [],
    }
    atomic_write_text(out / MARKER, json.dumps(doc, indent=1) + "\n")


def guard_outputs(
    args: argparse.Namespace, *, command: str, inputs: Sequence[str], outputs: Sequence[Output]
) -> dict[str, Path]:
    """Check every output of a command before it runs; the resolved paths, by destination.

    The result is cached on ``args`` (``args._guarded``), so the command line's check and the
    command's own call agree and run once. ``args.force`` (when the command has ``--force``) is
    passed to directory checks. Two outputs of one command may not be the same path, nor one lie inside
    the other (a directory output holding a file output). An input
    left half-written by an interrupted commit is refused. A command writes to the path returned
    here (:func:`target`), never to its raw argument.
    """
    cached = getattr(args, "_guarded", None)
    if cached is not None:
        return cached
    ins = input_paths(args, inputs)
    for dest in inputs:
        value = getattr(args, dest, None)
        for v in value if isinstance(value, list | tuple) else [value]:
            if v is not None and str(v) != "":
                check_complete(_abs(v), shown=v)
    force = bool(getattr(args, "force", False))
    done: dict[str, Path] = {}
    kinds: dict[str, str] = {}
    for o in outputs:
        value = getattr(args, o.dest, None)
        if value is None or str(value) == "":
            continue
        if o.kind == "file":
            p = check_file(value, inputs=ins, what=o.what, signature=o.signature)
        elif o.kind == "root":
            p = check_root(value, inputs=ins)
        else:
            p = check_dir(value, owner=command, inputs=ins, force=force, names=o.names)
        for other, q in done.items():
            if p == q:
                raise InputError(
                    f"is given for both --{o.dest.replace('_', '-')} and --{other.replace('_', '-')}", source=value
                )
            nested = p.is_relative_to(q) or q.is_relative_to(p)
            if nested and "root" not in (o.kind, kinds[other]):  # one output inside another's directory (a root,
                # such as --results, holds only its named folders: a page beside them is the user's choice)
                inner, outer = (o.dest, other) if p.is_relative_to(q) else (other, o.dest)
                raise InputError(
                    f"the output of --{inner.replace('_', '-')} lies inside that of --{outer.replace('_', '-')}: "
                    "give them apart",
                    source=getattr(args, inner),
                )
        done[o.dest] = p
        kinds[o.dest] = o.kind
    args._guarded = done
    return done


def target(args: argparse.Namespace, dest: str) -> Path | None:
    """The resolved path of the output ``dest`` that :func:`guard_outputs` checked (None when not given).

    Commands write here, not to the raw argument: ``L/../x.csv`` through a symlink ``L`` is the
    file the OS would open, and that is the file the guard checked.
    """
    guarded = getattr(args, "_guarded", None)
    if guarded is None:
        mod = args._module
        guarded = guard_outputs(args, command=mod.NAME, inputs=mod.INPUTS, outputs=mod.OUTPUTS)
    return guarded.get(dest)
