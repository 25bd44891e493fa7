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
from functools import cache
from typing import Literal, TypeVar

__all__ = ["numba_available", "jit", "twin"]

F = TypeVar("F", bound=Callable)


@cache
def numba_available() -> bool:
    """Whether Numba can be imported; asked once per process, at the first call (importing this
    module imports nothing). The one place in the package that looks for Numba.

    Examples
    --------
    >>> numba_available() in (True, False)
    True
    """
    try:
        import numba  # noqa: F401
    except ImportError:  # numba is optional: every kernel then runs its numpy form
        return False
    return True


def jit(
    fn: F | None = None, *, error_model: Literal["python", "numpy"] = "python", inline: bool = False
) -> F | Callable[[F], F]:
    """``fn`` compiled by Numba (nopython, cached on disk, no GIL) when Numba is installed, else ``fn``.

    Use as ``@jit``, ``@jit(error_model="numpy")`` (floating-point errors give inf/NaN as in
    numpy instead of raising, for kernels whose numpy reference lets them through) or
    ``@jit(inline=True)`` (a helper of a per-sample loop, inlined into its callers by Numba itself: a
    call with many array arguments is not always inlined later, and costs more than its body).
    """
    if fn is None:
        return lambda f: jit(f, error_model=error_model, inline=inline)
    if not numba_available():
        return fn
    import numba

    return numba.njit(cache=True, nogil=True, error_model=error_model, inline="always" if inline else "never")(fn)


def twin(compiled: F, numpy_form: F) -> F:
    """The form of a kernel this process runs: ``compiled`` with Numba, ``numpy_form`` without.

    Both take the same arguments and return the same values (to rounding).
    """
    return compiled if numba_available() else numpy_form
