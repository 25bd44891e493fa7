"""Safe YAML loading with limits, and one-line errors that name the file.

Every YAML file probdet reads goes through :func:`load_yaml`. Besides PyYAML's safe loader it
refuses, before anything is built from the document:

- a file larger than ``max_bytes`` (default :data:`MAX_BYTES`);
- a document that expands to more than ``max_nodes`` nodes (default :data:`MAX_NODES`), counting
  every use of an alias as a copy of what it names. An "anchor bomb" (each line a list of aliases
  of the line before) has a few dozen nodes as text but billions once expanded; PyYAML shares the
  aliased objects, so loading it is cheap, but anything that walks the result (``str()`` of a
  name, a comparison, a hash) takes all the memory. Counting is done while the document is
  composed, so a bomb is refused after reading only the lines up to the one that crosses the limit;
- an alias of a node that contains it (a recursive document, which no probdet file needs);
- nesting deeper than ``max_depth`` (default :data:`MAX_DEPTH`).
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from probdet.errors import InputError

__all__ = ["load_yaml", "dump_yaml", "MAX_BYTES", "MAX_NODES", "MAX_DEPTH"]

MAX_BYTES = 4 * 1024 * 1024  # no probdet YAML file is near this; configs are a few kB
MAX_NODES = 100_000  # expanded nodes (scalars, lists, mappings), aliases counted as copies
MAX_DEPTH = 64  # nesting levels of lists and mappings


class _Refused(Exception):
    """Raised inside the loader; turned into an InputError that names the file."""

    def __init__(self, problem: str, line: int | None):
        super().__init__(problem)
        self.problem = problem
        self.line = line


class _LimitedLoader(yaml.SafeLoader):
    """SafeLoader that counts the expanded size of every node as it composes the document."""

    max_nodes = MAX_NODES
    max_depth = MAX_DEPTH

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._expanded: dict[int, int] = {}  # id(node) -> nodes it stands for, aliases expanded
        self._depth = 0

    def compose_node(self, parent: Any, index: Any) -> Any:  # noqa: D102 (PyYAML hook)
        if self.check_event(yaml.AliasEvent):
            event = self.peek_event()
            node = self.anchors.get(event.anchor)
            if node is not None and id(node) not in self._expanded:
                raise _Refused(
                    f"alias *{event.anchor} refers to a node that contains it (a recursive document)",
                    event.start_mark.line + 1,
                )
            return super().compose_node(parent, index)
        self._depth += 1
        if self._depth > self.max_depth:
            mark = self.peek_event().start_mark
            raise _Refused(f"nested more than {self.max_depth} levels deep", mark.line + 1)
        try:
            node = super().compose_node(parent, index)
        finally:
            self._depth -= 1
        if isinstance(node, yaml.SequenceNode):
            size = 1 + sum(self._expanded.get(id(c), 1) for c in node.value)
        elif isinstance(node, yaml.MappingNode):
            size = 1 + sum(self._expanded.get(id(k), 1) + self._expanded.get(id(v), 1) for k, v in node.value)
        else:
            size = 1
        if size > self.max_nodes:
            raise _Refused(
                f"the document expands to more than {self.max_nodes} values (aliases counted as "
                "copies): an alias bomb or a file that is not a probdet file",
                node.start_mark.line + 1,
            )
        self._expanded[id(node)] = size
        return node


def load_yaml(path: str | Path, *, mapping: bool = True, max_bytes: int = MAX_BYTES, max_nodes: int = MAX_NODES) -> Any:
    """Load a YAML file with limits (module docstring); :class:`InputError` names the file on any failure.

    Parameters
    ----------
    path : str or Path
        The file.
    mapping : bool
        Require the document to be a mapping (the case for every probdet file).
    max_bytes : int
        Refuse a file larger than this [bytes].
    max_nodes : int
        Refuse a document that expands to more nodes than this (aliases counted as copies).

    Examples
    --------
    >>> import os, tempfile
    >>> lines = ["a0: &a0 [x, x, x, x, x, x, x, x, x, x]"] + [
    ...     f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 10) + "]" for i in range(1, 9)]
    >>> with tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False) as fh:
    ...     _ = fh.write("\\n".join(lines + ["name: *a8"]))
    >>> try:
    ...     load_yaml(fh.name)
    ... except InputError as exc:
    ...     print(exc.where, "|", exc.problem[:40])
    line 5 | the document expands to more than 100000
    >>> os.unlink(fh.name)
    """
    path = Path(path)
    try:
        with open(path, "rb") as fh:
            raw = fh.read(max_bytes + 1)
    except FileNotFoundError:
        raise InputError("file not found", source=path) from None
    except IsADirectoryError:
        raise InputError("is a directory, expected a YAML file", source=path) from None
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror or exc}", source=path) from None
    if len(raw) > max_bytes:
        raise InputError(f"larger than {max_bytes} bytes: not a probdet YAML file", source=path)
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise InputError(f"not UTF-8 text (byte {exc.start}): not a YAML file", source=path) from None
    loader = None
    try:
        loader = _LimitedLoader(text)
        loader.max_nodes = max_nodes
        data = loader.get_single_data()
    except _Refused as exc:
        raise InputError(exc.problem, source=path, where=None if exc.line is None else f"line {exc.line}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else None
        problem = getattr(exc, "problem", None)
        raise InputError(
            f"not valid YAML: {problem}" if problem else "not valid YAML", source=path, where=where
        ) from None
    except RecursionError:
        raise InputError("nested too deeply to be a probdet file", source=path) from None
    except (ValueError, OverflowError, TypeError) as exc:  # a scalar YAML types but Python cannot build
        raise InputError(f"a value cannot be read: {str(exc)[:120]}", source=path) from None
    finally:
        if loader is not None:
            loader.dispose()
    if mapping and not isinstance(data, dict):
        kind = "empty" if data is None else f"a {type(data).__name__}"
        raise InputError(f"expected a mapping of fields, the file is {kind}", source=path)
    return data


def dump_yaml(data: Any) -> str:
    """YAML text of plain data, keys in insertion order."""
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=None)
