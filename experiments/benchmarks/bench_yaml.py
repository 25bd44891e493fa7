"""How fast the limited YAML loader refuses an alias bomb, against how long safe_load alone takes.

A billion-laughs document (``levels`` anchors, each a list of ``width`` aliases of the one before;
the default expands to 9^25 values) in the free-text ``name:`` of a sequence.yaml, and a legitimate
camera file of the same size for comparison. Prints the median wall time over ``--repeats`` runs of
``probdet.io.yamlio.load_yaml`` (which refuses the bomb after composing at most its node limit) and
of ``yaml.safe_load`` (which builds the shared structure without expanding it; walking the result,
as any consumer does, is what blows up).

Run:  python experiments/benchmarks/bench_yaml.py [--levels 25] [--width 9] [--repeats 20]
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import yaml

from probdet.errors import InputError
from probdet.io.yamlio import load_yaml


def bomb(levels: int, width: int) -> str:
    """The bomb's text: anchors a0 .. a{levels-1}, and ``name: *a{levels-1}``."""
    lines = ["format: probdet-sequence/1", "fps: 30", "a0: &a0 [" + ", ".join(["lol"] * width) + "]"]
    lines += [f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * width) + "]" for i in range(1, levels)]
    return "\n".join([*lines, f"name: *a{levels - 1}"]) + "\n"


def median_s(fn, repeats: int) -> float:
    """Median wall time [s] of ``repeats`` calls of ``fn``."""
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--levels", type=int, default=25)
    p.add_argument("--width", type=int, default=9)
    p.add_argument("--repeats", type=int, default=20)
    args = p.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "sequence.yaml"
        text = bomb(args.levels, args.width)
        path.write_text(text)

        def refused() -> None:
            try:
                load_yaml(path)
            except InputError:
                return
            raise SystemExit("the bomb was not refused")

        t_refuse = median_s(refused, args.repeats)
        t_safe = median_s(lambda: yaml.safe_load(text), args.repeats)
        camera = Path(__file__).resolve().parents[2] / "models" / "cameras" / "default.yaml"
        t_camera = median_s(lambda: load_yaml(camera), args.repeats)
    print(
        f"bomb: {args.levels} levels x {args.width} aliases ({len(text)} bytes, expands to "
        f"{args.width}^{args.levels} values), medians of {args.repeats} runs"
    )
    print(f"  load_yaml refuses it in      {t_refuse * 1e3:8.2f} ms")
    print(f"  yaml.safe_load builds it in  {t_safe * 1e3:8.2f} ms (unexpanded; walking it does not end)")
    print(f"  load_yaml of a camera file   {t_camera * 1e3:8.2f} ms")


if __name__ == "__main__":
    main()
