"""Compiled twin of the clipped-run rule's kernel (:mod:`probdet.floor.lighting`): a loop over the rays.

``clipped_runs`` takes and returns what ``lighting._clipped_runs_numpy`` does (see :mod:`probdet._jit`).
"""

from __future__ import annotations

import numpy as np

from probdet._jit import jit

__all__ = ["clipped_runs"]


@jit
def clipped_runs(codes, packed, thresholds, level):  # pragma: no cover - compiled
    """``codes`` (R, S) uint8 with each sample clipped at ``level`` (int, all of the low three bytes of
    ``packed`` (R, S) uint32) set to 255 unless the first unclipped sample after its run is below its ray's
    threshold ``thresholds`` (R,) uint8; a new array. A ray with a clipped sample is read from its end
    towards the robot; the others (most, in most frames) only once, to find none."""
    out = codes.copy()
    R, S = codes.shape
    lvl = np.uint32(min(level, 256))
    for r in range(R):
        n = 0
        for s in range(S):  # is any sample of this ray colourless?
            v = packed[r, s]
            n += (
                ((v & np.uint32(0xFF)) >= lvl)
                & (((v >> np.uint32(8)) & np.uint32(0xFF)) >= lvl)
                & (((v >> np.uint32(16)) & np.uint32(0xFF)) >= lvl)
            )
        if n == 0:
            continue
        follows = False  # past the ray's end no floor follows
        thr = thresholds[r]
        for s in range(S - 1, -1, -1):
            v = packed[r, s]
            if (
                (v & np.uint32(0xFF)) >= lvl
                and ((v >> np.uint32(8)) & np.uint32(0xFF)) >= lvl
                and ((v >> np.uint32(16)) & np.uint32(0xFF)) >= lvl
            ):
                if not follows:
                    out[r, s] = 255
            else:
                follows = codes[r, s] < thr
    return out
