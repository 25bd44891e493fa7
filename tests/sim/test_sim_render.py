"""Renderer: rays agree with eq. 10, annulus masking, analytic shapes where the camera model says."""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest

from probdet.sim.actors import OtherRobot
from probdet.sim.motion import Route, Waypoint
from probdet.sim.render import bake_contact_shadows, image_bbox, lift_to_sphere, make_rays, render_frame
from probdet.sim.scene import Box, Cylinder, Light, Room, Scene, StaticObstacle
from probdet.sim.texture import FloorSpec, make_floor_texture, make_wall_texture

FLOOR = (150.0, 150.0, 150.0)


def plain_scene(obstacles: tuple[StaticObstacle, ...] = ()) -> Scene:
    """Uniform grey floor, red walls far away, one overhead light."""
    rng = np.random.default_rng(7)
    room = Room(-6.0, 6.0, -6.0, 6.0)
    spec = FloorSpec(pattern="carpet", colours_bgr=(FLOOR,), blotch=0.0, speckle=0.0)
    tex = make_floor_texture(spec, (room.x0, room.x1, room.y0, room.y1), rng)
    walls = tuple(make_wall_texture(12.0, 2.5, (60.0, 60.0, 200.0), rng) for _ in range(4))
    return Scene(
        room=room,
        floor=tex,
        walls=walls,
        light=Light(direction=(0.0, 0.0, 1.0)),
        ceiling_bgr=(230.0, 230.0, 230.0),
        obstacles=obstacles,
        actors=(),
    )


def quiet(rays, scene, pose=(0.0, 0.0, 0.0), **kw):
    kw.setdefault("gain_bgr", np.ones(3))
    return render_frame(
        rays,
        scene,
        np.asarray(pose, dtype=float),
        0.0,
        noise_sigma=kw.pop("noise", 0.0),
        rng=np.random.default_rng(0),
        blur_px=kw.pop("blur", 0.0),
        shadows=kw.pop("shadows", False),
        **kw,
    )


def annulus_pixels(camera, n, rng):
    r = rng.uniform(camera.r_min_px, camera.r_max_px, n)
    a = rng.uniform(-math.pi, math.pi, n)
    return np.stack([camera.cx + r * np.cos(a), camera.cy + r * np.sin(a)], axis=1)


@pytest.mark.parametrize("shift", [(0.0, 0.0, 1.0), (2.5, -1.7, 0.9), (-3.0, 2.0, 1.1)])
def test_points_on_each_ray_project_back_to_its_pixel(camera, rng, shift):
    cam = camera.with_params(cx=camera.cx + shift[0], cy=camera.cy + shift[1], f=camera.f * shift[2])
    uv = annulus_pixels(cam, 200, rng)
    d = lift_to_sphere(uv, cam)
    np.testing.assert_allclose(np.linalg.norm(d, axis=1), 1.0, atol=1e-12)
    assert np.all(d[:, 2] < 0)  # every annulus ray of this camera looks down
    for height_m in (0.0, 0.3, 0.9):  # floor, knee, hip: eq. 10 holds for any height
        t = (cam.h - height_m) / -d[:, 2]
        pts = np.column_stack([t * d[:, 0], t * d[:, 1], cam.Z + height_m + np.zeros(len(t))])
        np.testing.assert_allclose(cam.project(pts), uv, atol=1e-6)


def test_floor_hits_equal_the_closed_form_inverse(camera):
    rays = make_rays(camera)
    s = rays.supersample
    j, i = np.nonzero(rays.inside_ss[..., 0])
    pick = np.linspace(0, len(j) - 1, 500).astype(int)
    uv = np.column_stack([(i[pick] + 0.5) / s - 0.5, (j[pick] + 0.5) / s - 0.5])
    expect = camera.floor_point(uv).points_robot_m
    np.testing.assert_allclose(rays.floor_robot[j[pick], i[pick]], expect, atol=2e-5)  # float32 table


def test_black_outside_the_annulus_and_flat_floor_inside(camera):
    rays = make_rays(camera)
    img = quiet(rays, plain_scene(), noise=3.0)
    vv, uu = np.mgrid[0 : camera.height, 0 : camera.width]
    r = np.hypot(uu - camera.cx, vv - camera.cy)
    outside = (r > camera.r_max_px + 1.0) | (r < camera.r_min_px - 1.0)
    assert np.all(img[outside] == 0)
    flat = quiet(rays, plain_scene())
    ring = (r > camera.r_min_px + 2) & (r < 0.7 * camera.r_max_px)
    vig = 1.0 - 0.12 * (r[ring] / camera.r_max_px) ** 2
    np.testing.assert_allclose(flat[ring][:, 1], FLOOR[1] * vig, atol=1.0)
    half = quiet(rays, plain_scene(), gain_bgr=np.array([0.5, 0.5, 0.5]))
    np.testing.assert_allclose(half[ring].astype(float), flat[ring] * 0.5, atol=1.0)


def _red_cylinder(x, y, r=0.2, h=1.5):
    cyl = Cylinder(x=x, y=y, radius=r, z0=0.0, z1=h, colour_bgr=(20.0, 20.0, 220.0))
    return StaticObstacle("c", "other", x, y, r, (cyl,))


