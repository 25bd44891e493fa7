import cv2
import numpy as np
import pytest

from probdet.errors import InputError
from probdet.tracking import LKParams, aperture, lk_covariance, track_points, window_tensor


def _reference_tensor(gray, uv, window_px):
    """Loop over points and window pixels, coordinates clamped to the image (edge replicate)."""
    h, w = gray.shape
    half = window_px // 2
    g = gray.astype(float)
    out = []
    for u, v in np.rint(np.nan_to_num(uv)).astype(int):
        u, v = min(max(u, 0), w - 1), min(max(v, 0), h - 1)
        G = np.zeros(3)
        for dv in range(-half, half + 1):
            for du in range(-half, half + 1):

                def at(a, b):
                    return g[min(max(b, 0), h - 1), min(max(a, 0), w - 1)]

                ix = 0.5 * (at(u + du + 1, v + dv) - at(u + du - 1, v + dv))
                iy = 0.5 * (at(u + du, v + dv + 1) - at(u + du, v + dv - 1))
                G += (ix * ix, ix * iy, iy * iy)
        out.append(G)
    return np.array(out).reshape(-1, 3)


def test_window_tensor_matches_a_loop_also_at_the_edges(rng):
    gray = rng.integers(0, 256, size=(40, 50)).astype(np.uint8)
    uv = np.array([[25.0, 20.0], [0.0, 0.0], [49.4, 39.6], [3.0, 37.0], [np.nan, 5.0], [60.0, -4.0]])
    np.testing.assert_allclose(window_tensor(gray, uv, 7), _reference_tensor(gray, uv, 7), rtol=1e-6)
    assert window_tensor(gray, np.zeros((0, 2)), 7).shape == (0, 3)


def test_aperture_of_an_edge_and_of_a_corner():
    v, u = np.mgrid[0:40, 0:40]
    edge = np.where(u < 20, 40, 200).astype(np.uint8)  # a vertical edge: motion along v is unseen
    corner = np.where((u < 20) ^ (v < 20), 40, 200).astype(np.uint8)
    weak, edginess = aperture(window_tensor(edge, np.array([[20.0, 20.0]]), 9))
    assert abs(abs(weak[0, 1]) - 1.0) < 1e-9 and edginess[0] > 0.999
    _, edginess = aperture(window_tensor(corner, np.array([[20.0, 20.0]]), 9))
    assert edginess[0] < 0.05


def test_lk_covariance_scales_the_weak_direction(rng):
    A = rng.normal(size=(20, 2, 2))
    G = A @ A.transpose(0, 2, 1) + 0.01 * np.eye(2)
    tensor = np.stack([G[:, 0, 0], G[:, 0, 1], G[:, 1, 1]], axis=1)
    for power in (0.0, 1.0, 2.0):
        cov = lk_covariance(tensor, pixel_sigma=0.3, aperture_power=power)
        lam, vec = np.linalg.eigh(G)
        scale = (lam[:, 1:2] / lam) ** power
        want = 0.09 * np.einsum("nik,nk,njk->nij", vec, scale, vec)
        np.testing.assert_allclose(cov, want, rtol=1e-8, atol=1e-12)


def test_lk_covariance_inflation_is_capped():
    # a perfect straight edge: the weak direction would be inflated by 1e12 at power 2
    cov = lk_covariance(np.array([[5.0, 0.0, 0.0]]), pixel_sigma=1.0, aperture_power=2.0)
    np.testing.assert_allclose(cov[0], np.diag([1.0, 1e6]), rtol=1e-9)
    assert np.linalg.cond(cov[0]) <= 1e6 * (1 + 1e-9)


def _blobs(rng):
    """A 204x264 image of blurred 6-px blobs: texture Lucas-Kanade tracks well."""
    tex = rng.normal(128, 40, (34, 44))
    return cv2.GaussianBlur(np.clip(np.kron(tex, np.ones((6, 6))), 0, 255).astype(np.uint8), (0, 0), 1.5)


def test_a_guess_lets_a_flat_pyramid_follow_a_large_motion(rng):
    big = _blobs(rng)
    a, b = big[20:180, 20:240], big[14:174, 29:249]  # content at a(u, v) is at b(u - 9, v + 6)
    pts = np.array([[60.0, 60.0], [110.0, 80.0], [150.0, 100.0]])
    true = pts + [-9.0, 6.0]  # beyond a 15-px window's reach without a pyramid
    flat = LKParams(levels=0, fb_max_px=0.5)
    guessed = track_points(a, b, pts, flat, guess_uv=true + 0.4)
    assert guessed.valid.all()
    np.testing.assert_allclose(guessed.pixels_uv, true, atol=0.1)
    blind = track_points(a, b, pts, flat)
    assert not np.allclose(np.where(blind.valid[:, None], blind.pixels_uv, 0.0), true, atol=0.5)
    with pytest.raises(InputError):
        track_points(a, b, pts, flat, guess_uv=np.zeros((2, 2)))


def test_a_local_backward_check_agrees_with_the_full_one_on_good_tracks(rng):
    big = _blobs(rng)
    a, b = big[20:180, 20:240], big[22:182, 17:237]  # a shift of (-3, +2) px
    pts = rng.uniform(30, 130, (20, 2))
    full = track_points(a, b, pts, LKParams())
    local = track_points(a, b, pts, LKParams(fb_levels=1))
    np.testing.assert_array_equal(local.valid, full.valid)
    np.testing.assert_allclose(local.pixels_uv, full.pixels_uv)  # the forward pass is the same
    assert np.nanmax(local.fb_error_px) < 0.1 and np.nanmax(full.fb_error_px) < 0.1
    with pytest.raises(InputError, match="fb_levels"):
        LKParams(fb_levels=-2)
