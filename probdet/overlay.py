"""Paper Fig. 7-style overlays: boundary points coloured static / moving, a line to each detection."""

from __future__ import annotations

import cv2
import numpy as np

from probdet.camera import HyperbolicMirror
from probdet.detectors.base import Detection

__all__ = ["draw_overlay"]

_BLUE, _RED, _GREY, _GREEN = (255, 80, 0), (0, 0, 255), (140, 140, 140), (0, 200, 0)


def draw_overlay(
    image: np.ndarray,
    camera: HyperbolicMirror,
    *,
    pixels_uv: np.ndarray | None,
    label: np.ndarray | None,
    detections: list[Detection],
    scale: int = 2,
) -> np.ndarray:
    """A BGR picture (H*scale, W*scale, 3) of ``image`` with points and detections drawn.

    ``pixels_uv`` (R, 2) and ``label`` (R,) (0 static, 1 moving, -1 unknown) as in
    :class:`probdet.detectors.paper.ClassifiedPoints`; detections become red lines from the
    mirror centre to their foot point.
    """
    out = cv2.resize(image, None, fx=scale, fy=scale, interpolation=cv2.INTER_NEAREST)
    if pixels_uv is not None and label is not None:
        ok = np.all(np.isfinite(pixels_uv), axis=1)
        for lab, colour in ((-1, _GREY), (0, _BLUE), (1, _RED)):
            sel = ok & (label == lab)
            for u, v in (pixels_uv[sel] * scale).astype(int):  # drawing only, not per-frame maths
                cv2.circle(out, (int(u), int(v)), 2 if lab != 1 else 3, colour, -1)
    c = (int(camera.cx * scale), int(camera.cy * scale))
    if detections:
        feet = camera.project(np.array([[d.x_m, d.y_m] for d in detections]))
        for d, (u, v) in zip(detections, feet, strict=True):
            if np.all(np.isfinite((u, v))):
                cv2.line(out, c, (int(u * scale), int(v * scale)), _RED, 2)
                cv2.putText(
                    out,
                    f"{d.score:.2f}",
                    (int(u * scale) + 4, int(v * scale)),
                    cv2.FONT_HERSHEY_SIMPLEX,
                    0.4,
                    _GREEN,
                    1,
                )
    return out
