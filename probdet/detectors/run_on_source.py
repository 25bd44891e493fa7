"""Run a detector over a frame source: the one place that joins io and a detector.

A source is a sequence directory (:class:`~probdet.io.sequence.Sequence`), a ROS bag or a video
(:mod:`probdet.io.sources`); frames are streamed, never all held in memory.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from probdet.detectors.base import REGISTRY, Detection, Frame, make_detector
from probdet.errors import InputError, check_format
from probdet.io.sources import FrameSource

__all__ = ["run_sequence", "method_config", "CONFIG_FORMAT"]

CONFIG_FORMAT = "probdet-detector/1"  # the optional 'format:' key of a detector config file


def method_config(config: Mapping[str, Any] | None, method: str) -> dict[str, Any]:
    """The overrides for ``method`` from a config mapping.

    A config is either the method's overrides directly, or a mapping with one section per
    method name (``{paper: {...}, probabilistic: {...}}``), of which ``method``'s is taken; such a
    mapping holds nothing but sections. An optional ``format`` key must be ``probdet-detector/1``.
    A NaN or infinite number anywhere in the overrides is refused.
    """
    from probdet.detectors.base import detector_names

    cfg = dict(config or {})
    if "format" in cfg:
        check_format(cfg.pop("format"), CONFIG_FORMAT)
    names = detector_names()
    if any(k in names for k in cfg):
        stray = [k for k in cfg if k not in names]
        if stray:
            raise InputError(
                f"a config with method sections holds only sections ({', '.join(names)}); "
                f"'{stray[0]}' is none of them (a misspelt section, or a parameter outside its section?)",
                where=f"key '{stray[0]}'",
            )
        section = cfg.get(method)
        if section is None:
            section = {}
        if not isinstance(section, Mapping):
            raise InputError(f"must be a mapping of parameter overrides, got {section!r}", where=f"section '{method}'")
        cfg = dict(section)
    _check_finite_numbers(cfg, "")
    return cfg


def _check_finite_numbers(mapping: Mapping[str, Any], where: str) -> None:
    for key, value in mapping.items():
        path = f"{where}.{key}" if where else str(key)
        if isinstance(value, Mapping):
            _check_finite_numbers(value, path)
        elif isinstance(value, float) and not math.isfinite(value):
            raise InputError(f"parameter '{path}' must be a finite number, got {value}")


def run_sequence(
    seq: FrameSource,
    method: str,
    config: Mapping[str, Any] | None = None,
    *,
    on_frame: Callable[[Frame, list[Detection], Any], None] | None = None,
    progress: bool = False,
    config_source: str | Path | None = None,
) -> list[tuple[int, float, list[Detection]]]:
    """Run ``method`` on every frame of ``seq``; returns ``(frame, t, detections)`` per frame.

    ``seq`` is any :class:`~probdet.io.sources.FrameSource` (a sequence directory, a bag, a video).
    ``on_frame(frame, detections, detector)`` is called after each step (overlays, streaming).
    ``config_source`` names the file ``config`` came from in the errors it causes.
    """
    try:
        det = make_detector(method, seq.camera, method_config(config, method), free_space=seq.free_space)
    except InputError as exc:
        if config_source is not None and method in REGISTRY:
            raise exc.with_source(config_source) from None
        raise
    out: list[tuple[int, float, list[Detection]]] = []
    it: Any = seq.frames()
    if progress:
        from tqdm import tqdm

        total = len(seq) if hasattr(seq, "__len__") else None
        it = tqdm(it, total=total, desc=f"{method} {seq.name}", unit="frame", leave=False)
    source = getattr(seq, "path", None)
    for index, t, image, pose in it:
        frame = Frame(index=int(index), t=float(t), image=image, pose=np.asarray(pose))
        try:
            dets = det.step(frame)
        except InputError as exc:
            if source is None:
                raise
            raise exc.with_source(source) from None
        out.append((frame.index, frame.t, dets))
        if on_frame is not None:
            on_frame(frame, dets, det)
    return out
