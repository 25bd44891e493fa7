import numpy as np

from probdet.mat2 import det2, eigh2, inv2, mahalanobis2, outer2, sandwich2, sandwich2_t


def _spd(rng, n):
    A = rng.normal(size=(n, 2, 2))
    return A @ A.transpose(0, 2, 1) + 0.1 * np.eye(2)


def test_closed_forms_match_numpy(rng):
    A = rng.normal(size=(50, 2, 2))
    S = _spd(rng, 50)
    x = rng.normal(size=(50, 2))
    np.testing.assert_allclose(det2(A), np.linalg.det(A), rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(inv2(A), np.linalg.inv(A), rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(sandwich2(A, S), A @ S @ A.transpose(0, 2, 1), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(sandwich2(A, S[0]), A @ S[0] @ A.transpose(0, 2, 1), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(sandwich2_t(A), A @ A.transpose(0, 2, 1), rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(outer2(x), x[:, :, None] * x[:, None, :], rtol=1e-12)
    want = np.einsum("ni,ni->n", x, np.linalg.solve(S, x[..., None])[..., 0])
    np.testing.assert_allclose(mahalanobis2(S, x), want, rtol=1e-10)
    # broadcast over a grid of (point, donor) pairs
    np.testing.assert_allclose(
        mahalanobis2(S[:, None], x[:, None].repeat(3, 1)), want[:, None].repeat(3, 1), rtol=1e-10
    )


def test_eigh2_matches_numpy_up_to_sign(rng):
    S = _spd(rng, 200)
    S[0] = np.diag([3.0, 1.0])  # already diagonal, larger first
    S[1] = 2.0 * np.eye(2)  # isotropic: any basis
    lam, vec = eigh2(S)
    lam_np = np.linalg.eigvalsh(S)
    np.testing.assert_allclose(lam, lam_np, rtol=1e-10, atol=1e-12)
    # S v = lambda v for both columns, and the columns are orthonormal
    np.testing.assert_allclose(S @ vec, vec * lam[:, None, :], atol=1e-9)
    np.testing.assert_allclose(vec.transpose(0, 2, 1) @ vec, np.tile(np.eye(2), (200, 1, 1)), atol=1e-12)
