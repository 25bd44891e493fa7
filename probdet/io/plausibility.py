"""Refusal of recorded odometry that a ground robot cannot produce (speed, turn rate, acceleration).

The readers of recorded odometry (``odometry.csv`` of a sequence, the odometry CSV of a video, the
odometry topic of a bag) call :func:`check_odometry` with the limits of the shipped ``default``
odometry model (``limits:`` in ``models/odometry/default.yaml``). The rule itself is
:func:`probdet.odometry.implausible_motion`; this module only names the file and the row.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from probdet.errors import InputError
from probdet.io.models import load_odometry_limits
from probdet.odometry import OdometryLimits, implausible_motion

__all__ = ["check_odometry"]


def check_odometry(
    t_s: np.ndarray,
    pose: np.ndarray,
    *,
    source: str | Path,
    where: Callable[[int], str],
    limits: OdometryLimits | None = None,
) -> None:
    """Raise :class:`InputError` naming ``source`` and the sample when the odometry is implausible.

    Time that repeats or goes backwards is refused first, then motion beyond ``limits``.

    Parameters
    ----------
    t_s : ndarray, shape (N,)
        Sample times [s].
    pose : ndarray, shape (N, 3)
        (x [m], y [m], theta [rad]), finite.
    source : str or Path
        The file the samples come from.
    where : callable
        Sample index (0-based) -> place in the file, e.g. ``lambda i: f"row {i + 2}"``.
    limits : OdometryLimits, optional
        Default: the limits of the shipped ``default`` odometry model.
    """
    t = np.asarray(t_s, dtype=float)
    dt = np.diff(t)
    if np.any(dt <= 0):
        i = int(np.flatnonzero(dt <= 0)[0]) + 1
        what = "repeats" if dt[i - 1] == 0 else "goes backwards"
        raise InputError(f"time {what} ({t[i - 1]:g} then {t[i]:g})", source=source, where=f"{where(i)}, column 't'")
    if limits is None:
        limits = load_odometry_limits("default")
    found = implausible_motion(t, pose, limits)
    if found is not None:
        raise InputError(found.problem, source=source, where=where(found.index))
