"""Partner scores binned by the factors of randomised interaction logs (``scenario.yaml``, issue 21).

A randomised log's draw (:class:`~probdet.sim.interaction_random.RandomDraw`) names its caller's distance and
call modality and its sensors' rates; :data:`PARTNER_FACTOR_BINS` cuts each into a few bins and
:func:`bin_partner_counts` pools the step counts of every method per bin (E = sum of T over sum of T, as the
experiment reports pool). Kept apart from the detection experiments' factor binning.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass

__all__ = ["FactorBin", "PARTNER_FACTOR_BINS", "factor_bin", "bin_partner_counts", "binned_table"]


@dataclass(frozen=True, slots=True)
class FactorBin:
    """A factor of the draw and its bin edges (numeric: ``edges``, lower inclusive) or its values (categorical)."""

    factor: str
    edges: tuple[float, ...] = ()
    unit: str = ""


PARTNER_FACTOR_BINS: tuple[FactorBin, ...] = (
    FactorBin("caller_distance_m", (0.4, 0.5, 0.8, 1.2, 1.6, 2.0), "m"),
    FactorBin("caller_modality"),
    FactorBin("face_hz", (2.0, 5.0, 10.0, 15.0), "frames/s"),
    FactorBin("face_found", (0.40, 0.60, 0.80, 0.95)),
    FactorBin("speech_found", (0.50, 0.70, 0.95)),
    FactorBin("sound_sigma_deg", (2.0, 5.0, 10.0), "deg"),
    FactorBin("false_alarm_scale", (0.3, 1.0, 3.0), "x"),
    FactorBin("second_caller"),
    FactorBin("watcher"),
)


def factor_bin(spec: FactorBin, value: object) -> str:
    """The bin label of ``value`` for ``spec``: ``"[a, b)"`` (the last bin closed) or the value itself."""
    if not spec.edges:
        return str(value).lower() if isinstance(value, bool) else str(value)
    v = float(value)  # type: ignore[arg-type]
    if math.isnan(v):
        return "none"
    e = spec.edges
    for a, b in zip(e[:-1], e[1:], strict=True):
        if a <= v < b or (b == e[-1] and v == b):
            return f"[{a:g}, {b:g}{']' if b == e[-1] else ')'}"
    return "outside"


def bin_partner_counts(
    runs: Iterable[tuple[Mapping[str, object], str, Mapping[str, int]]],
    bins: tuple[FactorBin, ...] = PARTNER_FACTOR_BINS,
) -> dict[tuple[str, str, str], dict[str, int]]:
    """Pool step counts per (factor, bin, method).

    Parameters
    ----------
    runs : iterable of (factors, method, counts)
        One per run and method: the draw's factors (``scenario.yaml``), the method name, and the counts
        ``T_lab``, ``T_rob``, ``T_out``, ``T_exist`` (and ``runs`` is counted here).
    """
    out: dict[tuple[str, str, str], dict[str, int]] = {}
    for factors, method, counts in runs:
        for spec in bins:
            key = (spec.factor, factor_bin(spec, factors[spec.factor]), method)
            acc = out.setdefault(key, {"runs": 0, "T_lab": 0, "T_rob": 0, "T_out": 0, "T_exist": 0})
            acc["runs"] += 1
            for k in ("T_lab", "T_rob", "T_out", "T_exist"):
                acc[k] += int(counts[k])
    return out


def _ratio(a: int, b: int) -> float:
    return a / b if b else math.nan


def binned_table(binned: Mapping[tuple[str, str, str], Mapping[str, int]], methods: tuple[str, str]) -> str:
    """Markdown: per factor bin, runs and the pooled E1, E2 of both ``methods``, and E1's lead of the second."""
    a, b = methods
    rows = [f"| factor | bin | runs | T_lab | E1 {a} | E2 {a} | E1 {b} | E2 {b} | E1 lead |", "|---" * 9 + "|"]
    keys = sorted(
        {(f, v) for f, v, _ in binned},
        key=lambda fv: (
            [s.factor for s in PARTNER_FACTOR_BINS].index(fv[0])
            if fv[0] in [s.factor for s in PARTNER_FACTOR_BINS]
            else 99,
            fv[1],
        ),
    )
    for f, v in keys:
        ca, cb = binned.get((f, v, a)), binned.get((f, v, b))
        if ca is None or cb is None:
            continue
        e1a, e2a = _ratio(ca["T_rob"], ca["T_lab"]), _ratio(ca["T_exist"], ca["T_out"])
        e1b, e2b = _ratio(cb["T_rob"], cb["T_lab"]), _ratio(cb["T_exist"], cb["T_out"])
        rows.append(
            f"| {f} | {v} | {ca['runs']} | {ca['T_lab']} | {e1a:.3f} | {e2a:.3f} | {e1b:.3f} | {e2b:.3f} "
            f"| {e1b - e1a:+.3f} |"
        )
    return "\n".join(rows)
