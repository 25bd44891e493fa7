"""Report rates estimated from the log itself, for the evidence grid (docs/partner.md, issue 21).

The grid's silence, attention and face hit depend on how often a present person is reported: the face
function's frames per second times the share of faces it finds, the sound function's scans per second times
the share of voices it localises. Neither is known for a new robot, so both are estimated while the log runs:
the densest person's reports over the last seconds (the decaying sums the grid keeps for the partner's
position and for who spoke) give a rate the sensors reach at least; the estimate follows it up at once and
relaxes down toward it over ``rate_tau_s`` while somebody is reported, and holds when nobody is.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["near_sum", "observed_rate", "relax_rate"]


def near_sum(x: np.ndarray) -> np.ndarray:
    """(..., B, S) sum over each cell and its 8 neighbours (sectors wrap, bands do not).

    Examples
    --------
    >>> x = np.zeros((4, 24)); x[1, 0] = 1.0
    >>> float(near_sum(x)[0, 23]), float(near_sum(x)[2, 1]), float(near_sum(x)[3, 0])
    (1.0, 1.0, 0.0)
    """
    m = x + np.roll(x, 1, axis=-1) + np.roll(x, -1, axis=-1)
    out = m.copy()
    out[..., 1:, :] += m[..., :-1, :]
    out[..., :-1, :] += m[..., 1:, :]
    return out


def observed_rate(mass_sum: np.ndarray, tau_s: float, sectors_only: bool = False) -> float:
    """Reports per second of the densest person: the largest neighbourhood sum of ``mass_sum`` over ``tau_s``.

    ``mass_sum`` (B, S) (or (S,) with ``sectors_only``) is a sum of report masses decaying with ``tau_s`` [s]:
    for a person reported at rate lambda it tends to lambda tau_s.
    """
    if sectors_only:
        m = mass_sum + np.roll(mass_sum, 1) + np.roll(mass_sum, -1)
        return float(m.max()) / tau_s
    return float(near_sum(mass_sum).max()) / tau_s


def relax_rate(old_hz: float, seen_hz: float, dt_s: float, tau_s: float, min_hz: float) -> float:
    """The new estimate: ``seen_hz`` when higher, else ``old_hz`` relaxed toward it over ``tau_s`` while
    anybody is reported (``seen_hz`` > ``min_hz``); at least ``min_hz``.

    Examples
    --------
    >>> relax_rate(4.0, 6.0, 1.0, 10.0, 0.3)
    6.0
    >>> round(relax_rate(4.0, 1.0, 10.0, 10.0, 0.3), 6) == round(1.0 + 3.0 * math.exp(-1.0), 6)
    True
    >>> relax_rate(4.0, 0.0, 10.0, 10.0, 0.3)    # nobody reported: hold
    4.0
    """
    if seen_hz >= old_hz:
        return max(seen_hz, min_hz)
    if seen_hz <= min_hz:
        return max(old_hz, min_hz)
    return max(seen_hz + (old_hz - seen_hz) * math.exp(-dt_s / tau_s), min_hz)
