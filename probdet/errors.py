"""Errors of probdet and the one shape-checking helper used at public boundaries.

Every error a user can cause with bad input is an :class:`InputError` (a ``ValueError``):
its message is one line that names the file (when there is one), the field or row, and
the problem. The command line prints that line and exits with status 2.
"""

from __future__ import annotations

import functools
import re
from pathlib import Path

import numpy as np

__all__ = ["ProbdetError", "InputError", "check_shape", "check_finite", "check_format"]


class ProbdetError(ValueError):
    """Base class of every error probdet raises on purpose."""


class InputError(ProbdetError):
    """Bad input: one line naming the source, the place within it, and the problem.

    Parameters
    ----------
    problem : str
        What is wrong and, where it helps, how to fix it.
    source : str or Path, optional
        The file or directory that holds the bad input.
    where : str, optional
        Field, key path, column or row within the source (``"field 'c'"``, ``"row 12"``).

    Examples
    --------
    >>> str(InputError("must be > b", source="cam.yaml", where="field 'c'"))
    "cam.yaml: field 'c': must be > b"
    """

    def __init__(self, problem: str, *, source: str | Path | None = None, where: str | None = None):
        self.problem = problem
        self.source = None if source is None else str(source)
        self.where = where
        super().__init__(self._line())

    def _line(self) -> str:
        parts = [p for p in (self.source, self.where) if p]
        parts.append(self.problem)
        return ": ".join(parts).replace("\n", " ")

    def with_source(self, source: str | Path) -> InputError:
        """The same error, attributed to ``source`` (kept when one is already set)."""
        if self.source is not None:
            return self
        return InputError(self.problem, source=source, where=self.where)


_DIM = re.compile(r"^\s*(\d+|[A-Za-z_]\w*|\.\.\.)\s*$")


@functools.lru_cache(maxsize=256)
def _parse_shape(shape: str) -> tuple[int | str, ...]:
    """``"(N, 2)"`` -> ``("N", 2)``; raises ValueError on a malformed spec (a programming error)."""
    dims = [d.strip() for d in shape.strip().strip("()").split(",") if d.strip()]
    for d in dims:
        if not _DIM.match(d):
            raise ValueError(f"bad shape spec {shape!r}")
    return tuple(int(d) if d.isdigit() else d for d in dims)


def check_shape(array: np.ndarray, shape: str, *, name: str) -> dict[str, int]:
    """Check that ``array`` has the shape described by ``shape``, e.g. ``"(N, 2)"``.

    Letters bind a dimension to a size (the same letter must match the same size), digits
    must match exactly. Returns the bound sizes.

    Raises
    ------
    InputError
        ``"points_mirror_m must have shape (N, 3), got (4, 2)"``.

    Examples
    --------
    >>> check_shape(np.zeros((4, 2)), "(N, 2)", name="pixels_uv")
    {'N': 4}
    """
    dims = _parse_shape(shape)
    got = tuple(np.shape(array))
    bound: dict[str, int] = {}
    ok = len(dims) == len(got)
    if ok:
        for d, g in zip(dims, got, strict=True):
            if isinstance(d, int):
                ok = ok and d == g
            elif bound.setdefault(d, g) != g:
                ok = False
    if not ok:
        raise InputError(f"{name} must have shape {shape}, got {got}")
    return bound


def check_finite(array: np.ndarray, *, name: str) -> None:
    """Raise :class:`InputError` naming ``name`` when ``array`` holds NaN or infinity."""
    a = np.asarray(array, dtype=float)
    if not np.all(np.isfinite(a)):
        bad = np.argwhere(~np.isfinite(a))[0]
        raise InputError(f"{name} holds a non-finite value at index {tuple(int(i) for i in bad)}")


def check_format(fmt: object, expected: str) -> None:
    """Accept ``expected`` (``name/MAJOR``) and its minor versions; refuse another name or major.

    Examples
    --------
    >>> check_format("probdet-camera/1", "probdet-camera/1")
    >>> try:
    ...     check_format("probdet-camera/2", "probdet-camera/1")
    ... except InputError as exc:
    ...     print(exc.problem)
    unsupported version 'probdet-camera/2'; this probdet reads probdet-camera/1
    """
    name, _, major = expected.partition("/")
    if not isinstance(fmt, str) or "/" not in fmt:
        raise InputError(f"format must look like '{expected}', got {fmt!r}", where="field 'format'")
    got_name, _, got_ver = fmt.partition("/")
    if got_name != name:
        raise InputError(f"expected a '{name}' file, got format {fmt!r}", where="field 'format'")
    if got_ver.split(".")[0] != major:
        raise InputError(f"unsupported version {fmt!r}; this probdet reads {expected}", where="field 'format'")
