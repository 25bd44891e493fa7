"""Camera model per-frame load and calibration timing.

1. project + floor_point + jacobian of the default camera for N floor points (360: one boundary
   point per ray, the per-frame load of the detectors); median wall time over repeats.
2. Calibration: the paper's Nelder-Mead on eq. 11 against GTSAM Levenberg-Marquardt, on seeded
   synthetic problems (true camera: the data-sheet mirror 4 cm higher, f 315 px, centre off by
   about a pixel; 0.5 px noise; n points drawn from a 0.5 m floor grid). Prints the median time,
   iterations, RMS reprojection error [px] and the RMS error of the fitted camera's floor mapping
   against the true one [px], per method and per set of fitted parameters.
3. Honesty of GTSAM's standard deviations over seeded problems (what the test checks on 50).

Run:  python experiments/benchmarks/bench_camera.py [--n 360] [--repeats 200] [--trials 20]
          [--points 60] [--beta-offset 0.0] [--coverage-trials 200]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from probdet.calibration import FloorParameters, calibrate, floor_grid_points
from probdet.camera import HyperbolicMirror
from probdet.errors import InputError
from probdet.io.camera_file import load_camera

ROOT = Path(__file__).resolve().parents[2]


def median_ms(step: Callable[[], object], repeats: int) -> float:
    step()  # warm up
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        step()
        times.append(time.perf_counter() - t0)
    return 1e3 * float(np.median(times))


def bench_camera(cam: HyperbolicMirror, n: int, repeats: int, rng: np.random.Generator) -> None:
    lo, hi = cam.floor_ring_m()
    R = rng.uniform(lo, hi, n)
    th = np.linspace(-np.pi, np.pi, n, endpoint=False)
    pts = np.stack([R * np.cos(th), R * np.sin(th)], axis=1)
    uv = cam.project(pts)
    print(f"camera per-frame load, {n} floor points, median of {repeats}:")
    t_p = median_ms(lambda: cam.project(pts), repeats)
    t_f = median_ms(lambda: cam.floor_point(uv), repeats)
    t_j = median_ms(lambda: cam.jacobian(pts), repeats)

    def all_three() -> None:
        cam.project(pts)
        cam.floor_point(uv)
        cam.jacobian(pts)

    t_all = median_ms(all_three, repeats)
    print(f"  project {t_p:.4f} ms   floor_point {t_f:.4f} ms   jacobian {t_j:.4f} ms")
    print(f"  project + floor_point + jacobian: {t_all:.4f} ms")


def bench_calibration(initial: HyperbolicMirror, trials: int, n: int, beta_offset: float) -> None:
    true = FloorParameters(beta=initial.beta + beta_offset, h=1.08, f=315.0, cx=161.2, cy=118.7).camera(initial)
    pool = floor_grid_points(true)
    dense = floor_grid_points(true, 0.1)
    truth = FloorParameters.of_camera(true).to_array()
    print(
        f"\ncalibration, {trials} seeded problems of {n} points, 0.5 px noise, true beta = "
        f"start {beta_offset:+g} (medians; map = RMS of fitted minus true pixels over the ring):"
    )
    print(
        f"  {'method':<12} {'fitted':<26} {'time ms':>8} {'iters':>6} {'RMS px':>7} {'map px':>7} "
        f"{'|h err| mm':>10} {'|f err| px':>10} {'refused':>7}"
    )
    setups = [
        ("nelder-mead", "all five", {}),
        ("gtsam", "all five", {}),
        ("nelder-mead", "beta fixed", {"fixed": ("beta",)}),
        ("gtsam", "beta fixed", {"fixed": ("beta",)}),
        ("gtsam", "five, beta prior 0.01", {"beta_sigma": 0.01}),
    ]
    for method, label, options in setups:
        rng = np.random.default_rng(99)
        rows = []
        refused = 0
        for _ in range(trials):
            pts = pool[rng.choice(len(pool), n, replace=False)]
            uv = true.project(pts) + rng.normal(0.0, 0.5, pts.shape)
            try:
                res = calibrate(pts, uv, initial, method=method, **options)
            except InputError:
                refused += 1
                continue
            err = res.params.to_array() - truth
            mapping = float(np.sqrt(np.mean((res.camera.project(dense) - true.project(dense)) ** 2)))
            rows.append((1e3 * res.time_s, res.iterations, res.rms_px, mapping, 1e3 * abs(err[1]), abs(err[2])))
        med = np.median(np.array(rows), axis=0) if rows else np.full(6, np.nan)
        print(
            f"  {method:<12} {label:<26} {med[0]:8.2f} {med[1]:6.0f} {med[2]:7.3f} {med[3]:7.3f} "
            f"{med[4]:10.1f} {med[5]:10.2f} {refused:>7}"
        )


def bench_coverage(initial: HyperbolicMirror, trials: int) -> None:
    """Fraction of problems (30-100 points) whose truth lies within 3 reported sigma of every
    fitted parameter, and the mean squared normalised error (1 when the sigmas are right)."""
    print(f"\nGTSAM standard deviations, {trials} seeded problems of 30-100 points, 0.5 px noise:")
    print(f"  {'fitted':<36} {'within 3 sigma':>14} {'mean z^2':>9} {'refused':>8}")
    for label, options, beta_sigma in (
        ("all five", {}, 0.0),
        ("beta fixed (truth = data sheet)", {"fixed": ("beta",)}, 0.0),
        ("five, beta prior 0.01 (truth drawn)", {"beta_sigma": 0.01}, 0.01),
    ):
        rng = np.random.default_rng(2718)
        inside, z2, refused = [], [], 0
        for _ in range(trials):
            beta = initial.beta + (rng.normal(0.0, beta_sigma) if beta_sigma else 0.0)
            true = FloorParameters(beta=beta, h=1.08, f=315.0, cx=161.2, cy=118.7).camera(initial)
            pool = floor_grid_points(true)
            pts = pool[rng.choice(len(pool), int(rng.integers(30, 101)), replace=False)]
            uv = true.project(pts) + rng.normal(0.0, 0.5, pts.shape)
            try:
                res = calibrate(pts, uv, initial, method="gtsam", **options)
            except InputError:
                refused += 1
                inside.append(False)
                continue
            std = res.std.to_array()
            free = std > 0
            z = (res.params.to_array() - FloorParameters.of_camera(true).to_array())[free] / std[free]
            inside.append(bool(np.all(np.abs(z) <= 3.0)))
            z2.extend(z**2)
        print(f"  {label:<36} {100 * np.mean(inside):13.0f}% {np.mean(z2):9.2f} {refused:>8}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=360)
    ap.add_argument("--repeats", type=int, default=200)
    ap.add_argument("--trials", type=int, default=20)
    ap.add_argument("--points", type=int, default=60, help="correspondences per calibration")
    ap.add_argument("--coverage-trials", type=int, default=200)
    ap.add_argument(
        "--beta-offset",
        type=float,
        default=0.0,
        help="true beta minus the initial camera's (0: the data sheet is right)",
    )
    args = ap.parse_args()
    cam = load_camera(ROOT / "models" / "cameras" / "default.yaml")
    bench_camera(cam, args.n, args.repeats, np.random.default_rng(0))
    bench_calibration(cam, args.trials, args.points, args.beta_offset)
    bench_coverage(cam, args.coverage_trials)


if __name__ == "__main__":
    main()
