"""NEES and NIS of static point tracks with and without the mirror-Jacobian noise (docs/img/consistency.png).

python experiments/consistency_plot.py [--runs 100] [--seed 1] [--output docs/img/consistency.png]
"""

from __future__ import annotations

import argparse
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from probdet.experiments.consistency_study import static_track_consistency  # noqa: E402
from probdet.io.camera_file import load_camera  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=100)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--output", default=str(ROOT / "docs" / "img" / "consistency.png"))
    args = ap.parse_args()
    cam = load_camera(ROOT / "models" / "cameras" / "default.yaml")
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.6))
    for jac, colour, label in ((True, "tab:blue", "mirror-Jacobian noise"), (False, "tab:red", "isotropic 5 cm noise")):
        r = static_track_consistency(
            cam, rng=np.random.default_rng(args.seed), runs=args.runs, points=1, jacobian_noise=jac
        )
        t = np.arange(1, len(r.nees.mean) + 1) / 30.0
        axes[0].plot(t, r.nees.mean, color=colour, label=label)
        ranges = sorted(r.nees_by_range)
        axes[1].plot([x + 0.5 for x in ranges], [r.nees_by_range[x] for x in ranges], "o-", color=colour, label=label)
        print(
            f"{label:24s} NEES mean {np.nanmean(r.nees.mean):.2f}, steps inside {r.nees.fraction_inside:.2f};"
            f" NIS {float(r.nis.mean):.3f} in [{float(r.nis.lower):.3f}, {float(r.nis.upper):.3f}]:"
            f" {'inside' if bool(r.nis.inside) else 'outside'};"
            f" NEES by range {', '.join(f'{k:.0f}-{k + 1:.0f} m: {v:.2f}' for k, v in r.nees_by_range.items())}"
        )
    axes[0].fill_between(t, r.nees.lower, r.nees.upper, color="0.85", label="95% interval")
    axes[0].set(
        xlabel="time since the track started [s]",
        ylabel=f"average NEES over {args.runs} runs",
        title="static point tracks, 2 dof",
    )
    axes[1].axhline(2.0, color="0.5", ls="--", label="consistent (2)")
    axes[1].set(xlabel="range of the point [m]", ylabel="average NEES", title="NEES against range", yscale="log")
    for a in axes:
        a.legend(fontsize=8)
    fig.tight_layout()
    Path(args.output).parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(args.output, dpi=90)
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
