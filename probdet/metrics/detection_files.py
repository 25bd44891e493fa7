"""R, P, F (paper eq. 15) of a detections table against a sequence's ground truth, and of files on disk."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from probdet.errors import InputError
from probdet.io.detections import DetectionTable, read_detections
from probdet.io.sequence import Sequence, read_sequence
from probdet.metrics.detection import DetectionScore, score_detections

__all__ = ["evaluate_files", "score_sequence"]


def score_sequence(
    seq: Sequence,
    det: DetectionTable,
    *,
    max_range_m: float = 5.0,
    match_deg: float = 10.0,
    frames: np.ndarray | None = None,
) -> DetectionScore:
    """Score ``det`` against ``seq.groundtruth`` through ``seq.camera``'s floor ring and mount (FORMATS.md).

    ``frames`` (F,) int, optional, restricts both the truth and the detections to those frame
    numbers (a range bin scored exactly as the whole sequence is).
    """
    gt, cam = seq.groundtruth, seq.camera
    if gt is None:
        raise InputError("no groundtruth.csv: nothing to score against", source=seq.root)
    g = slice(None) if frames is None else np.isin(gt.frame, frames)
    d = slice(None) if frames is None else np.isin(det.frame, frames)
    return score_detections(
        gt_frame=gt.frame[g],
        gt_moving=gt.moving[g],
        gt_x_m=gt.x[g],
        gt_y_m=gt.y[g],
        det_frame=det.frame[d],
        det_bearing_rad=det.bearing_rad[d],
        ring_m=cam.floor_ring_m(),
        mount_m=tuple(cam.mount),
        max_range_m=max_range_m,
        match_deg=match_deg,
    )


def evaluate_files(
    seq_dir: str | Path, det_path: str | Path, *, max_range_m: float = 5.0, match_deg: float = 10.0
) -> DetectionScore:
    """Read a sequence directory and a detections file and score them (what ``probdet evaluate`` prints)."""
    seq = read_sequence(seq_dir)
    if seq.groundtruth is None:
        raise InputError("no groundtruth.csv: nothing to evaluate against", source=seq.root)
    det = read_detections(det_path)
    if len(det.frame) and det.frame.max() >= len(seq):
        raise InputError(
            f"detection frame {int(det.frame.max())} is beyond the sequence's {len(seq)} frames", source=det_path
        )
    return score_sequence(seq, det, max_range_m=max_range_m, match_deg=match_deg)
