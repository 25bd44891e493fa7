"""Run a detector over a sequence directory: the one place that joins io and a detector."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

import numpy as np

from probdet.detectors.base import Detection, Frame, make_detector
from probdet.io.sequence import Sequence

__all__ = ["run_sequence", "method_config"]


def method_config(config: Mapping[str, Any] | None, method: str) -> dict[str, Any]:
    """The overrides for ``method`` from a config mapping.

    A config is either the method's overrides directly, or a mapping with one section per
    method name (``{paper: {...}, probabilistic: {...}}``), of which ``method``'s is taken.
    """
    from probdet.detectors.base import detector_names

    cfg = {k: v for k, v in dict(config or {}).items() if k != "format"}
    names = set(detector_names())
    if any(k in names for k in cfg):
        return dict(cfg.get(method) or {})
    return cfg


def run_sequence(seq: Sequence, method: str, config: Mapping[str, Any] | None = None, *,
                 on_frame: Callable[[Frame, list[Detection], Any], None] | None = None,
                 progress: bool = False) -> list[tuple[int, float, list[Detection]]]:
    """Run ``method`` on every frame of ``seq``; returns ``(frame, t, detections)`` per frame.

    ``on_frame(frame, detections, detector)`` is called after each step (overlays, streaming).
    """
    det = make_detector(method, seq.camera, method_config(config, method), free_space=seq.free_space)
    out: list[tuple[int, float, list[Detection]]] = []
    it = range(len(seq))
    if progress:
        from tqdm import tqdm

        it = tqdm(it, desc=f"{method} {seq.name}", unit="frame", leave=False)
    for i in it:
        frame = Frame(index=int(seq.odometry.frame[i]), t=float(seq.odometry.t[i]), image=seq.image(i),
                      pose=np.asarray(seq.odometry.pose[i]))
        dets = det.step(frame)
        out.append((frame.index, frame.t, dets))
        if on_frame is not None:
            on_frame(frame, dets, det)
    return out
