"""Refusal of checkerboard views that cannot calibrate, and the conditioning of a board fit.

A view determines its board pose (six numbers) only from at least four distinct corners that are
not all on one board line; a view given twice (the same corners under two names, or the same
image saved twice) adds no information but is counted twice, which biases the fit toward it and
understates every standard deviation by about the square root of the repeat count.
"""

from __future__ import annotations

import numpy as np

from probdet.calibration.board_init import PoseGuess
from probdet.calibration.board_lm import _residuals
from probdet.calibration.board_types import BoardModel, BoardView
from probdet.calibration.result import normal_condition
from probdet.errors import InputError

__all__ = ["check_views", "board_condition", "REPEAT_PX"]

REPEAT_PX = 0.5  # two views whose matching corners are all closer than this [px] are one view


def _sorted_corners(view: BoardView) -> tuple[np.ndarray, np.ndarray]:
    order = np.lexsort((view.points_board[:, 1], view.points_board[:, 0]))
    return view.points_board[order, :2], view.pixels_uv[order]


def check_views(views: list[BoardView]) -> None:
    """Raise :class:`InputError` naming the view for a degenerate view or a repeated one.

    Refused: fewer than 4 distinct corners on the board or in the image, corners all on one board
    line, and two views whose corners (matched by board position) all lie within
    :data:`REPEAT_PX` of each other.
    """
    keyed = []
    for v in views:
        board = np.unique(np.round(v.points_board[:, :2], 9), axis=0)
        pixels = np.unique(np.round(v.pixels_uv, 6), axis=0)
        if len(board) < 4 or len(pixels) < 4:
            raise InputError(
                f"view {v.name}: {min(len(board), len(pixels))} distinct corners "
                f"({'on the board' if len(board) < 4 else 'in the image'}); a view needs at least 4 "
                "to determine the board's pose"
            )
        sv = np.linalg.svd(board - board.mean(axis=0), compute_uv=False)
        if sv[1] <= 1e-6 * sv[0]:
            raise InputError(
                f"view {v.name}: its {len(board)} corners lie on one board line; they do not determine the board's pose"
            )
        keyed.append(_sorted_corners(v))
    for j in range(1, len(views)):  # pairs of views: a loop over views, not over corners
        bj, pj = keyed[j]
        for i in range(j):
            bi, pi = keyed[i]
            if bi.shape == bj.shape and np.array_equal(bi, bj):
                d = float(np.max(np.hypot(*(pi - pj).T)))
                if d < REPEAT_PX:
                    raise InputError(
                        f"view {views[j].name} repeats view {views[i].name} (every corner within "
                        f"{d:.3g} px): a repeated view adds no information but counts twice, "
                        "biasing the fit and understating its uncertainty; remove the repeats"
                    )


def board_condition(theta: np.ndarray, views: list[BoardView], poses: list[PoseGuess], model: BoardModel) -> float:
    """Condition number of the normal equations ``J^T J`` of the joint fit at the solution.

    J stacks every view's residual Jacobian with respect to its pose (6 columns per view) and to
    the free intrinsics; columns are scaled to unit length (:func:`normal_condition`).
    """
    E = model.embedding()
    nv = len(views)
    blocks = []
    for k, (view, pose) in enumerate(zip(views, poses, strict=True)):
        _, Hp, Hk = _residuals(theta, pose.R, pose.t, view, E)
        Jv = np.zeros((Hp.shape[0], 6 * nv + Hk.shape[1]))
        Jv[:, 6 * k : 6 * k + 6] = Hp
        Jv[:, 6 * nv :] = Hk
        blocks.append(Jv)
    return normal_condition(np.vstack(blocks))
