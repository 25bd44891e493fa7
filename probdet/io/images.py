"""Image files: reading with one-line errors, writing atomically. Pixels are never rescaled."""

from __future__ import annotations

from pathlib import Path
from typing import Literal

import cv2
import numpy as np

from probdet.errors import InputError
from probdet.io.atomic import atomic_write_bytes

__all__ = ["read_image", "write_image"]

_MODES = {"color": cv2.IMREAD_COLOR, "gray": cv2.IMREAD_GRAYSCALE, "unchanged": cv2.IMREAD_UNCHANGED}
_WRITABLE = (".png", ".jpg", ".jpeg", ".bmp", ".tif", ".tiff")


def read_image(path: str | Path, *, mode: Literal["color", "gray", "unchanged"] = "color") -> np.ndarray:
    """Decode an image file.

    Parameters
    ----------
    path : str or Path
        PNG, JPEG, BMP, TIFF or any format OpenCV decodes.
    mode : {"color", "gray", "unchanged"}
        ``"color"``: (H, W, 3) uint8 BGR; ``"gray"``: (H, W) uint8; ``"unchanged"``: as stored.

    Returns
    -------
    ndarray
        Indexed ``image[v, u]`` (row, column).

    Raises
    ------
    InputError
        Missing, unreadable or corrupt file, naming it.
    """
    path = Path(path)
    if mode not in _MODES:
        raise InputError(f"unknown image mode {mode!r}; valid modes: {', '.join(_MODES)}")
    try:
        data = path.read_bytes()
    except FileNotFoundError:
        raise InputError("image file not found", source=path) from None
    except IsADirectoryError:
        raise InputError("is a directory, expected an image file", source=path) from None
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror or exc}", source=path) from None
    image = cv2.imdecode(np.frombuffer(data, dtype=np.uint8), _MODES[mode]) if data else None
    if image is None:
        raise InputError("not a readable image (empty, corrupt or unknown format)", source=path)
    return image


def write_image(path: str | Path, image: np.ndarray) -> None:
    """Encode ``image`` by the file's extension and write it atomically.

    Parameters
    ----------
    path : str or Path
        Ends in .png, .jpg, .jpeg, .bmp, .tif or .tiff.
    image : ndarray, shape (H, W) or (H, W, 3), uint8 (BGR) or uint16
    """
    path = Path(path)
    suffix = path.suffix.lower()
    if suffix not in _WRITABLE:
        raise InputError(f"unknown image extension {path.suffix!r}; use one of {', '.join(_WRITABLE)}", source=path)
    img = np.asarray(image)
    if img.ndim not in (2, 3) or (img.ndim == 3 and img.shape[2] not in (1, 3, 4)) or img.size == 0:
        raise InputError(f"image must have shape (H, W) or (H, W, 3), got {img.shape}", source=path)
    if img.dtype not in (np.uint8, np.uint16):
        raise InputError(f"image must be uint8 or uint16, got {img.dtype}", source=path)
    ok, enc = cv2.imencode(suffix, img)
    if not ok:
        raise InputError("image encoding failed", source=path)
    atomic_write_bytes(path, enc.tobytes())
