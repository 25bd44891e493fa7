"""The joint Levenberg-Marquardt of the board calibration in GTSAM: one factor per view."""

from __future__ import annotations

import numpy as np

from probdet.calibration.board_init import PoseGuess, _skew
from probdet.calibration.board_types import BoardModel, BoardOptions, BoardView
from probdet.calibration.omni import OmniIntrinsics, project_with_jacobians
from probdet.errors import InputError

__all__: list[str] = []  # internal: probdet.calibration.board.calibrate_board is the public entry

_NOT_IMAGED_PX = 1.0e4  # residual of a point the model cannot image (an LM step there is refused)


def _pose_jacobian(R: np.ndarray, P: np.ndarray) -> np.ndarray:
    """d p_camera / d (omega, v) of GTSAM's Pose3 retract, (N, 3, 6): ``[-R [p]_x | R]``."""
    return np.concatenate([-np.einsum("ij,njk->nik", R, _skew(P)), np.broadcast_to(R, (P.shape[0], 3, 3))], axis=2)


def _residuals(
    theta: np.ndarray, R: np.ndarray, t: np.ndarray, view: BoardView, E: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray | None, np.ndarray | None]:
    """Observed minus projected (N, 2); with E, d residual / d pose (2N, 6) and / d z (2N, k)."""
    p = view.points_board @ R.T + t
    uv, d_dp, J = project_with_jacobians(theta, p)
    bad = ~np.all(np.isfinite(uv), axis=1)
    res = view.pixels_uv - uv
    res[bad] = _NOT_IMAGED_PX
    if E is None:
        return res, None, None
    Hp = -np.einsum("nij,njk->nik", d_dp, _pose_jacobian(R, view.points_board))
    Hk = -np.einsum("nij,jk->nik", J, E)
    Hp[bad] = 0.0
    Hk[bad] = 0.0
    return res, Hp.reshape(-1, 6), Hk.reshape(-1, E.shape[1])


def _solve(
    views: list[BoardView], poses: list[PoseGuess], k0: OmniIntrinsics, model: BoardModel, options: BoardOptions
):
    """Joint Levenberg-Marquardt; returns theta (9,), poses, residuals, free covariance, iterations."""
    import gtsam  # a heavy import, needed only here

    E = model.embedding()
    theta0 = k0.to_array()
    z0 = np.linalg.lstsq(E, theta0, rcond=None)[0]
    base = theta0 - E @ z0  # the fixed part
    kkey = gtsam.symbol("k", 0)
    pkeys = [gtsam.symbol("x", i) for i in range(len(views))]

    def make_error(view: BoardView, pkey: int):
        def error(this: gtsam.CustomFactor, values: gtsam.Values, H: list[np.ndarray] | None) -> np.ndarray:
            pose = values.atPose3(pkey)
            theta = base + E @ values.atVector(kkey)
            res, Hp, Hk = _residuals(
                theta, pose.rotation().matrix(), pose.translation(), view, None if H is None else E
            )
            if H is not None:
                H[0], H[1] = Hp, Hk
            return res.reshape(-1)

        return error

    graph = gtsam.NonlinearFactorGraph()
    values = gtsam.Values()
    for view, pkey, pose in zip(views, pkeys, poses, strict=True):
        noise = gtsam.noiseModel.Isotropic.Sigma(2 * view.pixels_uv.shape[0], 1.0)
        graph.add(gtsam.CustomFactor(noise, [pkey, kkey], make_error(view, pkey)))
        values.insert(pkey, gtsam.Pose3(gtsam.Rot3(pose.R), pose.t))
    values.insert(kkey, z0)
    params = gtsam.LevenbergMarquardtParams()
    params.setMaxIterations(options.max_iterations)
    params.setRelativeErrorTol(1e-12)
    params.setAbsoluteErrorTol(1e-12)
    params.setDiagonalDamping(True)
    optimizer = gtsam.LevenbergMarquardtOptimizer(graph, values, params)
    solution = optimizer.optimize()
    try:
        marginals = gtsam.Marginals(graph, solution)
        cov_z = np.asarray(marginals.marginalCovariance(kkey), dtype=float)
    except RuntimeError as exc:  # indeterminant system: too few views, or a degenerate set
        raise InputError(
            f"the views do not determine the camera ({exc}); add views that tilt the board and fill the image"
        ) from None
    theta = base + E @ solution.atVector(kkey)
    fitted, residuals = [], []
    for view, pkey in zip(views, pkeys, strict=True):
        pose = solution.atPose3(pkey)
        R, t = pose.rotation().matrix(), pose.translation()
        fitted.append(PoseGuess(R, t, True))
        residuals.append(_residuals(theta, R, t, view, None)[0])
    return theta, fitted, residuals, E @ cov_z @ E.T, int(optimizer.iterations())
