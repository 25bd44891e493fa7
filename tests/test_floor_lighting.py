"""The floor under other light (probdet/floor/lighting.py): synthetic shadows, highlights and object bases."""

from __future__ import annotations

import numpy as np
import pytest

from probdet.errors import InputError
from probdet.floor import (
    FloorDistanceTable,
    FloorLight,
    floor_distance,
    lit_floor_distance,
    scan_boundary,
    ward_floor_colours,
)
from probdet.floor.boundary import RayGrid

SIGMA = 8.0  # the probabilistic detector's start threshold of eq. 9
LIGHT = FloorLight(lit_floor=True)
FLOOR_BGR = np.array([118.0, 132.0, 156.0])  # a warm beige floor


def _floor(rng: np.random.Generator, n: int = 3000) -> np.ndarray:
    """Lit floor pixels: a texture that scales with the light (3 %) plus sensor noise (2 grey levels)."""
    texture = FLOOR_BGR * (1.0 + 0.03 * rng.standard_normal((n, 1)))
    return texture + rng.normal(0.0, 2.0, (n, 3))


def _shade(rng: np.random.Generator, pixels: np.ndarray, factor: float) -> np.ndarray:
    """The same floor with its light scaled by ``factor``; the sensor adds its noise afresh."""
    return pixels * factor + rng.normal(0.0, 2.0, pixels.shape)


@pytest.fixture(scope="module")
def learned():
    rng = np.random.default_rng(19)
    return ward_floor_colours(_floor(rng), T_D=18000.0, T_N=10)


def _boundary_rate(distance: np.ndarray) -> float:
    """Share of the samples that start a run of three non-floor samples (the scan's p = 3): a boundary."""
    nf = distance >= SIGMA
    return float(np.mean(nf[:-2] & nf[1:-1] & nf[2:]))


def _lit(pixels: np.ndarray, colours, light: FloorLight = LIGHT) -> np.ndarray:
    return lit_floor_distance(pixels, colours, light, sigma_start=SIGMA)


def test_shadow_of_ambient_light_only_stays_floor(learned):
    rng = np.random.default_rng(1)
    ambient, diffuse, lz = 0.6, 0.4, 0.9  # the floor in a full shadow keeps only the ambient light
    factor = ambient / (ambient + diffuse * lz)
    shadow = np.clip(_shade(rng, _floor(rng), factor), 0, 255)
    assert _boundary_rate(floor_distance(shadow, learned)) > 0.9  # eq. 9 reads a boundary
    assert _boundary_rate(_lit(shadow, learned)) < 0.01


def test_white_highlight_stays_floor(learned):
    rng = np.random.default_rng(2)
    for added in (25.0, 60.0, 90.0):  # grey levels of the lamp's white, below saturation
        lit = np.clip(_floor(rng) + added, 0, 255)
        assert _boundary_rate(_lit(lit, learned)) < 0.01, added
    assert _boundary_rate(floor_distance(lit, learned)) > 0.9  # eq. 9 reads the strongest as a boundary


def test_clipped_highlight_stays_floor(learned):
    # a lamp's highlight bright enough that the sensor clips the floor's brightest channel, then every channel
    rng = np.random.default_rng(12)
    no_clip = FloorLight(lit_floor=True, saturation_level=256.0)
    for added in (110.0, 125.0, 180.0):  # red clipped; red and green; all three
        lit = np.clip(_floor(rng) + added, 0, 255)
        assert np.mean(lit >= 254.0) > 0.25, added
        assert _boundary_rate(_lit(lit, learned)) < 0.01, added
    assert _boundary_rate(_lit(lit, learned, no_clip)) > 0.9  # taken at face value, white is not this floor's colour


def test_clipped_colour_of_another_chromaticity_is_not_floor(learned):
    # clipped in red and green but dark in blue: no white added to the beige floor gives that
    rng = np.random.default_rng(13)
    base = np.clip(np.array([60.0, 255.0, 255.0]) + rng.normal(0.0, 2.0, (500, 3)), 0, 255)
    base[:, 1:] = 255.0
    assert np.mean(_lit(base, learned) >= SIGMA) > 0.99


