"""Cells of the friendliness space map: FORMATS.md geometry at the edges, spreading masses."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy import integrate, stats

from probdet.errors import InputError
from probdet.partner.map_cells import Cells

CELLS = Cells.default()


def test_default_cells_are_the_papers():
    assert CELLS.shape == (4, 24)
    assert CELLS.band_names == ("intimate", "personal", "social", "public")
    assert_allclose(CELLS.band_edges_m, [0.0, 0.5, 1.2, 3.6, 5.0])
    # sector k centred on 15 k degrees, k = -12 .. 11
    assert_allclose(CELLS.sector_centres_deg, 15.0 * np.arange(-12, 12))


@pytest.mark.parametrize(
    ("deg", "k"),
    [
        (0.0, 0),
        (7.4999, 0),
        (7.5, 1),
        (-7.5, 0),
        (-7.5001, -1),
        (22.5, 2),
        (172.4999, 11),
        (172.5, -12),
        (179.999, -12),
        (-180.0, -12),
        (-172.5, -11),
        (-172.5001, -12),
        (90.0, 6),
        (-90.0, -6),
    ],
)
def test_sector_edges_are_half_open(deg, k):
    j = int(CELLS.sector_of(np.deg2rad(np.array([deg])))[0])
    assert j - 12 == k


@pytest.mark.parametrize(
    ("r", "band"),
    [
        (0.0, 0),
        (0.4999, 0),
        (0.5, 1),
        (1.1999, 1),
        (1.2, 2),
        (3.5999, 2),
        (3.6, 3),
        (4.9999, 3),
        (5.0, 3),  # the outermost band includes its far limit
        (5.0001, -1),
        (-0.01, -1),
        (np.nan, -1),
    ],
)
def test_band_edges_are_half_open_except_the_outermost(r, band):
    assert int(CELLS.band_of(np.array([r]))[0]) == band


def test_cell_of_shapes_and_outside():
    b, s = CELLS.cell_of(np.deg2rad(np.array([[30.0, 0.0], [np.nan, 10.0]])), np.array([[0.8, 6.0], [1.0, 2.0]]))
    assert b.shape == s.shape == (2, 2)
    assert (b[0, 0], s[0, 0]) == (1, 14)
    assert (b[0, 1], s[0, 1]) == (-1, -1)  # beyond 5 m
    assert (b[1, 0], s[1, 0]) == (-1, -1)  # no bearing
    assert (b[1, 1], s[1, 1]) == (2, 13)


def test_sector_index_of_centre_accepts_only_centres():
    j = CELLS.sector_index_of_centre(np.array([-180.0, 180.0, 165.0, 15.0, 14.9, 7.5, 200.0]))
    assert j.tolist() == [0, 0, 23, 13, -1, -1, -1]


def test_sector_mass_matches_numerical_integration_across_the_wrap():
    mu, sig = np.deg2rad(178.0), np.deg2rad(6.0)
    m = CELLS.sector_mass(np.array([mu]), sig)[0]
    assert_allclose(m.sum(), 1.0, atol=1e-12)
    # sector k = -12 covers [172.5, 187.5) deg: integrate the Gaussian over it directly
    lo, hi = np.deg2rad(172.5), np.deg2rad(187.5)
    ref = integrate.quad(lambda x: stats.norm.pdf(x, mu, sig), lo, hi)[0]
    assert_allclose(m[0], ref, atol=1e-9)
    ref11 = stats.norm.cdf(np.deg2rad(172.5), mu, sig) - stats.norm.cdf(np.deg2rad(157.5), mu, sig)
    assert_allclose(m[23], ref11, atol=1e-9)


def test_band_mass_and_coverage():
    m = CELLS.band_mass(np.array([1.0]), 0.1)[0]
    assert_allclose(m[1], stats.norm.cdf(1.2, 1.0, 0.1) - stats.norm.cdf(0.5, 1.0, 0.1), atol=1e-12)
    assert m.sum() <= 1.0 + 1e-12
    # area fractions inside 3 m: intimate and personal fully, social (3^2 - 1.2^2) / (3.6^2 - 1.2^2)
    assert_allclose(CELLS.band_coverage(3.0), [1.0, 1.0, (9 - 1.44) / (12.96 - 1.44), 0.0], atol=1e-12)
    assert_allclose(CELLS.band_radial_coverage(4.5), [1.0, 1.0, 1.0, 0.9 / 1.4], atol=1e-12)


def test_custom_cells_from_interaction_yaml_fields():
    c = Cells.from_spec({"near": [0.0, 1.0], "far": [1.0, 3.0]}, 30)
    assert c.shape == (2, 12)
    assert_allclose(c.sector_centres_deg[[0, 6]], [-180.0, 0.0])
    assert c.to_spec() == {"bands_m": {"near": [0.0, 1.0], "far": [1.0, 3.0]}, "sector_deg": 30.0}


def test_bands_may_come_in_any_order():
    # a YAML writer that sorts keys puts 'public' before 'social': the bands are ordered by distance
    alphabetical = {"intimate": [0.0, 0.5], "personal": [0.5, 1.2], "public": [3.6, 5.0], "social": [1.2, 3.6]}
    assert Cells.from_spec(alphabetical, 15) == CELLS
    assert Cells.from_spec({"far": [1.0, 3.0], "near": [0.0, 1.0]}, 30).band_names == ("near", "far")


@pytest.mark.parametrize(
    ("bands", "sector", "match"),
    [
        ({"a": [0.0, 1.0], "b": [1.5, 2.0]}, 15, "must touch"),
        ({"b": [1.5, 2.0], "a": [0.0, 1.0]}, 15, r"starts at 1.5 m but the next nearer band \(a\) ends at 1.0 m"),
        ({"a": [0.0, 1.0], "b": [0.5, 2.0]}, 15, "must touch"),
        ({"a": [0.0, 1.0], "b": [1.0, 0.5]}, 15, "strictly increasing"),
        ({"a": [0.0, "x"]}, 15, r"\[lo, hi\]"),
        (None, 14, "even integer"),
        (None, 0, r"\(0, 180\]"),
    ],
)
def test_bad_cell_specs_are_refused(bands, sector, match):
    with pytest.raises(InputError, match=match):
        Cells.from_spec(bands, sector)