@pytest.mark.parametrize("pose", [(0.0, 0.0, 0.0), (1.0, -0.5, 0.7)])
def test_a_cylinder_appears_at_its_bearing_and_foot_radius(camera, pose):
    rays = make_rays(camera)
    # the cylinder at 1.7 m, bearing 28 degrees, in the robot frame of ``pose``
    rng_m, bearing = 1.7, math.radians(28.0)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    xr, yr = rng_m * math.cos(bearing), rng_m * math.sin(bearing)
    xw, yw = pose[0] + c * xr - s * yr, pose[1] + s * xr + c * yr
    img = quiet(rays, plain_scene((_red_cylinder(xw, yw),)), pose=pose).astype(int)
    red = (img[..., 2] > 80) & (img[..., 2] > 2 * img[..., 1])
    vv, uu = np.nonzero(red)
    az = np.arctan2(vv - camera.cy, uu - camera.cx)
    mean_az = math.atan2(np.sin(az).mean(), np.cos(az).mean())
    assert abs(math.degrees(mean_az) - 28.0) < 1.0
    r_px = np.hypot(uu - camera.cx, vv - camera.cy)
    near = float(camera.radius_px(np.array(rng_m - 0.2))[()])  # nearest point of the footprint
    assert abs(r_px.min() - near) < 1.5
    # the point inside the footprint, a little above the floor, is imaged red
    u, v = camera.project(np.array([[xr * 0.95, yr * 0.95, camera.Z + 0.05]]))[0]
    assert red[int(round(v)), int(round(u))]


def test_the_nearest_surface_wins(camera):
    rays = make_rays(camera)
    box = Box(x=1.0, y=0.0, yaw=0.3, half_x=0.2, half_y=0.2, z0=0.0, z1=0.4, colour_bgr=(30.0, 200.0, 30.0))
    green = StaticObstacle("b", "box", 1.0, 0.0, box.radius, (box,))
    u, v = camera.project(np.array([[1.8, 0.0]]))[0]  # floor point behind the box, seen over it?
    pix = (int(round(v)), int(round(u)))
    # the ray to (1.8, 0, 0) passes x = 1.2 at height 1.04 * (1 - 1.2 / 1.8) = 0.35 m < 0.4 m: blocked
    front = quiet(rays, plain_scene((green, _red_cylinder(2.0, 0.0))))[pix]
    assert front[1] > 80 and front[2] < 60
    behind = quiet(
        rays,
        plain_scene(
            (
                _red_cylinder(1.0, 0.0, r=0.25),
                StaticObstacle(
                    "b", "box", 2.0, 0.0, box.radius, (Box(2.0, 0.0, 0.3, 0.2, 0.2, 0.0, 0.4, (30.0, 200.0, 30.0)),)
                ),
            )
        ),
    )[pix]
    assert behind[2] > 80 and behind[1] < 60


def test_contact_shadows_darken_the_floor_next_to_objects(camera):
    rays = make_rays(camera)
    ob = _red_cylinder(1.5, 0.0)
    scene = plain_scene((ob,))
    baked = replace(scene, floor=bake_contact_shadows(scene.floor, list(ob.primitives)))
    robot = OtherRobot("r", Route((Waypoint(-1.5, 0.0),)), body_radius_m=0.2)  # standing still
    with_actor = replace(scene, obstacles=(), actors=(robot,))
    plain = quiet(rays, scene)
    for x, img in ((1.5, quiet(rays, baked)), (-1.5, quiet(rays, with_actor, shadows=True))):
        near = camera.project(np.array([[x, 0.26]]))[0]  # 3-6 cm beside the footprint
        far = camera.project(np.array([[0.0, -1.5]]))[0]  # far from it: untouched
        pn = (int(round(near[1])), int(round(near[0])))
        pf = (int(round(far[1])), int(round(far[0])))
        assert int(img[pn][1]) < int(plain[pn][1]) - 15
        assert np.array_equal(img[pf], plain[pf])


def test_bounding_box_covers_the_drawn_object(camera):
    rays = make_rays(camera)
    for x, y, r in ((0.6, 0.4, 0.2), (2.5, -1.0, 0.3), (-1.0, 1.2, 0.5)):
        img = quiet(rays, plain_scene((_red_cylinder(x, y, r),)))
        j0, j1, i0, i1 = image_bbox(rays, (x, y), r, 0.0, 1.5)
        s = rays.supersample
        vv, uu = np.nonzero((img[..., 2] > 80) & (img[..., 2] > 2 * img[..., 1].astype(int)))
        assert uu.size > 10
        assert uu.min() >= i0 // s and uu.max() <= i1 // s and vv.min() >= j0 // s and vv.max() <= j1 // s


def test_wall_texels_are_interpolated_not_picked():
    from probdet.sim.shapes import _bilinear_texel

    img = np.zeros((2, 3, 3), dtype=np.uint8)
    img[0, :, 0] = [0, 100, 200]  # along the wall
    img[1, :, 0] = [50, 150, 250]  # one texel up
    at = _bilinear_texel(img, np.array([0.5, 1.5, 1.0, 2.0, 1.5, 9.0]), np.array([0.5, 0.5, 0.5, 0.5, 1.0, 0.5]))
    # texel centres are exact, between them the colour is the mean, outside the texture the edge holds
    np.testing.assert_allclose(at[:, 0], [0.0, 100.0, 50.0, 150.0, 125.0, 200.0], atol=1e-4)
