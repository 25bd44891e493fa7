"""Initial guesses for the board calibration: the generalised focal length and each view's pose.

* :func:`gamma_from_lines` is Mei and Rives' initialisation (ICRA 2007, Section IV): with
  ``xi = 1`` and the image centre known, a pixel ``(x, y)`` (relative to the centre) lifts to the
  direction ``(x, y, gamma / 2 - rho^2 / (2 gamma))``; the corners of one board row lie on a 3D
  line, so their directions lie in one plane through the origin,
  ``n1 x + n2 y + a - b rho^2 = 0`` with ``a = n3 gamma / 2``, ``b = n3 / (2 gamma)``: the null
  vector of a 4-column system gives ``gamma^2 = a / b``. Every row and column of every view gives
  one estimate.
* :func:`pose_from_bearings` is a planar DLT on the unit sphere: a board point ``q = (X, Y, 1)``
  and its bearing ``s`` satisfy ``s x (H q) = 0`` with ``H = lambda [r1 r2 t]``, for any direction
  (also beyond the horizon of a wide mirror, where a pinhole DLT fails).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from probdet.calibration.omni import OmniIntrinsics, lift_to_sphere

__all__ = ["gamma_from_lines", "pose_from_bearings", "PoseGuess", "refine_pose"]


def gamma_from_lines(lines_uv: list[np.ndarray], centre_uv: tuple[float, float]) -> np.ndarray:
    """Mei's generalised-focal-length estimates [px] from image lines of straight board lines.

    Parameters
    ----------
    lines_uv : list of ndarray, each shape (K, 2), K >= 4
        Pixels (u, v) [px] of points on one straight line of the board each.
    centre_uv : (float, float)
        Image centre (principal point guess) [px].

    Returns
    -------
    ndarray, shape (L,)
        One estimate per line that is not radial (a line through the centre images to a line and
        says nothing about gamma) and gives ``gamma^2 > 0``; possibly empty.

    Examples
    --------
    >>> k = OmniIntrinsics(xi=1.0, gamma_x=300.0, gamma_y=300.0, cx=0.0, cy=0.0)
    >>> from probdet.calibration.omni import project_omni
    >>> line = np.column_stack([np.linspace(-1, 1, 7), np.full(7, 0.4), np.full(7, 0.5)])
    >>> np.round(gamma_from_lines([project_omni(k, line)], (0.0, 0.0)), 6)
    array([300.])
    """
    out = []
    c = np.asarray(centre_uv, dtype=float)
    for uv in lines_uv:  # loop over the board's lines (tens), vectorised over their points
        q = np.asarray(uv, dtype=float) - c
        if q.shape[0] < 4:
            continue
        scale = float(np.sqrt(np.mean(np.einsum("ni,ni->n", q, q))))
        if scale <= 0.0:
            continue
        qs = q / scale
        A = np.column_stack([qs, np.ones(len(qs)), -np.einsum("ni,ni->n", qs, qs)])
        _, sv, vt = np.linalg.svd(A, full_matrices=False)
        n1, n2, a, b = vt[-1]
        # radial lines: the plane contains the optical axis, n3 ~ 0, a and b vanish together
        if sv[-1] > 1e-3 * sv[0] or abs(a) + abs(b) < 1e-6 * (abs(n1) + abs(n2)):
            continue
        g2 = a / b if b != 0.0 else -1.0
        if g2 > 0.0:
            out.append(scale * np.sqrt(g2))
    return np.array(out)


@dataclass(frozen=True, slots=True)
class PoseGuess:
    """A board pose: ``p_camera = R p_board + t``.

    Attributes
    ----------
    R : ndarray, shape (3, 3)
        Rotation board -> camera.
    t : ndarray, shape (3,)
        Board origin in the camera frame [board units].
    ok : bool
        False when the DLT was degenerate (the points span no plane, or too few of them).
    """

    R: np.ndarray
    t: np.ndarray
    ok: bool


def _skew(v: np.ndarray) -> np.ndarray:
    """(N, 3, 3) cross-product matrices of (N, 3) vectors."""
    S = np.zeros((v.shape[0], 3, 3))
    S[:, 0, 1], S[:, 0, 2] = -v[:, 2], v[:, 1]
    S[:, 1, 0], S[:, 1, 2] = v[:, 2], -v[:, 0]
    S[:, 2, 0], S[:, 2, 1] = -v[:, 1], v[:, 0]
    return S


def pose_from_bearings(points_board: np.ndarray, bearings: np.ndarray) -> PoseGuess:
    """Pose of a planar board (Z = 0) from unit bearing vectors of its points (planar DLT).

    Parameters
    ----------
    points_board : ndarray, shape (N, 3)
        Board points, third coordinate 0 [board units].
    bearings : ndarray, shape (N, 3)
        Their unit directions in the camera frame (from :func:`lift_to_sphere`).

    Returns
    -------
    PoseGuess
        ``ok`` is False with fewer than 4 finite points or a rank-deficient system.
    """
    good = np.all(np.isfinite(bearings), axis=1)
    P, s = points_board[good, :2], bearings[good]
    if P.shape[0] < 4:
        return PoseGuess(np.eye(3), np.zeros(3), False)
    mean = P.mean(axis=0)
    sc = float(np.sqrt(2.0) / max(np.mean(np.linalg.norm(P - mean, axis=1)), 1e-12))
    T = np.array([[sc, 0.0, -sc * mean[0]], [0.0, sc, -sc * mean[1]], [0.0, 0.0, 1.0]])
    q = np.column_stack([(P - mean) * sc, np.ones(len(P))])
    # s x (H q) = [s]_x (I (x) q^T) vec(H): three rows per point, rank two
    A = np.einsum("nij,nk->nijk", _skew(s), q).reshape(-1, 9)
    _, sv, vt = np.linalg.svd(A, full_matrices=False)
    if sv[-2] < 1e-9 * sv[0]:
        return PoseGuess(np.eye(3), np.zeros(3), False)
    H = vt[-1].reshape(3, 3) @ T
    if np.sum(np.einsum("ni,ni->n", s, np.column_stack([P, np.ones(len(P))]) @ H.T)) < 0.0:
        H = -H  # the points lie along +s, not -s
    lam = 2.0 / (np.linalg.norm(H[:, 0]) + np.linalg.norm(H[:, 1]))
    r1, r2, t = lam * H[:, 0], lam * H[:, 1], lam * H[:, 2]
    U, _, Vt = np.linalg.svd(np.column_stack([r1, r2, np.cross(r1, r2)]))
    R = U @ np.diag([1.0, 1.0, np.linalg.det(U @ Vt)]) @ Vt
    return PoseGuess(R, t, True)


def _rodrigues(w: np.ndarray) -> np.ndarray:
    th = float(np.linalg.norm(w))
    K = _skew(w[None])[0]
    if th < 1e-12:
        return np.eye(3) + K
    return np.eye(3) + np.sin(th) / th * K + (1.0 - np.cos(th)) / (th * th) * (K @ K)


def refine_pose(
    guess: PoseGuess,
    intrinsics: OmniIntrinsics,
    points_board: np.ndarray,
    pixels_uv: np.ndarray,
    *,
    iterations: int = 10,
) -> tuple[PoseGuess, float]:
    """Gauss-Newton on one view's pose with the intrinsics held; returns it and its RMS [px].

    The RMS is per point (Euclidean), NaN when a point falls outside the model's image.
    """
    from probdet.calibration.omni import project_with_jacobians

    th = intrinsics.to_array()
    R, t = guess.R.copy(), guess.t.copy()

    def residual(R: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        p = points_board @ R.T + t
        uv, d_dp, _ = project_with_jacobians(th, p)
        dp = np.concatenate(
            [-np.einsum("ij,njk->nik", R, _skew(points_board)), np.broadcast_to(R, (len(p), 3, 3))], axis=2
        )
        return pixels_uv - uv, np.einsum("nij,njk->nik", d_dp, dp).reshape(-1, 6)

    r, J = residual(R, t)
    cost = float(np.sum(r * r)) if np.all(np.isfinite(r)) else np.inf
    lam = 1e-3
    for _ in range(iterations):  # a few damped Gauss-Newton steps on 6 unknowns
        if not np.isfinite(cost):
            break
        A = J.T @ J
        g = J.T @ r.reshape(-1)
        try:
            d = np.linalg.solve(A + lam * np.diag(np.diag(A) + 1e-12), g)
        except np.linalg.LinAlgError:
            break
        R2 = R @ _rodrigues(d[:3])
        t2 = t + R @ d[3:]
        r2, J2 = residual(R2, t2)
        c2 = float(np.sum(r2 * r2)) if np.all(np.isfinite(r2)) else np.inf
        if c2 < cost:
            R, t, r, J, cost, lam = R2, t2, r2, J2, c2, lam * 0.3
        else:
            lam *= 10.0
    rms = float(np.sqrt(cost / len(points_board))) if np.isfinite(cost) else float("nan")
    return PoseGuess(R, t, guess.ok), rms


def initial_poses(
    intrinsics: OmniIntrinsics, views_board: list[np.ndarray], views_uv: list[np.ndarray]
) -> list[PoseGuess]:
    """DLT pose of every view through ``intrinsics`` (loop over views, vectorised over points)."""
    return [pose_from_bearings(P, lift_to_sphere(intrinsics, uv)) for P, uv in zip(views_board, views_uv, strict=True)]
