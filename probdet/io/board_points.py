"""Board calibration files: corner correspondences in, unified-model intrinsics out.

Correspondences already measured come in two layouts:

* **CSV**, one row per corner, a header, ``#`` comment lines allowed (the layout of
  ``VMRImagePts_corners.csv``, exported from Mei's toolbox): a view column ``image`` (or ``view``),
  pixels ``u,v`` (0-based) or ``u_col_0based,v_row_0based`` or ``u_col_1based,v_row_1based``
  (1-based, MATLAB; 1 is subtracted), and board coordinates ``X_board,Y_board[,Z_board]`` (or
  ``X,Y[,Z]``). Extra columns (``corner``) are ignored. When several pixel conventions are present,
  the 0-based ones are used.
* **OpenCV FileStorage** (XML or YAML; the layout of OpenCV omnidir's tutorial data
  ``omni_calib_data.xml``): sequences ``imagePoints`` (one N x 1 2-channel matrix per view, 0-based
  pixels) and ``objectPoints`` (N x 1 3-channel, board frame), optional ``imageSize`` (width height).

Board coordinates are in the file's unit; ``square_m`` rescales them so that the grid spacing is
that many metres. :func:`write_board_csv` writes detected corners in the CSV layout (0-based
``u,v``, board ``X,Y,Z`` in metres), so that a detection can be calibrated again with ``--points``.
:func:`save_board_unified` writes the calibration as a ``probdet-unified/1`` file.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from probdet.calibration.board import BoardCalibration, BoardView
from probdet.camera import HyperbolicMirror
from probdet.errors import InputError
from probdet.io.atomic import atomic_write_text
from probdet.io.camera_file import UNIFIED_FORMAT
from probdet.io.tables import format_float
from probdet.io.yamlio import dump_yaml

__all__ = ["BoardPoints", "read_board_points", "write_board_csv", "save_board_unified", "grid_spacing"]

_PIXEL_COLUMNS = (("u", "v", 0.0), ("u_col_0based", "v_row_0based", 0.0), ("u_col_1based", "v_row_1based", 1.0))
_BOARD_COLUMNS = (("X_board", "Y_board", "Z_board"), ("X", "Y", "Z"))


@dataclass(frozen=True, slots=True)
class BoardPoints:
    """Views read from a correspondence file, and the image size when the file states it."""

    views: tuple[BoardView, ...]
    image_size: tuple[int, int] | None  # (width, height) [px]
    source: str


def grid_spacing(points_board: np.ndarray) -> float:
    """Smallest non-zero distance between board points (the square side) [board units]."""
    P = np.asarray(points_board, dtype=float)[:, :2]
    d = np.sqrt(np.einsum("ijk,ijk->ij", P[:, None] - P[None], P[:, None] - P[None]))
    d = d[d > 1e-12]
    if d.size == 0:
        raise InputError("the board points are all at one place: no grid spacing")
    return float(d.min())


def read_board_points(path: str | Path, *, square_m: float | None = None) -> BoardPoints:
    """Read correspondences from a CSV or an OpenCV FileStorage file (by extension).

    Parameters
    ----------
    path : str or Path
        ``.csv``, or ``.xml`` / ``.yml`` / ``.yaml`` (OpenCV FileStorage).
    square_m : float, optional
        Rescale the board coordinates so that their grid spacing is this [m]; None keeps the
        file's unit.

    Returns
    -------
    BoardPoints
        Errors name the file and the row, view or node.
    """
    path = Path(path)
    if not path.is_file():
        raise InputError("correspondence file not found", source=path)
    if path.suffix.lower() == ".csv":
        views, size = _read_csv(path)
    elif path.suffix.lower() in (".xml", ".yml", ".yaml"):
        views, size = _read_storage(path)
    else:
        raise InputError(
            f"unknown correspondence file type {path.suffix!r}; use .csv or an OpenCV FileStorage .xml/.yml",
            source=path,
        )
    if square_m is not None:
        if not (math.isfinite(square_m) and 0.0 < square_m <= 10.0):
            raise InputError(f"the square size must be in (0, 10] m, got {square_m}", source=path)
        spacing = grid_spacing(views[0].points_board)
        views = [BoardView(v.name, v.points_board * (square_m / spacing), v.pixels_uv) for v in views]
    return BoardPoints(views=tuple(views), image_size=size, source=str(path))


def _read_csv(path: Path) -> tuple[list[BoardView], None]:
    try:
        text = path.read_text(encoding="utf-8-sig")
    except (OSError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read: {exc}", source=path) from None
    lines = text.splitlines()
    numbered = [(i + 1, line) for i, line in enumerate(lines) if line.strip() and not line.lstrip().startswith("#")]
    if not numbered:
        raise InputError("empty file: expected a header line", source=path)
    rows = list(csv.reader(io.StringIO("\n".join(line for _, line in numbered))))
    header = [h.strip() for h in rows[0]]
    hline = numbered[0][0]
    col = {h: j for j, h in enumerate(header)}
    view_col = next((c for c in ("image", "view") if c in col), None)
    pix = next((p for p in _PIXEL_COLUMNS if p[0] in col and p[1] in col), None)
    board = next((b for b in _BOARD_COLUMNS if b[0] in col and b[1] in col), None)
    if view_col is None or pix is None or board is None:
        raise InputError(
            "the header needs a view column (image or view), pixel columns (u,v or "
            "u_col_0based,v_row_0based or u_col_1based,v_row_1based) and board columns "
            f"(X_board,Y_board or X,Y); got '{','.join(header)}'",
            source=path,
            where=f"row {hline}",
        )
    names: list[str] = []
    data: list[list[float]] = []
    for (line_no, _), row in zip(numbered[1:], rows[1:], strict=True):
        if len(row) != len(header):
            raise InputError(
                f"has {len(row)} fields, the header has {len(header)}", source=path, where=f"row {line_no}"
            )
        vals = []
        for name in (pix[0], pix[1], board[0], board[1], board[2]):
            if name not in col:  # Z absent: a planar board
                vals.append(0.0)
                continue
            cell = row[col[name]].strip()
            try:
                v = float(cell)
            except ValueError:
                raise InputError(
                    f"expected a number, got {cell!r}", source=path, where=f"row {line_no}, column '{name}'"
                ) from None
            if not math.isfinite(v):
                raise InputError(f"non-finite value {cell!r}", source=path, where=f"row {line_no}, column '{name}'")
            vals.append(v)
        if vals[4] != 0.0:
            raise InputError(
                "board points must be planar (Z = 0)", source=path, where=f"row {line_no}, column '{board[2]}'"
            )
        name = row[col[view_col]].strip()
        if not name:
            raise InputError("blank view name", source=path, where=f"row {line_no}, column '{view_col}'")
        names.append(name)
        data.append(vals)
    if not data:
        raise InputError("no data rows after the header", source=path)
    arr = np.array(data)
    arr[:, :2] -= pix[2]
    order = list(dict.fromkeys(names))
    labels = np.array(names, dtype=object)
    views = [
        BoardView(n, np.column_stack([arr[labels == n, 2:4], np.zeros(int((labels == n).sum()))]), arr[labels == n, :2])
        for n in order
    ]  # loop over views
    return views, None


def _read_storage(path: Path) -> tuple[list[BoardView], tuple[int, int] | None]:
    import cv2

    try:
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    except (cv2.error, SystemError) as exc:  # a truncated file: cv2 raises SystemError around its error
        why = "truncated or malformed" if isinstance(exc, SystemError) else str(exc).strip().splitlines()[-1]
        raise InputError(f"not a readable OpenCV FileStorage file ({why})", source=path) from None
    try:
        if not fs.isOpened():
            raise InputError("not a readable OpenCV FileStorage file", source=path)
        keys = fs.root().keys()
        for k in ("imagePoints", "objectPoints"):
            if k not in keys:
                raise InputError(f"missing node '{k}' (found {', '.join(keys) or 'none'})", source=path)
        ip, op = fs.getNode("imagePoints"), fs.getNode("objectPoints")
        if not (ip.isSeq() and op.isSeq()) or ip.size() != op.size() or ip.size() == 0:
            raise InputError(
                f"imagePoints and objectPoints must be sequences of the same length, got {ip.size()} and {op.size()}",
                source=path,
            )
        views = []
        for i in range(ip.size()):  # loop over views
            uv, P = ip.at(i).mat(), op.at(i).mat()
            if uv is None or P is None:
                raise InputError("is not a matrix", source=path, where=f"view {i}")
            uv = np.asarray(uv, dtype=float).reshape(-1, 2)
            P = np.asarray(P, dtype=float).reshape(-1, 3)
            if uv.shape[0] != P.shape[0]:
                raise InputError(
                    f"{uv.shape[0]} image points but {P.shape[0]} object points", source=path, where=f"view {i}"
                )
            if np.any(P[:, 2] != 0.0):
                raise InputError("object points must be planar (Z = 0)", source=path, where=f"view {i}")
            try:
                views.append(BoardView(f"view{i}", P, uv))
            except InputError as exc:
                raise exc.with_source(path) from None
        size = None
        if "imageSize" in keys:
            node = fs.getNode("imageSize")
            vals = [node.at(j).real() for j in range(node.size())] if node.isSeq() else []
            if len(vals) != 2 or not all(v > 0 and float(v).is_integer() for v in vals):
                raise InputError(f"imageSize must be two positive integers (width height), got {vals}", source=path)
            size = (int(vals[0]), int(vals[1]))
        return views, size
    finally:
        fs.release()


def write_board_csv(path: str | Path, views: list[BoardView]) -> None:
    """Write views as a correspondence CSV (``image,corner,u,v,X,Y,Z``; pixels 0-based), atomically."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["image", "corner", "u", "v", "X", "Y", "Z"])
    for v in views:  # loop over views; rows are written by the csv module
        for k in range(v.pixels_uv.shape[0]):
            w.writerow(
                [
                    v.name,
                    k,
                    format_float(float(v.pixels_uv[k, 0]), 4),
                    format_float(float(v.pixels_uv[k, 1]), 4),
                    *(format_float(float(x), 6) for x in v.points_board[k]),
                ]
            )
    atomic_write_text(path, buf.getvalue())


