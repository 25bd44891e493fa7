"""The detectors on other cameras: nothing in them assumes the default camera's size or mirror.

The shipped camera models (``models/cameras/*.yaml``) differ in resolution, lens, mirror, height and
mount. Here each is checked on geometry and synthetic images: its floor ring and annulus, and a
synthetic room seen through it, where the boundary scan must find the wall base at its true range
and identical frames must give no detection. How well people are detected through each camera on
simulated sequences is pinned by the regression suite (experiments/regression.yaml), not here.
"""

from __future__ import annotations

import numpy as np
import pytest

from probdet.detectors import Frame, make_detector
from probdet.experiments.simdata import apply_sim_change, parse_sim_change
from probdet.floor import FreeSpace
from probdet.io.models import camera_model_names, load_camera_model
from probdet.sim.scenarios import SCENARIOS

WALL_M = 2.0  # distance of the synthetic room's wall base from the mirror axis [m]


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
def test_a_scenario_seen_through_another_camera_takes_that_cameras_image_and_annulus(name):
    model = load_camera_model(name)
    sim = apply_sim_change(SCENARIOS["p2"].build(0), parse_sim_change({"camera": name}), duration_s=2.0)
    cam = sim.camera
    assert (cam.width, cam.height, cam.r_min_px, cam.r_max_px) == (
        model.width,
        model.height,
        model.r_min_px,
        model.r_max_px,
    )
    assert cam.mount == pytest.approx(model.mount) and (cam.b, cam.c) == (model.b, model.c)
    # the scenario's per-seed jitter: the mirror centre within 3 px, the focal length within 10 %
    assert abs(cam.cx - model.cx) <= 3.0 and abs(cam.cy - model.cy) <= 3.0
    assert abs(cam.f / model.f - 1.0) <= 0.1
    assert sim.n_frames == round(2.0 * sim.fps)


def _room(cam, rng) -> np.ndarray:
    """A textured grey floor inside a blue wall whose base lies ``WALL_M`` from the mirror axis, as
    ``cam`` sees it (the wall is everything beyond the base's image radius, eq. 10)."""
    v, u = np.mgrid[0 : cam.height, 0 : cam.width]
    base_px = np.hypot(*(cam.project(np.array([[WALL_M, 0.0]]) + cam.mount)[0] - [cam.cx, cam.cy]))
    tex = np.kron(rng.normal(0, 6, (cam.height // 4 + 1, cam.width // 4 + 1)), np.ones((4, 4)))
    tex = tex[: cam.height, : cam.width]
    img = np.clip(np.array([120.0, 130.0, 140.0]) + tex[..., None], 0, 255)
    wall = np.hypot(u - cam.cx, v - cam.cy) > base_px
    img[wall] = np.array([40.0, 60.0, 160.0]) + 2 * tex[wall][:, None]
    return img.astype(np.uint8)


@pytest.mark.parametrize("name", ["default", "vga", "wide", "low", "steep", "offset"])
@pytest.mark.parametrize("method", ["paper", "probabilistic"])
def test_the_wall_base_is_found_at_its_range_and_still_frames_give_no_detection(name, method):
    cam = load_camera_model(name)
    img = _room(cam, np.random.default_rng(5))
    mx, my = cam.mount
    det = make_detector(method, cam, {}, free_space=FreeSpace((mx - 0.4, mx + 0.4), (my - 0.4, my + 0.4)))
    for i in range(12):
        assert det.step(Frame(i, i / 30.0, img, np.zeros(3))) == []
    last = det.last
    static = last.label == 0
    assert (last.label == 1).sum() == 0
    assert static.sum() > 300  # the boundary is found and tracked all round (360 rays)
    # its floor points lie on the wall base, WALL_M from the mirror axis (robot frame: minus the mount)
    r_m = np.hypot(last.points_robot_m[static, 0] - mx, last.points_robot_m[static, 1] - my)
    assert np.median(np.abs(r_m - WALL_M)) < 0.05, (name, np.median(r_m))
