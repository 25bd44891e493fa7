"""Checkerboard calibration of a central catadioptric camera (unified model), ours.

The paper calibrates from cross-stripes on the floor (eq. 11, :mod:`probdet.calibration`); a robot
builder without a painted floor has a checkerboard. :func:`calibrate_board` fits the unified
model of :mod:`probdet.calibration.omni` (xi, gamma_x, gamma_y, cx, cy and optional distortion
k1, k2, p1, p2) and every view's board pose jointly:

1. **initialise** (:mod:`probdet.calibration.board_init`): principal point at the image centre,
   ``xi = 1``, gamma from Mei's line-image estimates (every board row and column of every view):
   of their quantiles (and, if none fits, a generic grid) the one whose planar DLT poses fit a
   sample of up to 8 views best (25th percentile of their RMS) wins; each view's pose is then
   refined alone (Gauss-Newton) with those intrinsics. A view whose DLT is degenerate, or whose
   refined pose still misses by 20 px and 10 times the best view, is rejected with that reason;
2. **optimise** in GTSAM (:mod:`probdet.calibration.board_lm`): a ``gtsam.Pose3`` per view and
   one vector key for the free intrinsics,
   one ``gtsam.CustomFactor`` per view holding its 2N residuals with analytic Jacobians,
   Levenberg-Marquardt; parameter standard deviations from ``gtsam.Marginals``, scaled by the
   pixel noise estimated from the residuals;
3. **reject and refit**: a view whose RMS exceeds ``reject_factor`` times the median view RMS (and
   ``reject_min_px``) is set aside with its RMS as the reason, and the rest is refitted, until no
   view is rejected. A bad view never aborts the calibration (OpenCV omnidir's known failure); a
   calibration refuses only when fewer than ``min_views`` views remain, naming them all.

RMS values are per point (Euclidean pixel distance), OpenCV omnidir's convention.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

import numpy as np

from probdet.calibration.board_checks import board_condition, check_views
from probdet.calibration.board_init import PoseGuess, gamma_from_lines, initial_poses, refine_pose
from probdet.calibration.board_lm import _solve
from probdet.calibration.board_types import BoardModel, BoardOptions, BoardView, Distortion, Focal
from probdet.calibration.omni import INTRINSIC_NAMES, OmniIntrinsics
from probdet.calibration.result import MAX_CONDITION
from probdet.errors import InputError

__all__ = [
    "BoardView",
    "BoardModel",
    "BoardOptions",
    "ViewFit",
    "RejectedView",
    "BoardCalibration",
    "calibrate_board",
    "Distortion",
    "Focal",
]

_DEFAULT_MODEL = BoardModel()
_DEFAULT_OPTIONS = BoardOptions()


@dataclass(frozen=True, slots=True)
class ViewFit:
    """A view kept in the calibration: its pose and its reprojection error.

    ``board2camera`` (4, 4) maps board points to the camera frame, ``p_c = R p_b + t``;
    ``residuals_px`` (N, 2) are observed minus projected pixels.
    """

    name: str
    board2camera: np.ndarray
    rms_px: float
    max_error_px: float
    residuals_px: np.ndarray


@dataclass(frozen=True, slots=True)
class RejectedView:
    """A view set aside, with the reason (and its RMS [px] when it had one, NaN otherwise)."""

    name: str
    reason: str
    rms_px: float = math.nan


@dataclass(frozen=True, slots=True)
class BoardCalibration:
    """Outcome of :func:`calibrate_board`.

    Attributes
    ----------
    intrinsics : OmniIntrinsics
    std : OmniIntrinsics
        1-sigma standard deviations (0 for fixed parameters), from ``gtsam.Marginals`` scaled by
        ``sigma_px^2``.
    covariance : ndarray, shape (9, 9)
        Covariance of the intrinsics in the order of :data:`~probdet.calibration.omni.INTRINSIC_NAMES`.
    model : BoardModel
    rms_px : float
        RMS reprojection error per point over the kept views [px] (OpenCV omnidir's ``rms``).
    max_error_px : float
        Largest reprojection distance of a point [px].
    sigma_px : float
        Per-axis pixel noise estimate ``sqrt(sum r^2 / (2n - k))`` for k fitted numbers [px].
    views : tuple of ViewFit
    rejected : tuple of RejectedView
    rounds : int
        Reject-and-refit rounds run.
    iterations : int
        Levenberg-Marquardt iterations, summed over rounds.
    condition : float
        Condition number of the normal equations ``J^T J`` of the final fit (poses and free
        intrinsics, columns of J scaled to unit length).
    time_s : float
    """

    intrinsics: OmniIntrinsics
    std: OmniIntrinsics
    covariance: np.ndarray
    model: BoardModel
    rms_px: float
    max_error_px: float
    sigma_px: float
    views: tuple[ViewFit, ...]
    rejected: tuple[RejectedView, ...]
    rounds: int
    iterations: int
    condition: float
    time_s: float = field(compare=False)

    @property
    def n_points(self) -> int:
        """Corners in the kept views."""
        return int(sum(v.residuals_px.shape[0] for v in self.views))

    def summary(self) -> str:
        """A few lines: RMS, views, each intrinsic with its standard deviation, rejections."""
        k, s = self.intrinsics, self.std
        lines = [
            f"{len(self.views)} views, {self.n_points} corners: RMS {self.rms_px:.4f} px per "
            f"point (max {self.max_error_px:.3f} px), sigma {self.sigma_px:.4f} px per axis, "
            f"{self.iterations} LM iterations in {self.rounds} round(s), {self.time_s:.2f} s, "
            f"condition number of J^T J {self.condition:.3g}"
        ]
        free = {
            INTRINSIC_NAMES.index(n)
            for n in INTRINSIC_NAMES
            if self.covariance[INTRINSIC_NAMES.index(n), INTRINSIC_NAMES.index(n)] > 0.0
        }
        for i, name in enumerate(INTRINSIC_NAMES):
            spread = f"+- {getattr(s, name):.6g}" if i in free else "(fixed)"
            lines.append(f"  {name:>7} = {getattr(k, name):.6f} {spread}")
        lines.append("  per view RMS [px]: " + ", ".join(f"{v.name} {v.rms_px:.3f}" for v in self.views))
        for r in self.rejected:
            lines.append(f"  rejected {r.name}: {r.reason}")
        return "\n".join(lines)


# --------------------------------------------------------------------------- initialisation
def _lines_of_grid(view: BoardView) -> list[np.ndarray]:
    """Pixels of the board's rows and columns: points sharing a board X or a board Y coordinate."""
    out = []
    for axis in (0, 1):
        keys = np.round(view.points_board[:, axis], 9)
        for key in np.unique(keys):  # loop over grid lines, vectorised over their points
            sel = keys == key
            if sel.sum() >= 4:
                out.append(view.pixels_uv[sel])
    return out


def _initialise(
    views: list[BoardView], model: BoardModel, centre: tuple[float, float], options: BoardOptions
) -> tuple[OmniIntrinsics, list[PoseGuess | None], list[str]]:
    """Initial intrinsics, per-view poses (None where initialisation failed) and failure reasons."""
    xi0 = 1.0 if model.xi is None else float(model.xi)
    estimates = np.concatenate([gamma_from_lines(_lines_of_grid(v), centre) for v in views] + [[]])
    spread = np.concatenate([[0.0], np.ptp(np.vstack([v.pixels_uv for v in views]), axis=0)])
    radius = max(float(spread.max()) / 2.0, 1.0)
    grid = np.geomspace(0.05, 3.0, 25) * radius  # a generic grid, when the lines say little
    stages = [np.quantile(estimates, np.linspace(0.1, 0.9, 9))] if estimates.size else []
    stages.append(grid)
    sample = np.unique(np.linspace(0, len(views) - 1, min(len(views), 8)).round().astype(int))
    sub = [views[i] for i in sample]
    best = None
    for candidates in stages:
        for g in candidates:  # loop over a few candidates, each vectorised over points
            k = OmniIntrinsics(xi=xi0, gamma_x=float(g), gamma_y=float(g), cx=centre[0], cy=centre[1])
            poses = initial_poses(k, [v.points_board for v in sub], [v.pixels_uv for v in sub])
            errs = [
                refine_pose(p, k, v.points_board, v.pixels_uv, iterations=3)[1] if p.ok else math.inf
                for p, v in zip(poses, sub, strict=True)
            ]
            # the 25th percentile of a sample of views: robust to a majority of bad views
            score = float(np.percentile(np.nan_to_num(np.array(errs), nan=math.inf), 25))
            if best is None or score < best[0]:
                best = (score, k)
        if best[0] < options.init_reject_px:  # the line estimates are good enough
            break
    assert best is not None
    k = best[1]
    poses = initial_poses(k, [v.points_board for v in views], [v.pixels_uv for v in views])
    refined: list[PoseGuess | None] = []
    rms = []
    for p, v in zip(poses, views, strict=True):  # loop over views
        if not p.ok:
            refined.append(None)
            rms.append(math.nan)
            continue
        q, e = refine_pose(p, k, v.points_board, v.pixels_uv, iterations=15)
        refined.append(q)
        rms.append(e)
    rms_arr = np.array(rms)
    # relative to the best view, not the median: bad views may be the majority
    best_rms = float(np.nanmin(rms_arr)) if np.isfinite(rms_arr).any() else math.inf
    reasons = []
    for i, v in enumerate(views):
        if refined[i] is None:
            reasons.append(
                f"initialisation failed: the planar DLT on the lifted corners of {v.name} "
                "is degenerate (fewer than 4 usable corners, or they are collinear)"
            )
        elif not math.isfinite(rms_arr[i]):
            reasons.append("initialisation failed: corners fall outside the initial model's image")
        elif rms_arr[i] > max(options.init_reject_px, 10.0 * best_rms):
            reasons.append(
                f"initialisation failed: its best pose misses by {rms_arr[i]:.1f} px RMS "
                f"(best view {best_rms:.1f} px); wrong corner order or another board?"
            )
        else:
            reasons.append("")
    return k, [r if not why else None for r, why in zip(refined, reasons, strict=True)], reasons


def _view_rms(res: np.ndarray) -> float:
    return float(np.sqrt(np.mean(np.einsum("ni,ni->n", res, res))))


def calibrate_board(
    views: list[BoardView],
    *,
    model: BoardModel = _DEFAULT_MODEL,
    options: BoardOptions = _DEFAULT_OPTIONS,
    image_size: tuple[int, int] | None = None,
) -> BoardCalibration:
    """Calibrate the unified model and every view's board pose from checkerboard corners.

    Parameters
    ----------
    views : list of BoardView
        At least ``options.min_views`` views; names should be unique (reports use them).
    model : BoardModel
        Free intrinsics: xi (or held), one or two focal lengths, distortion terms.
    options : BoardOptions
    image_size : (width, height), optional
        Image size [px]; the principal point starts at its centre. Without it, at the centre of
        the bounding box of all corners.

    Returns
    -------
    BoardCalibration
        Raises :class:`~probdet.errors.InputError` only when fewer than ``options.min_views`` views
        survive (the message lists every rejected view and why) or the kept views do not
        determine the camera.

    References
    ----------
    C. Mei and P. Rives, "Single view point omnidirectional camera calibration from planar
    grids", ICRA 2007 (model and initialisation).
    """
    t0 = time.perf_counter()
    views = list(views)
    if not views:
        raise InputError("no board views to calibrate from")
    check_views(views)
    if image_size is not None:
        centre = ((image_size[0] - 1) / 2.0, (image_size[1] - 1) / 2.0)
    else:
        allp = np.vstack([v.pixels_uv for v in views])
        centre = tuple(float(c) for c in (allp.min(axis=0) + allp.max(axis=0)) / 2.0)
    k0, poses, reasons = _initialise(views, model, centre, options)
    rejected = [RejectedView(v.name, why) for v, why in zip(views, reasons, strict=True) if why]
    keep = [i for i, why in enumerate(reasons) if not why]
    rounds = iterations = 0
    k_free = len(model.free_names())
    while True:
        if len(keep) < options.min_views:
            listed = "; ".join(f"{r.name}: {r.reason}" for r in rejected) or "none rejected"
            raise InputError(f"only {len(keep)} usable view(s), need {options.min_views} (rejected: {listed})")
        kv = [views[i] for i in keep]
        theta, fitted, residuals, cov, its = _solve(kv, [poses[i] for i in keep], k0, model, options)
        rounds += 1
        iterations += its
        rms = np.array([_view_rms(r) for r in residuals])
        med = float(np.median(rms))
        bad = np.flatnonzero((rms > options.reject_factor * med) & (rms > options.reject_min_px))
        if bad.size == 0 or rounds >= options.max_rounds:
            break
        worst = int(bad[np.argmax(rms[bad])])  # set aside the worst only: it distorts the others
        rejected.append(
            RejectedView(
                kv[worst].name,
                f"reprojection RMS {rms[worst]:.2f} px is more "
                f"than {options.reject_factor:g} x the median view's "
                f"{med:.3f} px",
                float(rms[worst]),
            )
        )
        # refit the rest from this fit's poses and intrinsics
        for j, i in enumerate(keep):
            poses[i] = fitted[j]
        k0 = OmniIntrinsics.from_array(theta)
        keep = [i for j, i in enumerate(keep) if j != worst]
    condition = board_condition(theta, kv, fitted, model)
    if not condition < MAX_CONDITION:
        raise InputError(
            f"the views do not constrain the parameters: the normal equations J^T J are singular "
            f"(condition number {condition:.3g}); add views that tilt the board and fill the image"
        )
    allres = np.vstack(residuals)
    d2 = np.einsum("ni,ni->n", allres, allres)
    n_obs = allres.size
    dof = n_obs - k_free - 6 * len(kv)
    sigma = float(np.sqrt(np.sum(d2) / dof)) if dof > 0 else math.nan
    cov = 0.5 * (cov + cov.T) * (sigma * sigma if math.isfinite(sigma) else 1.0)
    std = OmniIntrinsics.from_array(np.sqrt(np.clip(np.diag(cov), 0.0, None)))
    fits = tuple(
        ViewFit(
            name=v.name,
            board2camera=_homogeneous(p),
            rms_px=_view_rms(r),
            max_error_px=float(np.sqrt(np.max(np.einsum("ni,ni->n", r, r)))),
            residuals_px=r,
        )
        for v, p, r in zip(kv, fitted, residuals, strict=True)
    )
    return BoardCalibration(
        intrinsics=OmniIntrinsics.from_array(theta),
        std=std,
        covariance=cov,
        model=model,
        rms_px=float(np.sqrt(np.mean(d2))),
        max_error_px=float(np.sqrt(d2.max())),
        sigma_px=sigma,
        views=fits,
        rejected=tuple(rejected),
        rounds=rounds,
        iterations=iterations,
        condition=condition,
        time_s=time.perf_counter() - t0,
    )


def _homogeneous(p: PoseGuess) -> np.ndarray:
    T = np.eye(4)
    T[:3, :3] = p.R
    T[:3, 3] = p.t
    return T
