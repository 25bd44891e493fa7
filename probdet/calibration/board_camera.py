"""From a board calibration to the floor: the hyperbolic-mirror camera file the detectors use.

A board calibration gives the unified intrinsics; the detectors need eq. 10 on the floor, which is
the unified model with one focal length and no distortion (docs/camera.md) plus the mirror's
``c`` (data sheet) and the floor height ``Z = c - h`` for the focus height ``h`` above the floor.
"""

from __future__ import annotations

from typing import Any

from probdet.calibration.board import BoardCalibration, BoardModel, BoardOptions, BoardView, calibrate_board
from probdet.camera import HyperbolicMirror
from probdet.errors import InputError

__all__ = ["PURE_MIRROR", "mirror_from_board"]

PURE_MIRROR = BoardModel(xi=None, focal="single", distortion="none")  # eq. 10's freedoms


def mirror_from_board(
    result: BoardCalibration,
    views: list[BoardView],
    *,
    c: float,
    floor_height_m: float,
    r_min_px: float,
    r_max_px: float,
    options: BoardOptions | None = None,
    image_size: tuple[int, int] | None = None,
    **kwargs: Any,
) -> tuple[HyperbolicMirror, BoardCalibration]:
    """The hyperbolic-mirror camera of a board calibration, given ``c`` and the focus height.

    When ``result`` was fitted with more freedom than the mirror has (two focal lengths, lens
    distortion), the kept views are fitted again with one focal length and no distortion (xi free
    or held as before: :data:`PURE_MIRROR`), and that fit (its RMS
    says what the simpler model costs) is what the camera is built from.

    Parameters
    ----------
    result : BoardCalibration
    views : list of BoardView
        The views ``result`` was computed from (the kept ones are taken by name).
    c : float
        Mirror constant c of the data sheet [m].
    floor_height_m : float
        Height of the mirror focus above the floor, ``h = c - Z`` [m].
    r_min_px, r_max_px : float
        Usable annulus [px].
    **kwargs
        ``mount_x``, ``mount_y``, ``pixel_sigma``: passed to :class:`HyperbolicMirror`.

    Returns
    -------
    camera : HyperbolicMirror
    fit : BoardCalibration
        The pure-mirror fit the camera comes from (``result`` itself when it was one).
    """
    if not floor_height_m > 0.0:
        raise InputError(f"the mirror focus height above the floor must be > 0 m, got {floor_height_m}")
    if result.model.xi is not None and not 0.0 < result.model.xi < 1.0:
        raise InputError(
            f"xi was held at {result.model.xi:g}: no hyperbolic mirror (0 < xi < 1); "
            "probdet's camera model v1 is hyperbolic (a parabolic mirror has xi = 1)"
        )
    fit = result
    if result.model.focal != "single" or result.model.distortion != "none":
        kept = {v.name for v in result.views}
        fit = calibrate_board(
            [v for v in views if v.name in kept],
            options=options or BoardOptions(),
            model=BoardModel(xi=result.model.xi, focal="single", distortion="none"),
            image_size=image_size,
        )
    uc = fit.intrinsics.to_unified()
    if not 0.0 < uc.xi < 1.0:
        raise InputError(
            f"the fitted xi = {uc.xi:.4f} is no hyperbolic mirror (0 < xi < 1); probdet's "
            "camera model v1 is hyperbolic (a parabolic mirror has xi = 1)"
        )
    size = {} if image_size is None else {"width": int(image_size[0]), "height": int(image_size[1])}
    camera = HyperbolicMirror.from_unified(
        uc, c=c, Z=c - floor_height_m, r_min_px=r_min_px, r_max_px=r_max_px, **size, **kwargs
    )
    return camera, fit
