"""A Fig. 7-style overlay strip: one scenario, a row per method, a column per chosen frame.

Each tile is the omnidirectional frame cropped to the mirror's annulus with the method's boundary
points (blue static, red moving, grey unknown; :func:`probdet.overlay.draw_overlay` from the
detector's ``last`` classified points), a red line from the mirror centre to each detection, and
a yellow ring where a moving object truly is (ground truth, drawn for reading the picture only).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from probdet.errors import InputError
from probdet.experiments.cells import data_specs, variants
from probdet.experiments.config import Experiment
from probdet.io.atomic import atomic_write_bytes

__all__ = ["overlay_strip", "pick_frames"]

_YELLOW = (0, 220, 255)


def pick_frames(seq, n: int, *, max_range_m: float) -> np.ndarray:
    """``n`` frame indices spread over the frames where a moving object is in view within range
    (spread over the whole sequence when nothing moves in view)."""
    gt = seq.groundtruth
    lo, hi = seq.camera.floor_ring_m()
    if gt is not None:
        dist = np.hypot(gt.x - seq.camera.mount[0], gt.y - seq.camera.mount[1])
        seen = np.unique(gt.frame[gt.moving.astype(bool) & (dist >= lo) & (dist <= min(hi, max_range_m))])
    else:
        seen = np.zeros(0, dtype=int)
    pool = seen if len(seen) >= n else np.arange(len(seq))
    return np.unique(pool[np.linspace(0, len(pool) - 1, n).round().astype(int)])


def _crop(img: np.ndarray, cx: float, cy: float, r: float) -> np.ndarray:
    import cv2

    h = int(np.ceil(r)) + 4
    pad = cv2.copyMakeBorder(img, h, h, h, h, cv2.BORDER_CONSTANT)
    u, v = int(round(cx)) + h, int(round(cy)) + h
    return pad[v - h : v + h, u - h : u + h]


def overlay_strip(exp: Experiment, out_dir: Path, path: Path, *, tile_px: int = 200) -> tuple[str, Path] | None:
    """Draw the strip of ``exp.overlay`` (defaults: first sequence scenario, first seed, up to four
    methods at their first sweep point, six frames) into ``path``; None for partner experiments.

    Uses the experiment's cached sequence (simulating it when missing) and runs each method once.
    """
    import cv2

    if exp.task != "detection":
        return None
    spec = exp.overlay
    label = spec.scenario or next(s.label for s in exp.scenarios if s.kind == "sequence")
    seed = spec.seed if spec.seed is not None else exp.seeds[0]
    ds = next(d for d in data_specs(exp) if d.scenario == label and d.seed in (seed, None))
    data_dir = ds.path or str(out_dir / "sequences" / ds.key)
    threads = cv2.getNumThreads()
    try:
        return _draw(exp, ds, data_dir, path, tile_px=tile_px, label=label)
    finally:
        cv2.setNumThreads(threads)  # simulating and the detectors use one OpenCV thread, as in the cells


def _draw(exp: Experiment, ds, data_dir: str, path: Path, *, tile_px: int, label: str) -> tuple[str, Path]:
    import cv2

    from probdet.detectors.run_on_source import run_sequence
    from probdet.experiments.worker import simulate_data
    from probdet.io.sequence import read_sequence
    from probdet.overlay import draw_overlay
    from probdet.sim.simulation import contact_sheet

    spec = exp.overlay
    res = simulate_data(ds, data_dir)
    if not res.get("ok"):
        raise InputError(str(res.get("error")), where="report.overlay")
    seq = read_sequence(data_dir)
    frames = pick_frames(seq, spec.frames, max_range_m=exp.scoring.max_range_m)
    wanted = list(spec.methods) or [m.label for m in exp.methods][:4]
    chosen = [next(v for v in variants(exp) if v.label == lab) for lab in wanted]
    cam = seq.camera
    scale = 2
    tiles: list[np.ndarray] = []
    labels: list[str] = []
    gt = seq.groundtruth
    for v in chosen:
        picked: dict[int, np.ndarray] = {}

        def on_frame(frame, dets, det, picked=picked):
            if frame.index not in frames:
                return
            last = getattr(det, "last", None)
            img = draw_overlay(
                frame.image,
                cam,
                pixels_uv=getattr(last, "pixels_uv", None),
                label=getattr(last, "label", None),
                detections=dets,
                scale=scale,
            )
            if gt is not None:
                sel = (gt.frame == frame.index) & gt.moving.astype(bool)
                uv = cam.project(np.column_stack([gt.x[sel], gt.y[sel]]))
                for u, w in uv[np.all(np.isfinite(uv), axis=1)]:  # drawing, a person or two
                    cv2.circle(img, (int(u * scale), int(w * scale)), 9, _YELLOW, 2)
            tile = _crop(img, cam.cx * scale, cam.cy * scale, cam.r_max_px * scale)
            picked[frame.index] = cv2.resize(tile, (tile_px, tile_px), interpolation=cv2.INTER_AREA)

        run_sequence(seq, v.method, v.params, on_frame=on_frame)
        for k in frames:
            tiles.append(picked[int(k)])
            labels.append(f"{v.column}  t={float(seq.odometry.t[int(k)]):.1f}s")
    sheet = contact_sheet(tiles, labels, columns=len(frames))
    ok, enc = cv2.imencode(".png", sheet)
    if not ok:
        raise RuntimeError("PNG encoding failed")
    atomic_write_bytes(path, enc.tobytes())
    names = ", ".join(v.column for v in chosen)
    seed_text = f" seed {ds.seed}" if ds.seed is not None else ""
    return (
        f"Overlay strip of {label}{seed_text} (rows: {names}): boundary points blue static, red moving, "
        "grey unknown; red lines are detections; yellow rings mark the true moving object",
        path,
    )
