"""Glossy floors, cast shadows, motion blur and planks, checked against geometry computed apart."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from probdet.errors import InputError
from probdet.sim.actors import Person
from probdet.sim.cast_shadows import bake_cast_shadows, shadow_darkening
from probdet.sim.gloss import Gloss
from probdet.sim.motion import Route, Waypoint
from probdet.sim.random_draw import draw_factors
from probdet.sim.random_ranges import parse_random_ranges
from probdet.sim.render import make_rays, render_frame
from probdet.sim.scene import Cylinder, Light, StaticObstacle
from probdet.sim.simulation import SensorSpec
from probdet.sim.texture import FloorSpec, make_floor_texture
from tests.sim.test_sim_render import plain_scene, quiet


def _mirror_point(focus_xy: np.ndarray, h: float, lamp: np.ndarray) -> np.ndarray:
    """Where a flat mirror shows the lamp to the eye: on the segment eye-lamp' (lamp mirrored below the floor)."""
    return focus_xy + (lamp[:2] - focus_xy) * h / (h + lamp[2])


@pytest.mark.parametrize("pose", [(0.0, 0.0, 0.0), (0.3, -0.2, 0.7)])
def test_a_lamps_highlight_sits_at_the_mirror_point_and_moves_with_the_viewer(camera, pose):
    rays = make_rays(camera)
    lamp = np.array([1.2, 0.5, 2.5])
    base = plain_scene()
    glossy = replace(base, gloss=Gloss(lamps_m=(tuple(lamp),), strength=120.0, spread_rad=0.03))
    diff = quiet(rays, glossy, pose).astype(float).sum(axis=2) - quiet(rays, base, pose).astype(float).sum(axis=2)
    assert diff.min() >= -1.0 and diff.max() > 100.0
    v, u = np.unravel_index(np.argmax(diff), diff.shape)
    x, y, th = pose
    s_world = _mirror_point(np.array([x, y]), camera.h, lamp)  # the default camera's axis is the robot's centre
    c, s = math.cos(th), math.sin(th)
    rel = np.array([c * (s_world[0] - x) + s * (s_world[1] - y), -s * (s_world[0] - x) + c * (s_world[1] - y)])
    uv = camera.project(rel[None, :])[0]
    assert math.hypot(u - uv[0], v - uv[1]) < 1.5


def test_highlights_only_brighten_the_floor_and_stop_at_objects(camera):
    rays = make_rays(camera)
    lamp = (1.2, 0.0, 2.5)
    s_world = _mirror_point(np.zeros(2), camera.h, np.array(lamp))
    post = Cylinder(x=float(s_world[0]), y=0.0, radius=0.08, z0=0.0, z1=0.9, colour_bgr=(40.0, 40.0, 40.0))
    obs = StaticObstacle("c1", "box", post.x, post.y, post.radius, (post,))
    base = plain_scene((obs,))
    glossy = replace(base, gloss=Gloss(lamps_m=(lamp,), strength=120.0, spread_rad=0.03))
    a, b = quiet(rays, base).astype(float), quiet(rays, glossy).astype(float)
    uv = camera.project(s_world[None, :])[0]
    u, v = int(round(uv[0])), int(round(uv[1]))
    assert abs(b[v, u] - a[v, u]).max() <= 2.0  # the post hides the mirror point: no highlight on it


def test_gloss_refuses_impossible_lamps():
    with pytest.raises(InputError, match="lamp"):
        Gloss(lamps_m=((0.0, 0.0, -1.0),), strength=50.0, spread_rad=0.1)
    with pytest.raises(InputError, match="spread"):
        Gloss(lamps_m=((0.0, 0.0, 2.0),), strength=50.0, spread_rad=0.0)


def _ray_hits_cylinder(q: np.ndarray, light: np.ndarray, cyl: Cylinder) -> np.ndarray:
    """Independent ray test: does the ray from floor point q (N, 2) toward the light pass through the cylinder?"""
    # solve |q + t l_xy - c| = r for t, keep hits with t l_z in [z0, z1]
    d = light[:2]
    p = q - np.array([cyl.x, cyl.y])
    a = d @ d
    b = 2 * p @ d
    cc = (p * p).sum(axis=1) - cyl.radius**2
    disc = b * b - 4 * a * cc
    hit = np.zeros(len(q), dtype=bool)
    ok = disc >= 0
    t0 = (-b[ok] - np.sqrt(disc[ok])) / (2 * a)
    t1 = (-b[ok] + np.sqrt(disc[ok])) / (2 * a)
    z_lo, z_hi = t0 * light[2], t1 * light[2]
    hit[ok] = (z_hi >= cyl.z0) & (z_lo <= cyl.z1)
    return hit


