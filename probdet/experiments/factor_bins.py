"""Detection results binned by the factors of randomised scenes (``scenario.yaml``'s ``bins``).

Each cell on a ``random`` sequence records that sequence's factor values (``factors`` in
result.json). For every factor of :data:`FACTORS` the cells are put into fixed bins and the counts
summed per bin and method column, so R, P and F (eq. 15) per bin are pooled ratios, as in the
pooled table. A factor a sequence does not have (no movers: no mover speed) goes to the bin
``none``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from probdet.experiments.aggregate import Comparison, pooled_ratios

__all__ = ["FACTORS", "FactorBin", "factor_bins", "factor_markdown"]

# factor key of scenario.yaml's bins -> (what it is, bin edges; a value v falls in [e_k, e_k+1))
FACTORS: dict[str, tuple[str, tuple[float, ...]]] = {
    "focal_px": ("focal length at 320x240 [px]", (200.0, 240.0, 280.0, 341.0)),
    "colour_distance": ("smallest floor-to-object grey distance [grey levels]", (0.0, 10.0, 20.0, 35.0, 256.0)),
    "turn_rate_rad_s": ("the robot's turn rate [rad/s]", (0.0, 0.01, 0.4, 0.7, 1.21)),
    "odometry_error_pct": ("largest wheel radius, base or slip error [%]", (0.0, 1.0, 2.0, 3.01, 30.0)),
    "occlusions": ("static objects partly hidden by a nearer one", (0.0, 1.0, 3.0, 6.0, 26.0)),
    "mover_speed_m_s": ("fastest mover's speed [m/s]", (0.0, 0.01, 1.0, 1.6, 2.5, 4.6)),
    "mover_range_m": ("closest approach of a mover to the robot [m]", (0.0, 1.0, 1.5, 2.5, 100.0)),
    "glossy_floor": ("a glossy floor reflecting the lamps (1) or not (0)", (0.0, 1.0, 2.0)),
    "cast_shadows": ("strength of the shadows the light casts [1]", (0.0, 0.01, 0.7, 1.01)),
    "exposure_ms": ("shutter time blurring motion [ms]", (0.0, 0.01, 10.0, 41.0)),
    "wide_mirror": ("a wide mirror whose rim lies beyond the horizon (1) or not (0)", (0.0, 1.0, 2.0)),
}


@dataclass(frozen=True, slots=True)
class FactorBin:
    """One bin of one factor: its label, how many sequences fall in it, counts per column."""

    factor: str
    label: str
    n_sequences: int
    counts: dict[str, dict[str, int]]  # column -> N_A, N_O, N_C

    def metrics(self, column: str) -> dict[str, float]:
        """R, P, F of ``column`` in this bin (NaN where undefined)."""
        return pooled_ratios("detection", self.counts.get(column, {}))


def _label(edges: tuple[float, ...], k: int) -> str:
    lo, hi = edges[k], edges[k + 1]
    return f"{lo:g}" if hi - lo <= 0.011 or (_is_count(edges) and hi - lo == 1) else f"{lo:g}-{hi:g}"


def _is_count(edges: tuple[float, ...]) -> bool:
    """True when the edges are whole numbers (a count: the bin [0, 1) is just 0)."""
    return all(float(e).is_integer() for e in edges)


def factor_bins(cmp: Comparison) -> dict[str, list[FactorBin]]:
    """Per factor, its bins over every ok detection cell that recorded factors; empty when none did."""
    seqs: dict[str, dict[str, float | None]] = {}
    cells: list[tuple[str, str, dict[str, int]]] = []  # (sequence key, column, counts)
    for g in cmp.groups.values():
        for o in g.outcomes:
            f = (o.result or {}).get("factors") if o.status == "ok" else None
            if f is None:
                continue
            key = o.cell.data.key
            seqs[key] = f
            cells.append((key, g.column, o.result["counts"]))
    if not cells:
        return {}
    out: dict[str, list[FactorBin]] = {}
    for name, (_, edges) in FACTORS.items():
        labels = [_label(edges, k) for k in range(len(edges) - 1)] + ["none"]

        def which(v: float | None, edges: tuple[float, ...] = edges, labels: list[str] = labels) -> str:
            if v is None or not math.isfinite(float(v)):
                return "none"
            for k in range(len(edges) - 1):
                if edges[k] <= float(v) < edges[k + 1]:
                    return labels[k]
            return labels[-2] if float(v) >= edges[-1] else labels[0]

        n = {lab: 0 for lab in labels}
        counts: dict[str, dict[str, dict[str, int]]] = {lab: {} for lab in labels}
        for f in seqs.values():
            n[which(f.get(name))] += 1
        for key, col, c in cells:
            acc = counts[which(seqs[key].get(name))].setdefault(col, {"N_A": 0, "N_O": 0, "N_C": 0})
            for k in acc:
                acc[k] += int(c.get(k, 0))
        out[name] = [FactorBin(name, lab, n[lab], counts[lab]) for lab in labels if n[lab] > 0]
    return out


def _f(v: float) -> str:
    return "-" if not math.isfinite(v) else f"{v:.2f}"


def _cell(b: FactorBin, column: str) -> str:
    """F, or where nothing moved in view the number of detections (all false alarms)."""
    F = b.metrics(column)["F"]
    n_o = b.counts.get(column, {}).get("N_O", 0)
    return _f(F) if math.isfinite(F) or not n_o else f"- ({n_o} false)"


def factor_markdown(cmp: Comparison) -> str:
    """Markdown tables of F per factor bin and method column ('' without factor-recording cells)."""
    bins = factor_bins(cmp)
    if not bins:
        return ""
    total = sum(b.n_sequences for b in next(iter(bins.values())))
    lines = [
        "",
        "F (eq. 15, pooled counts) against each factor of the randomised scenes (`scenario.yaml`); "
        "`share` is the bin's share of the sequences (all equally long, so of the frames too); where nothing "
        "moved in view, `- (n false)` counts the detections, all false alarms:",
    ]
    for name, rows in bins.items():
        lines += [
            "",
            f"*{name}*: {FACTORS[name][0]}",
            "",
            "| bin | sequences | share | " + " | ".join(cmp.columns) + " |",
            "|---|---:|---:|" + "---:|" * len(cmp.columns),
        ]
        for b in rows:
            cells = [_cell(b, c) for c in cmp.columns]
            lines.append(
                f"| {b.label} | {b.n_sequences} | {100 * b.n_sequences / total:.0f} % | " + " | ".join(cells) + " |"
            )
    return "\n".join(lines) + "\n"
