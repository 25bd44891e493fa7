"""Which static points pull the odometry's translation factor, and where to (a diagnostic for `ego_scale`).

Runs the probabilistic detector with the online odometry factors on one sequence and, at every frame whose
step has a translation, reads the factor each calibrating point says on its own
(:func:`probdet.detectors.probabilistic.ego_scale.point_translation_factors`: the points the factor filter
uses, with the covariances it uses). Prints, per floor range of the points, how many there are a frame, their
share of the information and the factor they read (information-weighted over the sequence), and the
filter's factors at the end; for a randomised scene also the wheel-radius error it was drawn with
(scenario.yaml). Floor points read the wheels' factor at every range; a static edge at height h under the
mirror focus at H reads H / (H - h) times it.

    python experiments/ego_scale_sources.py --sequence results/hd/sequences/table2_pass_robot-s2
    python experiments/ego_scale_sources.py --sequence ... --params '{"centre_motion": "floor"}'
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import yaml

import probdet.detectors.probabilistic.detector as detector_mod
from probdet.detectors.base import Frame, make_detector
from probdet.detectors.probabilistic.ego_scale import calibration_points, point_translation_factors
from probdet.errors import InputError
from probdet.io.sequence import read_sequence

EDGES_M = (0.0, 1.5, 2.5, 4.0, np.inf)
FACTORS = {"ego_scale": True, "trans_scale_sigma": 0.05, "yaw_bias_sigma": 0.05}


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sequence", type=Path, required=True, help="a sequence directory (FORMATS.md)")
    p.add_argument("--params", default="{}", help="probabilistic parameters (JSON) on top of the three factors")
    args = p.parse_args(argv)
    try:
        params = {**FACTORS, **json.loads(args.params)}
        seq = read_sequence(args.sequence)
    except (InputError, json.JSONDecodeError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    det = make_detector("probabilistic", seq.camera, params, free_space=seq.free_space)
    real = detector_mod.update_factors
    per_frame: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []  # (range, factor, information) per frame

    def reading(factors, ego, motion, dt, points_m, p_moving, age_s, measured, res, S_odo, camera, tensor, *floor):
        points = calibration_points(
            factors, ego, motion, points_m, p_moving, age_s, measured, res, S_odo, camera, tensor
        )
        if points is not None and np.hypot(motion[0], motion[1]) > 0.0:
            pts, y, S, used = points
            f, info = point_translation_factors(y, S, used, float(factors.c[0]))
            per_frame.append((np.hypot(pts[:, 0], pts[:, 1]), f, info))
        return real(factors, ego, motion, dt, points_m, p_moving, age_s, measured, res, S_odo, camera, tensor, *floor)

    detector_mod.update_factors = reading
    try:
        for i in range(len(seq)):
            det.step(Frame(int(seq.odometry.frame[i]), float(seq.odometry.t[i]), seq.image(i), seq.odometry.pose[i]))
    finally:
        detector_mod.update_factors = real
    print(f"{args.sequence.name}: {len(per_frame)} frames with a translation and enough calibrating points\n")
    print("| floor range [m] | points a frame (median) | information share | factor read |")
    print("|---|---|---|---|")
    total = sum(float(info.sum()) for _, _, info in per_frame) or 1.0
    for lo, hi in zip(EDGES_M[:-1], EDGES_M[1:], strict=True):
        n, num, den = [], 0.0, 0.0
        for r, f, info in per_frame:
            k = (r >= lo) & (r < hi) & np.isfinite(f)
            n.append(int(k.sum()))
            num += float(np.sum(f[k] * info[k]))
            den += float(np.sum(info[k]))
        read = f"{num / den:.3f}" if den > 0 else "-"
        print(f"| {lo:g}-{hi:g} | {np.median(n) if n else 0:g} | {den / total:.2f} | {read} |")
    n_all = [int(np.isfinite(f).sum()) for _, f, _ in per_frame]
    num_all = sum(float(np.nansum(f * info)) for _, f, info in per_frame)
    den_all = sum(float(info[np.isfinite(f)].sum()) for _, f, info in per_frame)
    read_all = f"{num_all / den_all:.3f}" if den_all > 0 else "-"
    print(f"| all | {np.median(n_all) if n_all else 0:g} | 1.00 | {read_all} |")
    c = det.ego.c
    print(f"\nfactors at the end: c_t {c[0]:.3f}, c_r {c[1]:.3f}, yaw per metre {c[2]:.4f} rad/m")
    scene = args.sequence / "scenario.yaml"
    if scene.exists():
        odo = (yaml.safe_load(scene.read_text(encoding="utf-8")) or {}).get("odometry", {})
        if "wheel_radius_error" in odo:
            e = float(odo["wheel_radius_error"])
            print(f"drawn wheel-radius error {e:+.4f}: the wheels report about 1 + e times the distance,")
            print(f"the true translation factor is about {1 / (1 + e):.3f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
