"""Robust floor colour statistics (floor/robust_stats.py) and their use in eq. 9's learning."""

import numpy as np
import pytest

from probdet.errors import InputError
from probdet.floor import FloorParams, floor_distance, ward_floor_colours
from probdet.floor.robust_stats import mcd_mean_cov, support_covariance

CLEAN_MU = np.array([150.0, 160.0, 155.0])
CLEAN_COV = np.array([[30.0, 24.0, 20.0], [24.0, 32.0, 22.0], [20.0, 22.0, 28.0]])  # positive definite


def _floor_with_outliers(n_clean: int = 3000, seed: int = 3) -> tuple[np.ndarray, np.ndarray]:
    """A floor sample of known clean statistics plus highlights (a white added) and a shadow (darker)."""
    rng = np.random.default_rng(seed)
    clean = rng.multivariate_normal(CLEAN_MU, CLEAN_COV, n_clean)
    high = rng.multivariate_normal(CLEAN_MU, CLEAN_COV, n_clean // 6) + rng.uniform(40, 90, (n_clean // 6, 1))
    shade = rng.multivariate_normal(CLEAN_MU, CLEAN_COV, n_clean // 6) * rng.uniform(0.5, 0.7, (n_clean // 6, 1))
    return np.vstack([clean, high, shade]), clean


def test_mcd_recovers_the_clean_covariance_that_highlights_and_shadow_inflate():
    x, clean = _floor_with_outliers()
    mu, cov = mcd_mean_cov(x, h=0.75)
    classical = np.cov(x, rowvar=False)
    ref = np.cov(clean, rowvar=False)  # the clean sample's own statistics: the independent reference
    assert np.linalg.norm(mu - clean.mean(axis=0)) < 1.0
    assert np.allclose(np.linalg.eigvalsh(cov), np.linalg.eigvalsh(ref), rtol=0.2)
    assert np.linalg.eigvalsh(classical)[-1] > 10 * np.linalg.eigvalsh(ref)[-1]  # what the outliers do
    # a colour 5 clean sigmas off the floor along its main axis passes as floor within the classical
    # ellipsoid, not within the robust one
    w, V = np.linalg.eigh(ref)
    probe = CLEAN_MU - 5.0 * np.sqrt(w[-1]) * V[:, -1]
    d_classical = np.sqrt((probe - x.mean(0)) @ np.linalg.solve(classical, probe - x.mean(0)))
    d_robust = np.sqrt((probe - mu) @ np.linalg.solve(cov, probe - mu))
    assert d_classical < 3.0 < 4.0 < d_robust


def test_mcd_on_clean_gaussian_data_matches_the_classical_estimate():
    rng = np.random.default_rng(8)
    x = rng.multivariate_normal(CLEAN_MU, CLEAN_COV, 4000)
    mu, cov = mcd_mean_cov(x, h=0.75)
    assert np.allclose(mu, x.mean(0), atol=0.3)
    assert np.allclose(cov, np.cov(x, rowvar=False), rtol=0.12, atol=1.5)  # consistency at the normal


def test_mcd_with_h_one_is_the_classical_estimate_and_bad_input_is_refused():
    rng = np.random.default_rng(1)
    x = rng.normal(100.0, 5.0, (50, 3))
    mu, cov = mcd_mean_cov(x, h=1.0)
    assert np.allclose(mu, x.mean(0)) and np.allclose(cov, np.cov(x, rowvar=False))
    with pytest.raises(InputError):
        mcd_mean_cov(x, h=0.4)
    with pytest.raises(InputError):
        mcd_mean_cov(x[:3])


def test_support_covariance_puts_the_texture_edge_at_the_reference_threshold():
    cov = np.diag([400.0, 9.0, 4.0])  # a wide brightness-like texture axis, two noise-like axes
    s = support_covariance(cov, support=3.0, sigma_ref=8.0, noise_var=4.0)
    # along the texture axis, the point at the support edge (3 texture sigmas) lies just inside distance 8
    # (the noise widens the metric a little), and at 8 where the texture dwarfs the noise
    edge = np.array([3.0 * np.sqrt(400.0 - 4.0), 0.0, 0.0])
    assert 7.5 < np.sqrt(edge @ np.linalg.solve(s, edge)) < 8.0
    wide = support_covariance(np.diag([40000.0, 9.0, 4.0]), support=3.0, sigma_ref=8.0, noise_var=4.0)
    edge = np.array([3.0 * np.sqrt(40000.0 - 4.0), 0.0, 0.0])
    assert np.sqrt(edge @ np.linalg.solve(wide, edge)) == pytest.approx(8.0, rel=0.005)
    # the noise axis keeps its metric
    assert s[2, 2] == pytest.approx(4.0)
    with pytest.raises(InputError):
        support_covariance(cov, support=0.0, sigma_ref=8.0, noise_var=4.0)


def test_ward_learning_defaults_are_unchanged_and_options_tighten_the_floor():
    x, _ = _floor_with_outliers(1500)
    plain = ward_floor_colours(x, T_D=1e9, T_N=10)
    ref_cov = np.cov(x, rowvar=False) + 4.0 * np.eye(3)
    assert len(plain.mean) == 1
    assert np.allclose(plain.mean[0], x.mean(0)) and np.allclose(plain.cov_inv[0], np.linalg.inv(ref_cov))
    robust = ward_floor_colours(x, T_D=1e9, T_N=10, robust_h=0.75, support=3.37, sigma_ref=8.0)
    dark = np.array([[75.0, 80.0, 78.0]])  # the floor at half its brightness: a floor-coloured trouser leg
    assert floor_distance(dark, plain)[0] < 8.0 < floor_distance(dark, robust)[0]
    assert np.median(floor_distance(x[:1500], robust)) < 3.0  # the clean floor stays floor
    with pytest.raises(InputError):
        FloorParams(robust_h=0.3)


@pytest.mark.parametrize("bad", [{"robust_h": 1.5}, {"robust_h": 0.4}, {"support": -1.0}])
def test_ward_learning_refuses_options_out_of_range(bad):
    data, _ = _floor_with_outliers(n_clean=300)
    with pytest.raises(InputError, match="robust_h="):
        ward_floor_colours(data, T_D=2000.0, T_N=10, **bad)
