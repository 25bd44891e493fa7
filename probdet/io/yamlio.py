"""Safe YAML loading with one-line errors that name the file."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import yaml

from probdet.errors import InputError

__all__ = ["load_yaml", "dump_yaml"]


def load_yaml(path: str | Path, *, mapping: bool = True) -> Any:
    """Load a YAML file; :class:`InputError` names the file on any failure.

    Parameters
    ----------
    path : str or Path
        The file.
    mapping : bool
        Require the document to be a mapping (the case for every probdet file).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InputError("file not found", source=path) from None
    except IsADirectoryError:
        raise InputError("is a directory, expected a YAML file", source=path) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read: {exc}", source=path) from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f"line {mark.line + 1}" if mark is not None else None
        problem = getattr(exc, "problem", None)
        raise InputError(f"not valid YAML: {problem}" if problem else "not valid YAML", source=path,
                         where=where) from None
    if mapping and not isinstance(data, dict):
        kind = "empty" if data is None else f"a {type(data).__name__}"
        raise InputError(f"expected a mapping of fields, the file is {kind}", source=path)
    return data


def dump_yaml(data: Any) -> str:
    """YAML text of plain data, keys in insertion order."""
    return yaml.safe_dump(data, sort_keys=False, default_flow_style=None)
