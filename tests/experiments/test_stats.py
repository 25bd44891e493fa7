"""Intervals over seeds against scipy's, the bootstrap's properties, the published numbers."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats

from probdet.experiments.aggregate import pooled_ratios
from probdet.experiments.paper_numbers import PUBLISHED
from probdet.experiments.stats import mean_interval


def test_the_t_interval_is_scipys():
    v = np.random.default_rng(3125).normal(0.6, 0.1, 7)
    iv = mean_interval(v, method="t", bounds=None)
    lo, hi = stats.t.interval(0.95, 6, loc=v.mean(), scale=stats.sem(v))
    assert (iv.mean, iv.lo, iv.hi, iv.n) == pytest.approx((v.mean(), lo, hi, 7), abs=1e-12)


def test_bounds_clip_and_nan_is_left_out():
    iv = mean_interval(np.array([0.95, 1.0, np.nan, 0.9]))
    assert iv.n == 3 and iv.mean == pytest.approx(0.95) and iv.hi == 1.0 and iv.lo < 0.95
    one = mean_interval(np.array([0.4, np.nan]))
    assert one.n == 1 and one.mean == 0.4 and math.isnan(one.lo) and math.isnan(one.hi)
    none = mean_interval(np.array([np.nan]))
    assert none.n == 0 and math.isnan(none.mean)
    same = mean_interval(np.full(4, 0.5), method="bootstrap", rng=np.random.default_rng(1))
    assert (same.lo, same.hi) == (0.5, 0.5)


def test_the_bootstrap_agrees_with_t_on_normal_data_and_is_reproducible():
    v = np.random.default_rng(77).normal(0.5, 0.1, 40)
    t = mean_interval(v, method="t")
    b = mean_interval(v, method="bootstrap", rng=np.random.default_rng(0))
    assert b.lo < v.mean() < b.hi
    assert (b.hi - b.lo) == pytest.approx(t.hi - t.lo, rel=0.15)
    again = mean_interval(v, method="bootstrap", rng=np.random.default_rng(0))
    assert (again.lo, again.hi) == (b.lo, b.hi)
    with pytest.raises(ValueError, match="rng"):
        mean_interval(v, method="bootstrap")


def _half_up(x: float) -> float:
    return math.floor(x * 100 + 0.5 + 1e-9) / 100


def test_published_counts_give_the_published_ratios():
    """The printed counts reproduce the printed recalls everywhere and all of Table 2; Table 3's
    printed precisions of patterns 2, 3 and 4 (0.64, 0.64, 0.59) do not match its own counts
    (42/67 = 0.63, 17/29 = 0.59, 42/74 = 0.57): we keep the values as printed."""
    for (task, _, _), pub in PUBLISHED.items():
        if task != "detection":
            assert set(pub.values) == {"E1", "E2"}
            continue
        (rc, ra), (_, po) = pub.counts["R"], pub.counts["P"]
        assert _half_up(rc / ra) == pub.values["R"]
        if pub.source == "Table 2":
            ratios = pooled_ratios("detection", {"N_A": ra, "N_O": po, "N_C": rc})
            assert {k: _half_up(v) for k, v in ratios.items()} == pub.values
    mismatched = [
        s
        for (t, s, m), p in PUBLISHED.items()
        if t == "detection" and _half_up(p.counts["P"][0] / p.counts["P"][1]) != p.values["P"]
    ]
    assert mismatched == ["p2", "p3", "p4"]
