"""The one place where a kernel's path is chosen: the numpy reference or its compiled twin.

Each kernel (:func:`predict_arrays`, :func:`update_arrays`; the IMM cycle in
:func:`probdet.filters.imm_step`) exists as a numpy reference (:mod:`probdet.filters._reference`)
and a compiled twin (:mod:`probdet.filters._compiled`, Numba). The path is a function argument,
never a module flag: ``backend="numpy"`` or ``"numba"`` asks for one, ``None`` (the default) takes
:func:`backend`, which tries ``import numba`` once, at the first call that needs to know, and
remembers the answer for the process. Importing the filters imports neither Numba nor the compiled
module.
"""

from __future__ import annotations

from functools import cache
from types import ModuleType
from typing import Literal

import numpy as np

from probdet._jit import numba_available
from probdet.errors import InputError

__all__ = ["Backend", "backend", "resolve", "kernels", "predict_arrays", "update_arrays"]

Backend = Literal["numpy", "numba"]


@cache
def backend() -> Backend:
    """The path the filters take when no ``backend`` is given: ``"numba"`` if Numba can be imported
    (``pip install probdet[fast]``), else ``"numpy"``. Decided once per process, on first use.

    Examples
    --------
    >>> backend() in ("numba", "numpy")
    True
    """
    return "numba" if numba_available() else "numpy"


def resolve(name: str | None) -> Backend:
    """``name`` checked (``"numpy"``, ``"numba"``), or :func:`backend` for None."""
    if name is None:
        return backend()
    if name == "numpy":
        return "numpy"
    if name == "numba":
        if backend() != "numba":
            raise InputError("backend='numba' needs Numba, which cannot be imported: pip install probdet[fast]")
        return "numba"
    raise InputError(f"backend must be 'numpy', 'numba' or None (the fastest available), got {name!r}")


@cache
def kernels(name: str | None) -> ModuleType:
    """The module holding ``predict_arrays`` and ``update_arrays`` of the path ``name`` resolves to."""
    if resolve(name) == "numba":
        from probdet.filters import _compiled

        return _compiled
    from probdet.filters import _reference

    return _reference


def predict_arrays(
    x: np.ndarray, P: np.ndarray, F: np.ndarray, Q: np.ndarray, Bu: np.ndarray | None, backend: str | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """``x' = F x + Bu``, ``P' = F P F^T + Q`` by :func:`probdet.filters._reference.predict_arrays` or
    its compiled twin."""
    return kernels(backend).predict_arrays(x, P, F, Q, Bu)


def update_arrays(
    x: np.ndarray,
    P: np.ndarray,
    z: np.ndarray,
    H: np.ndarray,
    R: np.ndarray,
    measured: np.ndarray | None,
    innovation: bool = False,
    backend: str | None = None,
) -> dict[str, np.ndarray]:
    """The Joseph-form update by :func:`probdet.filters._reference.update_arrays` or its compiled twin."""
    return kernels(backend).update_arrays(x, P, z, H, R, measured, innovation)
