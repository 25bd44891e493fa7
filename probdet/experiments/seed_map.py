"""A range of randomised seeds from the command line, and a function mapped over it (the partner study scripts)."""

from __future__ import annotations

import argparse
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor
from typing import TypeVar

__all__ = ["seed_range", "map_seeds"]

T = TypeVar("T")


def seed_range(description: str, argv: Sequence[str] | None = None, default_seeds: int = 20) -> tuple[range, int]:
    """The seeds ``--first-seed`` .. ``--first-seed + --seeds - 1`` and the ``--jobs`` of a study's command line.

    Examples
    --------
    >>> seed_range("a study", ["--first-seed", "100", "--seeds", "3"])
    (range(100, 103), 1)
    """
    ap = argparse.ArgumentParser(description=description)
    ap.add_argument("--first-seed", type=int, default=0, help="first seed (design seeds 0-199)")
    ap.add_argument("--seeds", type=int, default=default_seeds, help="how many seeds")
    ap.add_argument("--jobs", type=int, default=1, help="local processes")
    args = ap.parse_args(argv)
    return range(args.first_seed, args.first_seed + args.seeds), args.jobs


def map_seeds(fn: Callable[[int], T], seeds: range, jobs: int) -> list[T]:
    """``[fn(s) for s in seeds]``, in ``jobs`` processes when more than one (``fn`` must then be picklable)."""
    if jobs > 1:
        with ProcessPoolExecutor(jobs) as ex:
            return list(ex.map(fn, seeds, chunksize=4))
    return [fn(s) for s in seeds]
