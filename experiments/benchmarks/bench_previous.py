"""Per-frame time of the "previous" method (panorama + background motion) on 320x240 frames.

A synthetic sequence: a smooth random texture (texture everywhere: the most work for the
background fit) that rotates about the mirror axis by ``--deg-per-frame``, with a textured patch
moving radially outward by 2 px per frame, plus pixel noise. Frames are built before timing, so
PNG decoding and synthesis are excluded. Prints the median time of ``PreviousDetector.step`` over
the frames that compare (every frame once ``interval_s`` has passed), and the median of each stage
timed separately on the same frame pairs.

Usage::

    python experiments/benchmarks/bench_previous.py [--frames 200] [--flow dis|farneback]
"""

from __future__ import annotations

import argparse
import math
import time

import cv2
import numpy as np

from probdet.camera import HyperbolicMirror
from probdet.detectors.base import Frame
from probdet.detectors.previous import PreviousDetector, PreviousParams
from probdet.sim.texture import grey_texture


def synthetic_frames(
    camera: HyperbolicMirror, n: int, *, deg_per_frame: float, rng: np.random.Generator
) -> list[np.ndarray]:
    """``n`` BGR frames (240, 320, 3): rotating background, one patch moving 2 px/frame outward."""
    h, w = camera.height or 240, camera.width or 320
    background = grey_texture(rng, h, w, 4.0)
    patch = grey_texture(rng, 20, 20, 3.0)
    bearing0 = math.radians(40.0)
    frames = []
    for k in range(n):
        rot = cv2.getRotationMatrix2D((camera.cx, camera.cy), deg_per_frame * k, 1.0)
        img = cv2.warpAffine(background, rot, (w, h), borderMode=cv2.BORDER_REFLECT)
        r = 35.0 + 2.0 * (k % 30)
        u0 = int(round(camera.cx + r * math.cos(bearing0))) - 10
        v0 = int(round(camera.cy + r * math.sin(bearing0))) - 10
        img[v0 : v0 + 20, u0 : u0 + 20] = patch
        noisy = np.clip(img + rng.normal(0.0, 2.0, img.shape), 0, 255).astype(np.uint8)
        frames.append(cv2.cvtColor(noisy, cv2.COLOR_GRAY2BGR))
    return frames


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--flow", choices=["dis", "farneback"], default="dis")
    ap.add_argument("--deg-per-frame", type=float, default=0.5)
    args = ap.parse_args()
    camera = HyperbolicMirror(
        b=0.0234, c=0.0365, f=320.0, Z=-1.0, cx=160.0, cy=120.0, r_min_px=20.0, r_max_px=115.0, width=320, height=240
    )
    frames = synthetic_frames(
        camera, args.frames, deg_per_frame=args.deg_per_frame, rng=np.random.default_rng(20111108)
    )
    fps = 30.0
    det = PreviousDetector(camera, PreviousParams(flow_method=args.flow))
    total, n_det = [], 0
    for k, img in enumerate(frames):
        t0 = time.perf_counter()
        dets = det.step(Frame(index=k, t=k / fps, image=img, pose=np.zeros(3)))
        dt = time.perf_counter() - t0
        if det.last_mask is not None:  # the frame was compared with an earlier one
            total.append(dt)
        n_det += len(dets)
    gap = max(1, round(det.params.interval_s * fps))
    stages: dict[str, list[float]] = {
        "panorama": [],
        "flow": [],
        "texture": [],
        "background": [],
        "whole comparison": [],
    }
    for k in range(gap, len(frames)):
        t0 = time.perf_counter()
        pano = det.panorama(frames[k])
        t1 = time.perf_counter()
        earlier = det.panorama(frames[k - gap])
        t2 = time.perf_counter()
        flow = det.flow(pano, earlier)
        t3 = time.perf_counter()
        textured = det.texture(pano) > det.params.min_texture
        t4 = time.perf_counter()
        det.background(flow, textured)
        t5 = time.perf_counter()
        det._detect(pano, earlier)  # flow, texture, background, mask, blobs, grouping
        t6 = time.perf_counter()
        for key, dt in zip(stages, (t1 - t0, t3 - t2, t4 - t3, t5 - t4, t6 - t5), strict=True):
            stages[key].append(dt)
    med = {key: float(np.median(v)) * 1e3 for key, v in stages.items()}
    step = float(np.median(total)) * 1e3
    print(
        f"previous ({args.flow}), 320x240, {args.frames} frames: median step {step:.2f} ms/frame "
        f"({1e3 / step:.0f} fps); {n_det} detections (one moving patch)"
    )
    for key, v in med.items():
        print(f"  {key:18s} {v:6.2f} ms")
    rest = med["whole comparison"] - med["flow"] - med["texture"] - med["background"]
    print(f"  {'mask+blobs+group':18s} {rest:6.2f} ms (whole comparison minus its stages)")


if __name__ == "__main__":
    main()
