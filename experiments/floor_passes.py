"""Why the boundary scan passes a person as floor: the floor's statistics against the person's pixels (issue 19).

For one cached randomised sequence: the free-space sample's colour spread (classical, along its main axis,
and the learned eq. 9 statistics), then, every third frame, on each ray where a mover is the nearest true
boundary (:class:`detection_losses.Truth`), the eq. 9 distance (the scan's own table) of the 8 samples just
beyond the person's floor contact against that ray's threshold, and where the frame's scan put the boundary:

    python experiments/floor_passes.py --sequence results/gd40/sequences/random-s37
    python experiments/floor_passes.py --sequence ... --params '{"floor": {"robust_h": 0.75}, "lit_floor": true}'
"""

from __future__ import annotations

import argparse
import json
import re
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from detection_losses import Truth, rebuild_scene  # noqa: E402

from probdet.detectors.run_on_source import run_sequence  # noqa: E402
from probdet.errors import InputError  # noqa: E402
from probdet.floor import free_space_pixels  # noqa: E402
from probdet.io.sequence import read_sequence  # noqa: E402
from probdet.sim.render import make_rays  # noqa: E402
from probdet.sim.simulation import true_poses  # noqa: E402

N_SAMPLES = 8  # samples beyond the contact: the shoes and lower legs [px]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sequence", required=True, type=Path, help="a cached sequence random-sN")
    ap.add_argument("--params", default="{}", help="probabilistic parameters (JSON)")
    ap.add_argument("--every", type=int, default=3, help="look at every n-th frame")
    a = ap.parse_args()
    m = re.search(r"random-s(\d+)$", str(a.sequence).rstrip("/"))
    if not m:
        print(f"probdet: error: {a.sequence}: not a randomised sequence directory random-sN", file=sys.stderr)
        sys.exit(2)
    try:
        params = json.loads(a.params)
        seq = read_sequence(a.sequence)
        sim = rebuild_scene(a.sequence, int(m.group(1)))
    except (InputError, json.JSONDecodeError) as exc:
        print(f"probdet: error: {exc}", file=sys.stderr)
        sys.exit(2)
    cam, poses, rays_t = seq.camera, true_poses(sim), make_rays(sim.camera)
    looks: list[np.ndarray] = []  # per person ray: found near, no boundary, short, median distance, sigma
    sigma_prev: list[np.ndarray] = []

    def keep(frame, dets, det) -> None:
        fe = det.front
        sigma = sigma_prev[-1] if sigma_prev else np.full(det.sigma.shape, det.params.threshold.sigma_start)
        sigma_prev.append(det.sigma.copy())  # the scan of the next frame uses this frame's thresholds
        if frame.index == 0:
            mask = free_space_pixels(cam, fe.free_space.x, fe.free_space.y, frame.image.shape[:2])
            data = frame.image[mask].astype(float)
            print(
                f"free-space sample: {data.shape[0]} px, mean {np.round(data.mean(0), 1)}, 1-sigma along the "
                f"eigenvectors {np.round(np.sqrt(np.linalg.eigvalsh(np.cov(data.T))), 1)}"
            )
            for mu, ci in zip(fe.colours.mean, fe.colours.cov_inv, strict=True):
                sd = np.sqrt(np.linalg.eigvalsh(np.linalg.inv(ci)))
                print(f"  learned floor colour {np.round(mu, 1)}, 1-sigma {np.round(sd, 1)}")
        if frame.index % a.every:
            return
        truth = Truth(rays_t, sim, fe.grid, poses[frame.index], frame.t)
        pr = np.flatnonzero(truth.mover_ray)
        if pr.size == 0:
            return
        rad = fe.grid.radius_px
        j = np.searchsorted(rad, truth.all[pr])[:, None] + np.arange(1, N_SAMPLES + 1)[None, :]
        ok = (j < rad.size).all(axis=1)
        pr, j = pr[ok], j[ok]
        px = fe.grid.sample(frame.image)[pr[:, None], j]  # (K, N_SAMPLES, 3)
        d = fe.table.lookup(px)
        b = fe.records[-1].boundary_uv[pr]
        scan = np.hypot(b[:, 0] - cam.cx, b[:, 1] - cam.cy)
        r0 = truth.all[pr]
        with np.errstate(invalid="ignore"):
            near, short = np.abs(scan - r0) <= 3.0, scan < r0 - 3.0
        looks.append(np.stack([near, ~np.isfinite(scan), short, np.median(d, axis=1), sigma[pr]], axis=1))

    run_sequence(seq, "probabilistic", params, on_frame=keep)
    x = np.concatenate(looks) if looks else np.zeros((0, 5))
    none = x[:, 1] > 0
    print(
        f"person rays looked at: {len(x)}; boundary at the person {int(x[:, 0].sum())}, none on the ray "
        f"{int(none.sum())}, short of the person {int(x[:, 2].sum())}"
    )
    if none.any():
        print(
            f"  rays with none: median eq. 9 distance of the person's pixels {np.median(x[none, 3]):.2f}, "
            f"median threshold {np.median(x[none, 4]):.2f}"
        )


if __name__ == "__main__":
    main()