def test_baked_cast_shadow_matches_a_ray_trace_toward_the_light():
    light = Light(direction=(0.5, 0.2, 0.84), ambient=0.6, diffuse=0.45)
    cyl = Cylinder(x=1.0, y=0.5, radius=0.15, z0=0.0, z1=1.2, colour_bgr=(50.0, 50.0, 50.0))
    spec = FloorSpec(pattern="carpet", colours_bgr=((150.0, 150.0, 150.0),), blotch=0.0, speckle=0.0)
    tex = make_floor_texture(spec, (-1.0, 3.0, -1.5, 2.5), np.random.default_rng(0))
    shaded = bake_cast_shadows(tex, [cyl], light, strength=1.0)
    res = tex.resolution_m
    h, w = tex.fine.shape[:2]
    jj, ii = np.mgrid[0:h, 0:w]
    q = np.stack([tex.origin_m[0] + (ii + 0.5) * res, tex.origin_m[1] + (jj + 0.5) * res], -1).reshape(-1, 2)
    ratio = shaded.fine[..., 0].astype(float).ravel() / tex.fine[..., 0].astype(float).ravel()
    l_unit = light.unit()
    hit = _ray_hits_cylinder(q, l_unit, cyl)
    # away from the edges (the penumbra, 2-8 cm): in the shadow only the ambient light is left
    fat = replace(cyl, radius=cyl.radius + 0.1, z1=cyl.z1 + 0.1)
    thin = replace(cyl, radius=max(cyl.radius - 0.06, 0.01), z1=cyl.z1 - 0.12)
    deep, clear = _ray_hits_cylinder(q, l_unit, thin), ~_ray_hits_cylinder(q, l_unit, fat)
    expected = 1.0 - shadow_darkening(light, 1.0)
    assert hit.sum() > 500 and deep.sum() > 200
    np.testing.assert_allclose(ratio[deep], expected, atol=0.02)
    np.testing.assert_allclose(ratio[clear], 1.0, atol=0.01)


def _at(rays, scene, t_s):
    pose = np.zeros(3)
    return render_frame(
        rays, scene, pose, t_s, gain_bgr=np.ones(3), noise_sigma=0.0, rng=np.random.default_rng(0), blur_px=0.0
    )


def test_a_walking_persons_shadow_moves_with_them(camera):
    rays = make_rays(camera)
    light = Light(direction=(-0.5, 0.0, 0.87), ambient=0.6, diffuse=0.45)  # shadows fall toward +x
    route = Route((Waypoint(1.2, -1.0), Waypoint(1.2, 1.0, speed_m_s=1.0)))
    person = Person("p1", route, height_m=1.7)
    base = replace(plain_scene(), actors=(person,), light=light)
    with_shadow = replace(base, cast_shadow_strength=1.0)
    out = []
    for t in (0.5, 1.5):
        a = _at(rays, base, t).astype(float)[..., 0]
        b = _at(rays, with_shadow, t).astype(float)[..., 0]
        dark = (a - b) > 10
        assert dark.sum() > 20 and (b <= a + 1).all()
        vv, uu = np.nonzero(dark)
        xy = camera.floor_point(np.stack([uu, vv], 1).astype(float)).points_robot_m
        out.append(np.median(xy, axis=0))
    # the shadow lies beyond the person (toward +x) and follows them 1 m along y
    assert out[0][0] > 1.2 and out[1][0] > 1.2
    assert abs((out[1][1] - out[0][1]) - 1.0) < 0.15


def test_motion_blur_averages_the_exposure_and_a_still_scene_stays_sharp(camera):
    rays = make_rays(camera)
    post = Cylinder(x=1.5, y=0.0, radius=0.1, z0=0.0, z1=0.9, colour_bgr=(30.0, 30.0, 200.0))
    scene = plain_scene((StaticObstacle("c1", "box", post.x, post.y, post.radius, (post,)),))
    sharp = quiet(rays, scene, (0.0, 0.0, 0.2))
    still = quiet(rays, scene, (0.0, 0.0, 0.2), exposure=(np.tile([0.0, 0.0, 0.2], (3, 1)), np.zeros(3)))
    assert np.abs(still.astype(int) - sharp.astype(int)).max() <= 1
    poses = np.array([[0.0, 0.0, 0.2 - d] for d in (0.02, 0.01, 0.0)])
    blurred = quiet(rays, scene, poses[-1], exposure=(poses, np.zeros(3))).astype(float)
    parts = [quiet(rays, scene, p).astype(float) for p in poses]
    assert np.abs(blurred - np.mean(parts, axis=0)).max() <= 1.0
    assert np.abs(blurred - sharp).max() > 20  # the post's edges are smeared by the turn


def test_exposure_is_checked():
    with pytest.raises(InputError, match="exposure_s"):
        SensorSpec(exposure_s=0.5)


def test_planks_run_along_x():
    spec = FloorSpec(pattern="planks", colours_bgr=((100.0, 130.0, 170.0),), tile_m=0.15, tile_jitter=0.08)
    g = make_floor_texture(spec, (0.0, 4.0, 0.0, 3.0), np.random.default_rng(2)).fine[..., 0].astype(float)
    lag = 5  # 5 cm
    along = np.mean(np.abs(g[:, lag:] - g[:, :-lag]))
    across = np.mean(np.abs(g[lag:, :] - g[:-lag, :]))
    assert across > 1.3 * along


def test_effects_leave_the_rest_of_the_draw_as_it_was():
    off = parse_random_ranges({"room": {"p_glossy": 0.0}, "light": {"p_cast_shadows": 0.0, "p_motion_blur": 0.0}})
    on = parse_random_ranges({"room": {"p_glossy": 1.0}, "light": {"p_cast_shadows": 1.0, "p_motion_blur": 1.0}})
    for seed in range(5):
        a, b = draw_factors(seed, off), draw_factors(seed, on)
        assert a["room"]["gloss"] is None and a["light"]["exposure_ms"] == 0 and a["light"]["cast_shadow_strength"] == 0
        assert (
            b["room"]["gloss"] is not None and b["light"]["exposure_ms"] >= 4 and b["light"]["cast_shadow_strength"] > 0
        )
        for f in (a, b):
            f["room"].pop("gloss")
            for k in ("exposure_ms", "cast_shadow_strength"):
                f["light"].pop(k)
            for k in ("glossy_floor", "cast_shadows", "exposure_ms"):
                f["bins"].pop(k)
        assert a == b
