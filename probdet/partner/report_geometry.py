"""Where a log's reports put their mass on the evidence grid's cells, computed many reports at a time.

A report's localisation mass over the cells (:func:`~probdet.partner.grid.report_masses`) and a face's free
space in front of it (:func:`~probdet.partner.grid.face_free_spaces`) depend on the report alone, not on the grid,
so they are computed for a block of the log's events at once and handed to
:func:`~probdet.partner.grid.update_frame` frame by frame: the same values (each row is computed as it would be
alone), a few numpy calls per block instead of per frame. Blocks bound the memory whatever the log's length.
"""

from __future__ import annotations

import numpy as np

from probdet.partner.grid import GridContext, face_free_spaces, report_masses
from probdet.partner.model import FACE, Events

__all__ = ["ReportGeometry"]


class ReportGeometry:
    """The report masses and face free spaces of ``events``, a block of at least ``block`` events at a time.

    :meth:`rows` of consecutive frames reuses the block that holds them and computes the next block when a
    frame passes its end.
    """

    def __init__(self, events: Events, ctx: GridContext, block: int = 2048):
        self.events, self.ctx, self.block = events, ctx, int(block)
        self._lo, self._hi = 0, 0
        self._w = self._free = np.zeros((0, *ctx.cells.shape))

    def rows(self, start: int, stop: int) -> tuple[np.ndarray, np.ndarray]:
        """(M, B, S) report masses and (M, B, S) free spaces (zero but for faces) of events ``start:stop``."""
        if not (self._lo <= start and stop <= self._hi):
            self._compute(start, max(stop, min(start + self.block, len(self.events))))
        a, e = start - self._lo, stop - self._lo
        return self._w[a:e], self._free[a:e]

    def _compute(self, lo: int, hi: int) -> None:
        ev = self.events
        k = np.asarray(ev.function[lo:hi], dtype=int)
        b = np.asarray(ev.bearing_rad[lo:hi], dtype=float)
        r = np.asarray(ev.range_m[lo:hi], dtype=float)
        self._w = report_masses(k, b, r, self.ctx)
        self._free = np.zeros_like(self._w)
        face = k == FACE
        if face.any():
            self._free[face] = face_free_spaces(b[face], r[face], self.ctx)
        self._lo, self._hi = lo, hi
