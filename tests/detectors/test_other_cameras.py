"""The detectors on other cameras: nothing in them assumes the default camera's size or mirror.

The shipped camera models (``models/cameras/*.yaml``) differ in resolution, lens, mirror, height and
mount; the same simulated scene seen through each must be detected as well as through the default.
"""

from __future__ import annotations

import numpy as np
import pytest

from probdet.detectors.run_on_source import run_sequence
from probdet.experiments.simdata import apply_sim_change, parse_sim_change
from probdet.io.models import camera_model_names, load_camera_model
from probdet.io.sequence import read_sequence
from probdet.metrics.detection import prf, score_detections
from probdet.sim.scenarios import SCENARIOS
from probdet.sim.simulation import write_simulation


@pytest.mark.parametrize("name", camera_model_names())
def test_every_shipped_camera_sees_the_floor_around_the_robot(name):
    cam = load_camera_model(name)
    lo, hi = cam.floor_ring_m()
    assert 0.1 < lo < 0.5 and 3.0 < hi < 5.0  # the robot's surroundings, up to a navigation range
    inner = min(cam.cx, cam.cy, cam.width - cam.cx, cam.height - cam.cy)
    assert cam.r_max_px <= inner  # the usable annulus lies inside the image
    # the floor ring's edges project onto the annulus's edges (eq. 10 both ways)
    uv = cam.project(np.array([[lo, 0.0], [hi, 0.0]]) + cam.mount)
    assert np.hypot(uv[:, 0] - cam.cx, uv[:, 1] - cam.cy) == pytest.approx([cam.r_min_px, cam.r_max_px], abs=1e-6)


@pytest.mark.parametrize("name", ["vga", "wide", "low", "steep", "offset"])
def test_a_crossing_person_is_detected_through_each_camera(tmp_path, name):
    sim = apply_sim_change(SCENARIOS["p2"].build(0), parse_sim_change({"camera": name}), duration_s=2.0)
    seq = read_sequence(write_simulation(sim, tmp_path / name))
    assert seq.camera.r_max_px == load_camera_model(name).r_max_px
    res = run_sequence(seq, "probabilistic")
    frames = np.array([f for f, _, ds in res for _ in ds], dtype=int)
    bearings = np.array([d.bearing_rad for _, _, ds in res for d in ds])
    gt = seq.groundtruth
    s = score_detections(gt_frame=gt.frame, gt_moving=gt.moving, gt_x_m=gt.x, gt_y_m=gt.y, det_frame=frames,
                         det_bearing_rad=bearings, ring_m=seq.camera.floor_ring_m())
    R, P, _ = prf(s.N_A, s.N_O, s.N_C)
    assert s.N_A >= 30  # the person is in view for most of the two seconds
    # the default camera gets R 0.95, P 1.0 on these two seconds
    assert R >= 0.7 and P >= 0.9, (name, s.N_A, s.N_O, s.N_C)