def save_board_unified(
    result: BoardCalibration,
    path: str | Path,
    *,
    image_size: tuple[int, int] | None = None,
    floor: HyperbolicMirror | None = None,
    comment: str | None = None,
) -> None:
    """Write a board calibration as a ``probdet-unified/1`` file, atomically.

    ``xi``, ``fx = gamma_x``, ``fy = gamma_y``, ``cx``, ``cy`` and ``distortion = [k1, k2, p1, p2]``
    are OpenCV omnidir's ``xi``, ``K`` and ``D``. ``c``, ``Z``, the annulus and the mount, which
    bring the file back to a hyperbolic-mirror camera (:func:`probdet.io.camera_file.load_unified`),
    come from ``floor`` (the camera built with the floor height); without it they are left out and
    the header says how to add them. Standard deviations and the RMS go into the header comment.
    """
    k, s = result.intrinsics, result.std
    data: dict[str, Any] = {
        "format": UNIFIED_FORMAT,
        "model": "unified",
        "xi": k.xi,
        "fx": k.gamma_x,
        "fy": k.gamma_y,
        "skew": 0.0,
        "cx": k.cx,
        "cy": k.cy,
        "distortion": [k.k1, k.k2, k.p1, k.p2],
    }
    if image_size is not None:
        data["width"], data["height"] = int(image_size[0]), int(image_size[1])
    if floor is not None:
        data.update(
            {
                "c": float(floor.c),
                "Z": float(floor.Z),
                "r_min_px": float(floor.r_min_px),
                "r_max_px": float(floor.r_max_px),
                "mount": {"x": float(floor.mount_x), "y": float(floor.mount_y)},
                "pixel_sigma": float(floor.pixel_sigma),
            }
        )
    data = {key: (float(v) if isinstance(v, np.floating) else v) for key, v in data.items()}
    head = [
        f"Checkerboard calibration (probdet calibrate-board): {len(result.views)} views, "
        f"{result.n_points} corners, RMS {result.rms_px:.4f} px per point, condition number of J^T J "
        f"{result.condition:.3g}",
        f"free: {', '.join(result.model.free_names())}",
        "1-sigma: "
        + ", ".join(
            f"{n} {getattr(s, n):.4g}" for n in ("xi", "gamma_x", "gamma_y", "cx", "cy", "k1", "k2", "p1", "p2")
        ),
        "xi, fx, fy, cx, cy, distortion (k1, k2, p1, p2): OpenCV omnidir's xi, K and D.",
    ]
    if floor is None:
        head.append(
            "c, Z, r_min_px, r_max_px are absent: add them (or calibrate with --floor-height "
            "and --mirror-c) to use this file as a probdet camera."
        )
    if result.rejected:
        head.append("rejected views: " + "; ".join(f"{r.name} ({r.reason})" for r in result.rejected))
    if comment:
        head.insert(0, comment)
    text = "".join(f"# {line}\n" for line in head) + dump_yaml(data)
    atomic_write_text(path, text)
