"""Report geometry in blocks (probdet.partner.report_geometry): each row as the grid computes one report alone."""

from __future__ import annotations

import numpy as np
from numpy.testing import assert_allclose

from probdet.partner import evidence as ev
from probdet.partner import grid
from probdet.partner.map_cells import Cells
from probdet.partner.model import FACE, FUNCTIONS, Events, SensorModel
from probdet.partner.report_geometry import ReportGeometry

CTX = ev.make_context(Cells.default(), SensorModel())


def test_block_rows_are_the_single_report_masses_and_face_free_spaces():
    rng = np.random.default_rng(4411)
    n = 37
    k = rng.integers(0, len(FUNCTIONS), n)
    log = Events(
        t=np.sort(rng.uniform(0.0, 10.0, n)),
        function=k,
        bearing_rad=rng.uniform(-np.pi, np.pi, n),
        range_m=rng.uniform(0.3, 4.0, n),
        stimulus=np.zeros(n, dtype=int),
    )
    geo = ReportGeometry(log, CTX, block=8)  # several blocks, rows asked across their ends
    for start, stop in ((0, 3), (3, 11), (11, 12), (12, 30), (30, n)):
        w, free = geo.rows(start, stop)
        for i in range(start, stop):
            b, r = float(log.bearing_rad[i]), float(log.range_m[i])
            assert_allclose(w[i - start], grid.report_mass(int(k[i]), b, r, CTX), rtol=1e-12, atol=1e-15)
            want = grid.face_free_space(b, r, CTX) if k[i] == FACE else 0.0
            assert_allclose(free[i - start], want, rtol=1e-12, atol=1e-15)
    assert np.any(k == FACE) and np.any(k != FACE)
    # a face at 2.4 m: the intimate and personal bands before it are free, the social band it stands in is not
    assert_allclose(grid.face_free_space(0.0, 2.4, CTX).sum(axis=1)[:3], [1.0, 1.0, 0.0], atol=1e-6)
