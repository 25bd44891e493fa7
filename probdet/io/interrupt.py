"""Ctrl-C that is never lost: a SIGINT handler that records the interrupt as well as raising it.

Python turns SIGINT into a ``KeyboardInterrupt`` at the next bytecode, wherever that is. Raised
inside a ctypes or compiler callback (numba compiling kernels through llvmlite), the exception is
printed as "Exception ignored on calling ctypes callback" and dropped, and the run would go on
to write its results and exit 0. :func:`handling` installs a handler that also sets a flag;
:func:`check` raises ``KeyboardInterrupt`` when the flag is set, and every output commit
(:mod:`probdet.io.atomic`, :mod:`probdet.io.outputs`) calls it first, so a swallowed interrupt
still stops the run before it writes anything. Inside :func:`deferred` (the few system calls
that move a finished result into place) the handler only records, and the interrupt is raised
when the block ends: a commit is never cut in half.

The state is one module-level object on purpose: a signal handler is process-wide (there is one
SIGINT disposition per process, delivered to the main thread), so the flag it sets must be too.
It is set only while :func:`handling` is active, which the command line does around one command;
read it through :func:`active` and :func:`interrupted`, never directly. Library callers that
never install the handler see plain Python behaviour.
"""

from __future__ import annotations

import signal
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from types import FrameType

__all__ = ["handling", "check", "deferred", "interrupted", "active"]


class _State:
    """The recorded interrupt and the depth of deferral (one per process)."""

    __slots__ = ("pending", "defer", "active")

    def __init__(self) -> None:
        self.pending = False
        self.defer = 0
        self.active = False


_STATE = _State()  # process-wide by nature: see the module docstring


def _handler(signum: int, frame: FrameType | None) -> None:
    _STATE.pending = True
    if _STATE.defer == 0:
        raise KeyboardInterrupt


@contextmanager
def handling() -> Iterator[None]:
    """Install the recording SIGINT handler for the duration of the block (main thread only).

    Elsewhere (a worker thread, where signals cannot be handled) the block runs unchanged.
    """
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.getsignal(signal.SIGINT)
    _STATE.pending, _STATE.defer, _STATE.active = False, 0, True
    signal.signal(signal.SIGINT, _handler)
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        _STATE.pending, _STATE.defer, _STATE.active = False, 0, False


def active() -> bool:
    """Whether the recording handler of :func:`handling` is installed now."""
    return _STATE.active


def interrupted() -> bool:
    """Whether a SIGINT arrived since :func:`handling` began (even one that was swallowed)."""
    return _STATE.pending


def check() -> None:
    """Raise ``KeyboardInterrupt`` if a SIGINT was recorded; call before committing any output.

    Inside :func:`deferred` it does nothing: the block raises the interrupt when it ends.
    """
    if _STATE.pending and _STATE.defer == 0:
        raise KeyboardInterrupt


@contextmanager
def deferred() -> Iterator[None]:
    """Hold back an interrupt until the block ends (for a commit of a few renames).

    A SIGINT inside the block is recorded; when the block ends normally, :func:`check` raises it.
    """
    _STATE.defer += 1
    try:
        yield
    finally:
        _STATE.defer -= 1
    if _STATE.defer == 0:
        check()