def test_clipped_channels_only_bring_a_colour_nearer(learned):
    rng = np.random.default_rng(14)
    pixels = rng.uniform(0, 255, (5000, 3))
    pixels[rng.uniform(size=pixels.shape) < 0.4] = 255.0
    no_clip = FloorLight(lit_floor=True, saturation_level=256.0)
    assert np.all(_lit(pixels, learned) <= _lit(pixels, learned, no_clip) + 1e-4)
    unclipped = ~np.any(pixels >= LIGHT.saturation_level, axis=1)
    np.testing.assert_array_equal(_lit(pixels[unclipped], learned), _lit(pixels[unclipped], learned, no_clip))


def test_clipped_fit_matches_a_general_optimiser(learned):
    # the face enumeration against scipy's bounded quasi-Newton on (a, w, z of each clipped channel)
    from scipy.optimize import minimize

    from probdet.floor.lighting import _fit_highlight_clipped

    rng = np.random.default_rng(15)
    pixels = rng.uniform(120, 255, (30, 3))
    pixels[rng.uniform(size=pixels.shape) < 0.5] = 255.0
    pixels[np.all(pixels < 254.0, axis=1), 2] = 255.0
    lo, hi, level = LIGHT.highlight_shade_min, LIGHT.light_max, LIGHT.saturation_level
    mu, Q = learned.mean[0], learned.cov_inv[0]
    got = _fit_highlight_clipped(pixels, learned.mean, learned.cov_inv, lo, hi, level)[:, 0]
    for x, g in zip(pixels, got, strict=True):
        clipped = np.flatnonzero(x >= level)

        def f(theta, x=x, clipped=clipped):
            y = x.copy()
            y[clipped] = theta[2:]
            r = y - theta[0] * mu - theta[1]
            return float(r @ Q @ r)

        best = np.inf
        for a0, w0 in ((lo, 0.0), (hi, 50.0), (1.0, 150.0)):
            start = np.concatenate([[a0, w0], np.full(clipped.size, 260.0)])
            bounds = [(lo, hi), (0.0, None)] + [(level, None)] * clipped.size
            res = minimize(f, start, bounds=bounds, method="L-BFGS-B", options={"ftol": 1e-14, "gtol": 1e-10})
            best = min(best, res.fun)
        assert g <= best + 1e-6 * max(1.0, best)  # the enumeration finds the optimum: never worse
        assert g == pytest.approx(best, rel=1e-4, abs=1e-4)


def test_clipped_flags_read_each_channel_of_the_packed_samples():
    from probdet.floor import clipped_samples

    bgr = np.array([[[10, 20, 30], [254, 255, 0], [0, 255, 255], [254, 0, 254], [253, 255, 255], [254, 254, 255]]])
    packed = np.concatenate([bgr, np.zeros((1, 6, 1))], axis=2).astype(np.uint8).view("<u4")[..., 0]
    assert clipped_samples(packed, 254.0).tolist() == [[False, False, False, False, False, True]]
    assert clipped_samples(packed, 253.0).tolist() == [[False, False, False, False, True, True]]
    assert not clipped_samples(packed, 256.0).any()


_TABLES: dict = {}  # (floor colours, light) -> lit-floor table: one build (about a second) for each


def _ray_of(pixels: np.ndarray, learned, light: FloorLight = LIGHT) -> int:
    """Boundary sample of one ray of BGR ``pixels`` (S, 3) through the lit-floor table and the clipped-run rule."""
    from probdet.floor import clipped_samples, clipped_within_floor

    key = (learned.mean.tobytes(), learned.cov_inv.tobytes(), light)
    if key not in _TABLES:
        _TABLES[key] = FloorDistanceTable.build(learned, d_max=2 * SIGMA, distance=lambda c, fc: _lit(c, fc, light))
    table = _TABLES[key]
    px = pixels.astype(np.uint8)[None]
    packed = np.concatenate([px, np.zeros(px.shape[:2] + (1,), np.uint8)], axis=2).view("<u4")[..., 0]
    codes = table.code_lookup_packed(packed)
    thresholds = table.threshold_codes(np.array([SIGMA]))
    codes = clipped_within_floor(codes, clipped_samples(packed, light.saturation_level), thresholds)
    nf = codes[0] >= thresholds[0]
    runs = np.flatnonzero(nf[:-2] & nf[1:-1] & nf[2:])
    return int(runs[0]) if runs.size else -1


