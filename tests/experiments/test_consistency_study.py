"""The static point model is consistent with mirror-Jacobian noise and not without (issue: NEES/NIS)."""

import numpy as np
import pytest

from probdet.experiments.consistency_study import static_track_consistency
from probdet.filters.consistency import chi2_interval


@pytest.mark.parametrize("seed", [1, 2])
def test_nis_and_nees_consistent_only_with_the_mirror_jacobian(camera, seed):
    runs = 100
    good = static_track_consistency(camera, rng=np.random.default_rng(seed), runs=runs, points=1)
    bad = static_track_consistency(camera, rng=np.random.default_rng(seed), runs=runs, points=1, jacobian_noise=False)
    # NIS, white over steps: one test over all runs and steps
    assert bool(good.nis.inside) and not bool(bad.nis.inside)
    # NEES, per step over the runs: mostly inside with the Jacobian, (almost) never without
    assert good.nees.fraction_inside >= 0.5
    assert bad.nees.fraction_inside <= 0.1
    lo, hi = chi2_interval(2, runs, 0.95)
    assert lo <= np.nanmean(good.nees.mean) <= hi
    assert not lo <= np.nanmean(bad.nees.mean) <= hi
    # the isotropic noise is far too large near the robot and about right far away
    assert bad.nees_by_range[0.0] < 0.5 and good.nees_by_range[0.0] > 1.0
