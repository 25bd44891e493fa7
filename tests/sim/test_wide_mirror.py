"""A wide mirror whose rim lies beyond the horizon: the renderer images walls and ceiling there, the camera file
reads back, and the detectors take the floor inside the horizon only."""

from __future__ import annotations

import math

import numpy as np

from probdet.detectors.run_on_source import run_sequence
from probdet.floor import RayGrid
from probdet.io.sequence import read_sequence
from probdet.sim.random_build import build_random
from probdet.sim.random_ranges import parse_random_ranges
from probdet.sim.rays import make_rays
from probdet.sim.simulation import write_simulation

WIDE = parse_random_ranges(
    {"camera": {"focal_px": [200, 210], "p_wide": 1.0, "wide_fraction": [1.15, 1.2], "p_vga": 0.0}}
)


def test_a_wide_mirror_scene_renders_above_the_horizon_and_is_detected(tmp_path):
    sim = build_random(5, WIDE)
    cam = sim.camera
    assert cam.r_max_px > cam.horizon_px > cam.floor_r_max_px > cam.r_min_px
    sim = type(sim)(**{**{f: getattr(sim, f) for f in sim.__dataclass_fields__}, "n_frames": 6})
    out = write_simulation(sim, tmp_path / "wide")
    seq = read_sequence(out)  # the camera file with a rim beyond the horizon reads back
    assert seq.camera.r_max_px == cam.r_max_px
    # beyond the horizon every ray goes up (it meets a wall above the focus or the ceiling, never the floor), and
    # the renderer draws those walls: the ring is lit, not the dark rim outside the annulus
    rays = make_rays(cam, width=seq.width, height=seq.height)
    v, u = np.mgrid[0 : rays.dz.shape[0], 0 : rays.dz.shape[1]]
    s = rays.supersample
    rs = np.hypot((u + 0.5) / s - 0.5 - cam.cx, (v + 0.5) / s - 0.5 - cam.cy)
    beyond = (rs > cam.horizon_px + 0.5) & (rs < cam.r_max_px - 0.5)
    assert beyond.sum() > 100 and (rays.dz[beyond] > 0).all() and np.isinf(rays.t_floor[beyond]).all()
    img = seq.image(0).astype(float)
    v, u = np.mgrid[0 : img.shape[0], 0 : img.shape[1]]
    r = np.hypot(u - cam.cx, v - cam.cy)
    ring = (r > cam.horizon_px + 2) & (r < cam.r_max_px - 2)
    rim = r > cam.r_max_px + 3
    assert img[ring].mean() > img[rim].mean() + 20
    # the floor boundary scan stops at the floor's end, so every boundary point has a floor point
    grid = RayGrid.build(cam)
    assert grid.radius_px[-1] <= cam.floor_r_max_px < cam.horizon_px
    far = float(cam.range_m(np.array(cam.floor_r_max_px)))
    for method in ("probabilistic", "paper"):
        out = run_sequence(seq, method)
        assert len(out) == 6
        for _, _, dets in out:
            assert all(math.isfinite(d.range_m) and d.range_m <= far + 1e-6 for d in dets)


def test_wide_mirrors_are_drawn_apart_from_every_other_factor():
    """The wide rim comes last from the effects' stream: a seed drawn without it is the seed it was, and with it only
    the rim (and the bin that names it) differ."""
    from probdet.sim.random_draw import draw_factors

    never = parse_random_ranges({"camera": {"p_wide": 0.0}})
    always = parse_random_ranges({"camera": {"p_wide": 1.0}})
    for seed in range(12):
        a, b = draw_factors(seed, never), draw_factors(seed, always)
        assert a["bins"]["wide_mirror"] == 0
        ca, cb = dict(a["camera"]), dict(b["camera"])
        if b["bins"]["wide_mirror"]:
            assert cb["r_max_px"] > cb["horizon_px"] > ca["r_max_px"]
        for k in ("r_max_px", "horizon_fraction"):
            ca.pop(k), cb.pop(k)
        assert ca == cb
        for group in ("ego", "room", "statics", "movers", "odometry", "light"):
            assert a[group] == b[group], (seed, group)
    # the defaults draw a wide rim with probability p_wide on the seeds whose image leaves room for one: those
    # wide with p_wide = 1 (the same stream, so the defaults' wide seeds are among them), about 15 % of them
    wide_always = [s for s in range(100, 250) if draw_factors(s, always)["bins"]["wide_mirror"]]
    wide = [s for s in range(100, 250) if draw_factors(s)["bins"]["wide_mirror"]]
    assert set(wide) <= set(wide_always) and len(wide_always) >= 30
    n, p = len(wide_always), 0.15
    assert abs(len(wide) - n * p) <= 3 * math.sqrt(n * p * (1 - p))
