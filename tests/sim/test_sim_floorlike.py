"""Scene features for the paper's conditions render what they claim (colour distance to the floor)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from probdet.errors import InputError
from probdet.io.sequence import read_sequence
from probdet.sim.floorlike import add_base_band, colour_at_distance, paint_skirting, slow_light_drift
from probdet.sim.render import make_rays, render_frame
from probdet.sim.scenarios import SCENARIOS, paper_conditions
from probdet.sim.scene import Box, Cylinder, Light, Room, Scene, StaticObstacle
from probdet.sim.texture import FloorSpec, WallTexture, make_floor_texture

FLOOR = (150.0, 160.0, 170.0)
WALL = (60.0, 200.0, 90.0)


def _scene(room: Room, walls, obstacles=()) -> Scene:
    spec = FloorSpec(pattern="carpet", colours_bgr=(FLOOR,), tile_jitter=0.0, blotch=0.0, speckle=0.0)
    tex = make_floor_texture(
        spec, (room.x0 - 0.05, room.x1 + 0.05, room.y0 - 0.05, room.y1 + 0.05), np.random.default_rng(0)
    )
    light = Light(direction=(0.5, 0.2, 0.84), ambient=0.6, diffuse=0.45)
    return Scene(
        room=room,
        floor=tex,
        walls=walls,
        light=light,
        ceiling_bgr=(220.0, 220.0, 220.0),
        obstacles=tuple(obstacles),
        actors=(),
    )


def _render(camera, scene):
    rays = make_rays(camera)
    img = render_frame(
        rays, scene, np.zeros(3), 0.0, gain_bgr=np.ones(3), noise_sigma=0.0, rng=np.random.default_rng(1), blur_px=0.0
    ).astype(float)
    return img, rays.inside[..., 0]


def _changed_distance(a, b) -> tuple[int, float]:
    """Pixels where the feature changed the image fully (away from blended edges), and the median
    BGR distance of their colour in ``b`` to the floor colour as rendered at the same image radius
    (the renderer's vignetting scales both alike)."""
    (ia, _), (ib, vig) = a, b
    change = np.linalg.norm(ia - ib, axis=2)
    core = change > 0.8 * change.max()
    floor = np.asarray(FLOOR)[None, :] * vig[core][:, None]
    return int(core.sum()), float(np.median(np.linalg.norm(ib[core] - floor, axis=1) / vig[core]))


def test_colour_at_distance_is_exact():
    rng = np.random.default_rng(5)
    for c in (0.0, 5.0, 20.0, 60.0):
        col = colour_at_distance(np.asarray(FLOOR), c, rng)
        assert abs(np.linalg.norm(np.asarray(col) - FLOOR) - c) < 1e-9
    with pytest.raises(InputError):
        colour_at_distance(np.asarray(FLOOR), -1.0, rng)
    with pytest.raises(InputError):  # no direction fits 200 grey levels from a corner of the cube
        colour_at_distance(np.zeros(3), 500.0, rng)


@pytest.mark.parametrize("contrast", [6.0, 12.0, 30.0])
def test_skirting_renders_at_its_contrast_to_the_floor(camera, contrast):
    room = Room(-1.4, 1.6, -1.5, 1.3, wall_height_m=2.5)
    plain = WallTexture(np.broadcast_to(np.asarray(WALL, np.uint8), (125, 200, 3)).copy(), 0.02)
    scene = _scene(room, (plain,) * 4)
    colour = colour_at_distance(np.asarray(FLOOR), contrast, np.random.default_rng(2))
    walls = tuple(paint_skirting(w, colour, 0.3) for w in scene.walls)
    n, d = _changed_distance(_render(camera, scene), _render(camera, replace(scene, walls=walls)))
    assert n > 200  # the skirting is seen all round
    assert abs(d - contrast) < 1.5  # rendered skirting vs rendered floor, within 8-bit rounding


@pytest.mark.parametrize("contrast", [10.0, 25.0])
def test_base_band_renders_at_its_contrast_on_every_face(camera, contrast):
    room = Room(-3.0, 3.0, -3.0, 3.0)
    plain = WallTexture(np.broadcast_to(np.asarray(WALL, np.uint8), (125, 200, 3)).copy(), 0.02)
    box = Box(x=1.2, y=0.3, yaw=0.4, half_x=0.25, half_y=0.2, z0=0.0, z1=0.8, colour_bgr=(40.0, 70.0, 160.0))
    pillar = Cylinder(x=-0.9, y=-1.0, radius=0.2, z0=0.0, z1=2.4, colour_bgr=(160.0, 80.0, 40.0))
    obs = (
        StaticObstacle("o1", "box", 1.2, 0.3, box.radius, (box,)),
        StaticObstacle("o2", "other", -0.9, -1.0, 0.2, (pillar,)),
    )
    colour = colour_at_distance(np.asarray(FLOOR), contrast, np.random.default_rng(3))
    banded = tuple(add_base_band(o, colour, 0.2) for o in obs)
    assert len(banded[0].primitives) == 2 and banded[0].primitives[0].z1 == pytest.approx(0.2)
    assert banded[1].primitives[0].z_split == pytest.approx(0.2)
    scene = _scene(room, (plain,) * 4, obs)
    n, d = _changed_distance(_render(camera, scene), _render(camera, replace(scene, obstacles=banded)))
    assert n > 50
    assert abs(d - contrast) < 1.5


def test_slow_light_drift_spans_the_run():
    ch = slow_light_drift(8.0, 0.95)
    np.testing.assert_allclose(ch.factor(0.0), 1.0)
    np.testing.assert_allclose(ch.factor(8.0), 0.95)
    assert 0.95 < ch.factor(4.0)[0] < 1.0


def _band_colour(ob: StaticObstacle) -> np.ndarray:
    p = ob.primitives[0]
    return np.asarray(p.colour_bgr if isinstance(p, Box) else p.lower_bgr, dtype=float)


def test_paper_conditions_contrast_sweep_keeps_the_layout_and_sets_the_contrast():
    """Every band lies ``contrast`` from one floor colour: with the same draws at contrast 40, each
    band moves along its own direction by 40 - c, which gives the seed's c and the floor colour."""
    a, b = paper_conditions(3), paper_conditions(3, contrast=40.0)
    assert [(o.x, o.y, o.radius) for o in a.scene.obstacles] == [(o.x, o.y, o.radius) for o in b.scene.obstacles]
    assert len(a.scene.obstacles) >= 3
    ca = np.array([_band_colour(o) for o in a.scene.obstacles])
    cb = np.array([_band_colour(o) for o in b.scene.obstacles])
    step = np.linalg.norm(cb - ca, axis=1)
    c = 40.0 - step
    assert 14.0 <= c.min() and c.max() <= 24.0 and np.ptp(c) < 1e-6  # one contrast, in the designed range
    centre = ca - c[:, None] * (cb - ca) / step[:, None]
    assert np.ptp(centre, axis=0).max() < 1e-6  # one floor colour for all bands
    med = np.median(a.scene.floor.fine.reshape(-1, 3), axis=0)
    assert np.linalg.norm(med - centre[0]) < 8.0  # ... which is the floor's (texture median within 8)
    assert a.sensor.change is not None and 0.93 < a.sensor.change.factor_bgr[0] < 1.07


def test_paper_conditions_is_deterministic_and_readable(tmp_path):
    sc = SCENARIOS["table2_paper_conditions"]
    one = sc(4, tmp_path / "a", duration_s=0.4)
    two = sc(4, tmp_path / "b", duration_s=0.4)
    files = sorted(p.relative_to(one) for p in one.rglob("*") if p.is_file())
    assert files and files == sorted(p.relative_to(two) for p in two.rglob("*") if p.is_file())
    assert all((one / f).read_bytes() == (two / f).read_bytes() for f in files)
    seq = read_sequence(one)
    assert len(seq) == 12
