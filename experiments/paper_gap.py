"""How much F each candidate cause of the gap to the paper's Tables 2 and 3 costs (issue 20, item 4).

Runs one detection method on the given sequence directories once per detector variant (the
comparison interval dt) and scores each detections file under each scoring variant (evaluation
range, bearing match window); prints the pooled R, P, F of every variant and its change against
the baseline (the scoring and parameters of docs/results.md).

    python experiments/paper_gap.py SEQ_DIR ... --method paper --work /tmp/gap
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

from probdet.metrics.detection_files import evaluate_files

# (label, detector parameter overrides, scoring overrides); the first is the baseline
VARIANTS = [
    ("baseline", {}, {}),
    ("range 3 m", {}, {"max_range_m": 3.0}),
    ("range 2 m", {}, {"max_range_m": 2.0}),
    ("match 20 deg", {}, {"match_deg": 20.0}),
    ("match 30 deg", {}, {"match_deg": 30.0}),
    ("dt 0.1 s", {"dt_s": 0.1}, {}),
    ("dt 0.2 s", {"dt_s": 0.2}, {}),
    ("dt 0.5 s", {"dt_s": 0.5}, {}),
    ("rim 15 px", {"floor": {"rim_margin_px": 15}}, {}),  # boundaries within 2.8 m (default camera)
    ("rim 15 px + range 2.8 m", {"floor": {"rim_margin_px": 15}}, {"max_range_m": 2.8}),
    ("rim 25 px + range 2.2 m", {"floor": {"rim_margin_px": 25}}, {"max_range_m": 2.2}),
    ("body 8 px", {"floor": {"edge_margin_px": 8}}, {}),
]


def _yaml(params: dict, indent: str = "") -> str:
    out = ""
    for k, v in params.items():
        out += f"{indent}{k}:\n" + _yaml(v, indent + "  ") if isinstance(v, dict) else f"{indent}{k}: {v}\n"
    return out


def _f(na: int, no: int, nc: int) -> tuple[float, float, float]:
    r, p = nc / max(na, 1), nc / max(no, 1)
    return r, p, (2 * r * p / (r + p) if r + p > 0 else 0.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("sequences", nargs="+", type=Path)
    ap.add_argument("--method", default="paper")
    ap.add_argument("--work", type=Path, required=True, help="directory for the detections files (new)")
    ap.add_argument("--variants", nargs="+", help="labels of the variants to run (default all; the baseline always)")
    a = ap.parse_args()
    a.work.mkdir(parents=True, exist_ok=True)
    rows = []
    for label, params, score in VARIANTS:
        if a.variants and label != "baseline" and label not in a.variants:
            continue
        tag = _yaml(params).replace("\n", " ").replace(":", "").replace(" ", "_").strip("_") or "defaults"
        pooled = [0, 0, 0]
        for seq in a.sequences:
            out = a.work / f"{seq.name}-{a.method}-{tag}.csv"
            if not out.exists():
                cfg = a.work / f"{tag}.yaml"
                cfg.write_text(_yaml(params) or "{}\n")
                subprocess.run(
                    [
                        sys.executable,
                        "-m",
                        "probdet.cli",
                        "detect",
                        str(seq),
                        "--method",
                        a.method,
                        "--config",
                        str(cfg),
                        "--output",
                        str(out),
                        "--progress",
                        "off",
                    ],
                    check=True,
                    stdout=subprocess.DEVNULL,
                )
            sc = evaluate_files(str(seq), str(out), **score)
            for k, v in enumerate((sc.N_A, sc.N_O, sc.N_C)):
                pooled[k] += int(v)
        rows.append((label, *pooled, *_f(*pooled)))
    base_f = rows[0][-1]
    print(f"{'variant':24} {'N_A':>6} {'N_O':>6} {'N_C':>6}  {'R':>5} {'P':>5} {'F':>5}  dF")
    for label, na, no, nc, r, p, f in rows:
        print(f"{label:24} {na:6d} {no:6d} {nc:6d}  {r:5.2f} {p:5.2f} {f:5.2f}  {f - base_f:+.2f}")


if __name__ == "__main__":
    main()
