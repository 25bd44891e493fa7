"""Batched filters against a Python loop of filterpy objects: one predict + update of N tracks.

Prints the median wall time of one step over repeats, and the ratio, for:
- a 2-D static point (F = I, the detector's static hypothesis),
- a 4-D constant-velocity target measured in position,
- a two-model IMM (static and constant velocity in the 4-D state), as imm_predict + imm_update and
  as one imm_step call.

Run:  python experiments/benchmarks/bench_filters.py [--n 360 [3600 ...]] [--repeats 30] [--backend numpy]

``--backend`` chooses the filters' kernels (default: the compiled ones when Numba is installed).
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

import numpy as np
from filterpy.kalman import IMMEstimator, KalmanFilter

from probdet.filters import GaussianState, IMMState, backend, imm_predict, imm_step, imm_update, predict, update

BACKEND: dict[str, str | None] = {"backend": None}  # set once from the command line


def median_ms(batched: Callable[[], None], loop: Callable[[], None], repeats: int) -> tuple[float, float]:
    """Median wall times [ms] of one call of each, timed alternately so both see the same load."""
    batched()  # warm up
    loop()
    tb, tl = [], []
    for _ in range(repeats):
        t0 = time.perf_counter()
        batched()
        t1 = time.perf_counter()
        loop()
        t2 = time.perf_counter()
        tb.append(t1 - t0)
        tl.append(t2 - t1)
    return 1e3 * float(np.median(tb)), 1e3 * float(np.median(tl))


def systems(dt: float = 1 / 30) -> dict[str, dict[str, np.ndarray]]:
    cv = np.eye(4)
    cv[0, 2] = cv[1, 3] = dt
    return {
        "static point, 2-D": {"F": np.eye(2), "Q": 1e-4 * np.eye(2), "H": np.eye(2), "R": 0.01 * np.eye(2)},
        "constant velocity, 4-D": {
            "F": cv,
            "Q": np.diag([1e-4, 1e-4, 1e-2, 1e-2]),
            "H": np.eye(2, 4),
            "R": 0.01 * np.eye(2),
        },
    }


def bench_kalman(name: str, m: dict[str, np.ndarray], N: int, repeats: int, rng: np.random.Generator) -> None:
    n = m["F"].shape[0]
    z = rng.normal(size=(N, 2))
    state = [GaussianState(rng.normal(size=(N, n)), np.tile(np.eye(n), (N, 1, 1)))]

    def batched() -> None:
        s = predict(state[0], m["F"], m["Q"], **BACKEND)
        state[0], _ = update(s, z, m["H"], m["R"], **BACKEND)

    filters = []
    for i in range(N):
        f = KalmanFilter(dim_x=n, dim_z=2)
        f.x = state[0].x[i].reshape(n, 1).copy()
        f.F, f.Q, f.H, f.R = m["F"], m["Q"], m["H"], m["R"]
        filters.append(f)

    def loop() -> None:
        for f, zi in zip(filters, z, strict=True):
            f.predict()
            f.update(zi)

    report(f"Kalman, {name}", N, *median_ms(batched, loop, repeats))


def bench_imm(N: int, repeats: int, rng: np.random.Generator) -> None:
    ms = systems()
    cv = ms["constant velocity, 4-D"]
    F = np.stack([np.diag([1.0, 1.0, 0.0, 0.0]), cv["F"]])  # static: positions kept, velocities zeroed
    Q = np.stack([np.diag([1e-4, 1e-4, 1e-6, 1e-6]), cv["Q"]])
    T = np.array([[0.98, 0.02], [0.05, 0.95]])
    z = rng.normal(size=(N, 2))
    state = [IMMState.broadcast(np.zeros(4), np.eye(4), np.array([0.5, 0.5]), N=N)]

    def batched() -> None:
        s = imm_predict(state[0], F, Q, T, **BACKEND)
        state[0], _ = imm_update(s, z, cv["H"], cv["R"], **BACKEND)

    def one_call() -> None:
        state[0], _ = imm_step(state[0], F, Q, T, z, cv["H"], cv["R"], **BACKEND)

    imms = []
    for _ in range(N):
        fs = []
        for j in range(2):
            f = KalmanFilter(dim_x=4, dim_z=2)
            f.F, f.Q, f.H, f.R = F[j], Q[j], cv["H"], cv["R"]
            fs.append(f)
        imms.append(IMMEstimator(fs, np.array([0.5, 0.5]), T))

    def loop() -> None:
        for imm, zi in zip(imms, z, strict=True):
            imm.predict()
            imm.update(zi)

    report("IMM, static + constant velocity, 4-D", N, *median_ms(batched, loop, repeats))
    report("IMM as above, one imm_step call", N, *median_ms(one_call, loop, repeats))


def report(what: str, N: int, batched_ms: float, loop_ms: float) -> None:
    print(
        f"{what:42s} N={N}: batched {batched_ms:8.3f} ms   filterpy loop {loop_ms:8.2f} ms   "
        f"ratio {loop_ms / batched_ms:6.1f}x"
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, nargs="+", default=[360], help="numbers of tracks (default 360, one per ray)")
    ap.add_argument("--repeats", type=int, default=30, help="timed steps per measurement (median)")
    ap.add_argument(
        "--backend",
        choices=["numpy", "numba"],
        default=None,
        help="the filters' kernels (default: compiled when Numba is installed)",
    )
    args = ap.parse_args()
    BACKEND["backend"] = args.backend
    rng = np.random.default_rng(20240)
    print(
        "median wall time of one predict + update of all tracks (batched and loop timed alternately), "
        f"kernels: {args.backend or backend()}"
    )
    for N in args.n:
        for name, m in systems().items():
            bench_kalman(name, m, N, args.repeats, rng)
        bench_imm(N, args.repeats, rng)


if __name__ == "__main__":
    main()