def test_a_clipped_highlight_on_the_floor_is_passed_a_clipped_wall_is_not(learned):
    rng = np.random.default_rng(16)
    ray = np.clip(_floor(rng, 90), 0, 255)
    ray[60:] = np.clip(np.array([70.0, 60.0, 40.0]) + rng.normal(0.0, 2.0, (30, 3)), 0, 255)  # the wall's base
    ray[20:35] = 255.0  # a lamp's reflection, clipped in every channel, floor beyond it
    assert _ray_of(ray, learned) == 60
    assert _ray_of(ray, learned, FloorLight(lit_floor=True, saturation_level=256.0)) == 20  # at face value
    wall = ray.copy()
    wall[60:] = 255.0  # a white wall the light clips: nothing but clipped samples to the end of the ray
    assert _ray_of(wall, learned) == 60
    base = ray.copy()
    base[45:60] = 255.0  # a clipped run that meets the base of the wall: not known to be floor
    assert _ray_of(base, learned) == 45
    # a floor whose brightest channel the sensor clips everywhere, learnt so: each sample keeps two channels of
    # colour, so no run of colourless samples, and the floor stays floor
    bright_floor = _floor(rng)
    bright_floor[:, 2] = 255.0
    bright = ray.copy()
    bright[:60] = bright_floor[:60]
    assert _ray_of(bright, ward_floor_colours(bright_floor, T_D=18000.0, T_N=10)) == 60


def test_darker_grey_base_of_another_chromaticity_is_not_floor(learned):
    rng = np.random.default_rng(3)
    for grey in (70.0, 85.0, 100.0):  # neutral grey, darker than the beige floor and within 60 levels of it
        base = np.clip(grey + rng.normal(0.0, 2.0, (2000, 3)), 0, 255)
        assert np.mean(_lit(base, learned) >= SIGMA) > 0.99, grey


def test_floor_coloured_base_darker_than_any_shadow_is_not_floor(learned):
    rng = np.random.default_rng(4)
    base = np.clip(_shade(rng, _floor(rng), 0.6 * LIGHT.shade_min), 0, 255)
    assert np.mean(_lit(base, learned) >= SIGMA) > 0.99


def test_dark_pixel_is_no_highlight(learned):
    # light is only added: a floor colour darkened in one channel is not the floor plus white
    pixel = FLOOR_BGR + np.array([40.0, 40.0, -30.0])
    no_shade = FloorLight(lit_floor=True, shade_min=0.95, light_max=1.05, highlight_shade_min=0.95)
    assert _lit(pixel, learned, no_shade) >= SIGMA
    assert _lit(FLOOR_BGR + 40.0, learned, no_shade) < 1.0


def test_never_farther_than_eq9(learned):
    rng = np.random.default_rng(5)
    pixels = rng.uniform(0, 255, (20000, 3))
    assert np.all(_lit(pixels, learned) <= floor_distance(pixels, learned) + 1e-3)


def test_matches_an_independent_computation(learned):
    # shade: Horprasert's alpha in Sigma's metric, clipped, the residual in the shaded covariance
    # a^2 (Sigma - n^2 I) + n^2 I (inverted per pixel); highlight: a fine grid over (alpha, w)
    rng = np.random.default_rng(6)
    pixels = rng.uniform(0, 255, (300, 3))
    light = LIGHT
    mu, ci = learned.mean[0], learned.cov_inv[0]
    n2 = light.noise_sigma**2
    a = np.clip((pixels @ ci @ mu) / (mu @ ci @ mu), light.shade_min, light.light_max)
    cov_a = a[:, None, None] ** 2 * (np.linalg.inv(ci) - n2 * np.eye(3)) + n2 * np.eye(3)
    r = pixels - a[:, None] * mu
    d2_shade = np.einsum("ni,nij,nj->n", r, np.linalg.inv(cov_a), r)
    ah = np.linspace(light.highlight_shade_min, light.light_max, 111)
    w = np.linspace(0.0, 300.0, 601)
    pred = ah[:, None, None] * mu + w[None, :, None]  # (A, W, 3)
    hl = (pixels[:, None, None, :] - pred[None]).reshape(len(pixels), -1, 3)
    d2_hl = np.einsum("nai,ij,naj->na", hl, ci, hl).min(axis=1)
    chroma = np.sqrt(np.minimum(d2_shade, d2_hl)) * SIGMA / light.chroma_sigma
    expected = np.minimum(floor_distance(pixels, learned), chroma)
    got = _lit(pixels, learned)
    assert len(learned.mean) == 1
    assert np.all(got <= expected + 1e-3)  # the closed-form highlight fit is the optimum: never worse than the grid
    np.testing.assert_allclose(got, expected, rtol=0.03, atol=0.05)


