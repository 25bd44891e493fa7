"""bearing_pairs: the all-pairs form for a few people and the sorted form find the same pairs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from probdet.partner import association


@pytest.mark.parametrize("seed", range(5))
def test_both_forms_find_the_same_pairs_across_the_seam(monkeypatch, seed):
    rng = np.random.default_rng(seed)
    zb = rng.uniform(-math.pi, math.pi, 7)
    zb[0] = math.pi - 1e-3  # beside the +-pi seam
    tb = rng.uniform(-math.pi, math.pi, 9)
    tb[0] = -math.pi + 1e-3
    half = rng.uniform(0.05, 1.0, 9)
    small = set(zip(*(a.tolist() for a in association.bearing_pairs(zb, tb, half)), strict=True))
    monkeypatch.setattr(association, "_ALL_PAIRS", 0)
    large = set(zip(*(a.tolist() for a in association.bearing_pairs(zb, tb, half)), strict=True))
    assert small == large and (0, 0) in small
    d = np.abs((zb[:, None] - tb[None, :] + math.pi) % (2 * math.pi) - math.pi)
    assert small == set(zip(*(a.tolist() for a in np.nonzero(d <= half)), strict=True))
