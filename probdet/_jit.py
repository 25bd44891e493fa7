"""Numba, when it is installed: what decides, once per process, between a kernel's two forms.

Every per-point kernel of the detectors has a numpy form (the reference, in the module of its
stage) and a compiled twin (``_<module>_compiled.py`` beside it). Each stage picks one of the two
at import, in one line beside the numpy form::

    _jacobian = twin(_camera_compiled.jacobian, _jacobian_numpy)

so the choice is made once and nothing switches it afterwards; tests call both forms by name and
compare them. Without Numba (``pip install probdet`` without the ``fast`` extra) every kernel
takes its numpy form and the detectors give the same detections to rounding (tests hold them to
1e-9). Compiled code is cached on disk beside the sources, so a new process loads it instead of
compiling again.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TypeVar

try:
    import numba
except ImportError:  # numba is optional: every kernel then runs its numpy form
    numba = None

__all__ = ["NUMBA", "jit", "twin"]

F = TypeVar("F", bound=Callable)

NUMBA: bool = numba is not None  # a constant of the process: read it, never patch it


def jit(fn: F) -> F:
    """``fn`` compiled by Numba (nopython, cached on disk, no GIL) when Numba is installed, else ``fn``."""
    return numba.njit(cache=True, nogil=True)(fn) if NUMBA else fn


def twin(compiled: F, numpy_form: F) -> F:
    """The form of a kernel this process runs: ``compiled`` with Numba, ``numpy_form`` without.

    Both take the same arguments and return the same values (to rounding).
    """
    return compiled if NUMBA else numpy_form