def test_scan_through_a_shadow_finds_the_object_behind_it(learned):
    # one ray: floor, a shadow from sample 20, the object's base from sample 50
    rng = np.random.default_rng(7)
    ray = np.clip(_floor(rng, 80), 0, 255)
    ray[20:50] = np.clip(_shade(rng, ray[20:50], 0.6), 0, 255)
    ray[50:] = np.clip(80.0 + rng.normal(0.0, 2.0, (30, 3)), 0, 255)
    grid = RayGrid(
        angle_rad=np.zeros(1),
        radius_px=np.arange(80.0),
        map_u=np.zeros((1, 80), np.float32),
        map_v=np.zeros((1, 80), np.float32),
        centre_uv=(0.0, 0.0),
        direction=np.array([[1.0, 0.0]]),
    )
    plain = FloorDistanceTable.build(learned, d_max=2 * SIGMA)
    lit = FloorDistanceTable.build(learned, d_max=2 * SIGMA, distance=lambda c, fc: _lit(c, fc))
    px = ray.astype(np.uint8)[None]
    b_plain = scan_boundary(plain.lookup(px), SIGMA, grid, p=3)
    b_lit = scan_boundary(lit.lookup(px), SIGMA, grid, p=3)
    assert b_plain.radius_px[0] == 20.0
    assert b_lit.radius_px[0] == 50.0


def test_bad_bands_are_refused():
    with pytest.raises(InputError):
        FloorLight(shade_min=1.2)
    with pytest.raises(InputError):
        FloorLight(shade_min=0.5, highlight_shade_min=0.3)
    with pytest.raises(InputError):
        FloorLight(chroma_sigma=0.0)
    with pytest.raises(InputError):
        FloorLight(saturation_level=100.0)


def test_front_end_keeps_eq9_unless_lit_floor_is_on(camera):
    from probdet.detectors.frontend import FrontEnd
    from probdet.floor import FloorParams

    class Free:
        x, y = (0.3, 0.8), (-0.3, 0.3)

    rng = np.random.default_rng(8)
    h, w = int(2 * camera.cy + 1), int(2 * camera.cx + 1)
    image = np.clip(FLOOR_BGR + rng.normal(0.0, 2.0, (h, w, 3)), 0, 255).astype(np.uint8)
    tables = {}
    for name, light in (("none", None), ("off", FloorLight()), ("on", LIGHT)):
        fe = FrontEnd(camera, FloorParams(), Free, history=2, max_sigma=SIGMA, light=light)
        fe.learn(image)
        tables[name] = fe.table
    np.testing.assert_array_equal(tables["off"].codes, tables["none"].codes)  # the default is eq. 9 exactly
    shadow = np.clip(FLOOR_BGR * 0.7, 0, 255).astype(np.uint8)[None]
    assert tables["none"].lookup(shadow)[0] >= SIGMA > tables["on"].lookup(shadow)[0]


def test_eq9_part_is_the_floor_models_own_distance(learned):
    # where no lit colour is near (a chromaticity band far below any colour's), the lit distance is
    # eq. 9's, and it is floor_distance's own: one computation of eq. 9, to the last bit
    rng = np.random.default_rng(7)
    two = ward_floor_colours(np.vstack([_floor(rng), _floor(rng)[:, ::-1]]), T_D=18000.0, T_N=10)
    assert len(two.mean) >= 2
    no_light = FloorLight(lit_floor=True, chroma_sigma=1e-9)
    for colours in (learned, two):
        pixels = rng.uniform(0, 255, (4, 500, 3))
        np.testing.assert_allclose(_lit(pixels, colours, no_light), floor_distance(pixels, colours), rtol=1e-12, atol=0)
