"""Ground truth agrees with the pictures, and floor points move as the true poses predict (LK).

Ground-truth positions come from the routes and true poses; the pictures come from the ray
caster. The camera model (eq. 10) links the two independently of the renderer.
"""

from __future__ import annotations

import math
from dataclasses import replace

import cv2
import numpy as np

from probdet.geometry import rot2
from probdet.sim.actors import Person
from probdet.sim.render import make_rays, render_frame
from probdet.sim.scenarios import SCENARIOS
from probdet.sim.simulation import groundtruth_rows, true_poses


def _render(sim, rays, pose, t, scene=None):
    return render_frame(
        rays,
        scene or sim.scene,
        pose,
        t,
        gain_bgr=np.ones(3),
        noise_sigma=0.0,
        rng=np.random.default_rng(0),
        blur_px=0.0,
        shadows=False,
    ).astype(int)


def _object(sim, oid, t):
    """(body probes: (K, 2) world xy [m] with their (K,) bottom heights, all primitives) of ``oid``."""
    actor = next((a for a in sim.scene.actors if a.object_id == oid), None)
    if isinstance(actor, Person):
        legs = actor.legs(t)
        return np.array([[leg.x, leg.y] for leg in legs]), np.array([leg.z0 for leg in legs]), actor.primitives(t)
    prims = actor.primitives(t) if actor else next(o for o in sim.scene.obstacles if o.object_id == oid).primitives
    # solid parts standing on the floor (a table's 5 cm legs are too thin to probe at 320x240)
    body = [
        p for p in prims if p.z0 < 0.05 and min(p.radius, getattr(p, "half_x", 1.0), getattr(p, "half_y", 1.0)) >= 0.04
    ]
    return np.array([[p.x, p.y] for p in body]).reshape(-1, 2), np.array([p.z0 for p in body]), prims


def _probe_pixels(cam, xy_robot, z0):
    """Pixel of each probe at the highest height in [z0 + 0.03, z0 + 0.3] m still inside the annulus."""
    out = []
    for (x, y), z in zip(xy_robot, z0, strict=True):
        heights = np.linspace(z + 0.3, z + 0.03, 10)
        uv = cam.project(np.column_stack([np.full(10, x), np.full(10, y), cam.Z + heights]))
        r = np.hypot(uv[:, 0] - cam.cx, uv[:, 1] - cam.cy)
        inside = np.flatnonzero(r < cam.r_max_px - 1.0)
        if inside.size:
            out.append(uv[inside[0]])
    return out


def _occluded(row, rows):
    """Whether another footprint circle overlaps ``row``'s bearing interval nearer the robot."""
    d = math.hypot(row["x"], row["y"])
    b = math.atan2(row["y"], row["x"])
    hw = math.asin(min(1.0, row["radius"] / d))
    for o in rows:
        if o is row:
            continue
        do = math.hypot(o["x"], o["y"])
        gap = abs((math.atan2(o["y"], o["x"]) - b + math.pi) % (2 * math.pi) - math.pi)
        if do - o["radius"] < d and gap < hw + math.asin(min(1.0, o["radius"] / do)):
            return True
    return False


def _colour_residual(pixel, albedos):
    """Smallest distance [grey levels] from ``pixel`` to any albedo scaled by a shading factor."""
    best = np.inf
    for a in albedos:
        a = np.asarray(a, dtype=float)
        k = float(np.clip(pixel @ a / (a @ a), 0.3, 1.5))
        best = min(best, float(np.linalg.norm(pixel - k * a)))
    return best


def test_groundtruth_objects_are_where_the_pictures_show_them(camera):
    checked = colour_checked = 0
    kinds = set()
    for name, seed in (("table2_pass_robot", 0), ("p1", 1), ("p4", 2), ("static_drive", 3)):
        sim = SCENARIOS[name].build(seed)
        P = true_poses(sim)
        rows = groundtruth_rows(sim, P)
        rays = make_rays(sim.camera)
        cam = sim.camera
        for k in (60, 120, 180):
            t = float(sim.times()[k])
            img = _render(sim, rays, P[k], t)
            here = [r for r in rows if r["frame"] == k]
            in_view = [r for r in here if 0.9 < math.hypot(r["x"], r["y"]) < 3.2 and not _occluded(r, here)]
            for r in in_view:
                oid = r["object_id"]
                # 1. the object's colour is at the pixel of its body, projected with eq. 10
                xy_w, z0, prims = _object(sim, oid, t)
                rel = (xy_w - P[k, :2]) @ rot2(P[k, 2])  # world -> robot frame (true pose)
                albedos = [p.colour_bgr for p in prims] + [c for p in prims if (c := getattr(p, "lower_bgr", None))]
                probes = _probe_pixels(cam, rel, z0)
                hits = sum(
                    _colour_residual(img[int(round(v)), int(round(u))].astype(float), albedos) < 12.0 for u, v in probes
                )
                assert hits >= 1 or not len(xy_w), (name, k, oid)
                colour_checked += hits >= 1
                # 2. removing the object changes the picture around its ground-truth bearing
                if oid.startswith("o"):
                    scene = replace(sim.scene, obstacles=tuple(o for o in sim.scene.obstacles if o.object_id != oid))
                else:
                    scene = replace(sim.scene, actors=tuple(a for a in sim.scene.actors if a.object_id != oid))
                diff = np.abs(img - _render(sim, rays, P[k], t, scene)).max(axis=2) > 2  # noise-free: any change
                vv, uu = np.nonzero(diff)
                assert uu.size > 5, (name, k, oid)
                az = np.arctan2(vv - cam.cy, uu - cam.cx)
                seen = math.degrees(math.atan2(np.sin(az).mean(), np.cos(az).mean()))
                truth = math.degrees(math.atan2(r["y"], r["x"]))
                err = (seen - truth + 180.0) % 360.0 - 180.0
                assert abs(err) < 4.0, (name, k, oid, seen, truth)
                # 3. the footprint centre's image radius lies within the object's radial extent
                rad = np.hypot(uu - cam.cx, vv - cam.cy)
                r_px = float(cam.radius_px(np.array(math.hypot(r["x"], r["y"])))[()])
                assert rad.min() - 2.0 <= r_px <= rad.max() + 2.0, (name, k, oid)
                checked += 1
                kinds.add(r["kind"])
    assert checked >= 12 and colour_checked >= 10
    assert {"person", "robot", "box"} <= kinds


def test_lucas_kanade_tracks_the_floor_as_the_true_poses_predict():
    sim = SCENARIOS["static_drive"].build(0)
    sim = replace(sim, scene=replace(sim.scene, obstacles=(), actors=()))  # floor and walls only
    P = true_poses(sim)
    rays = make_rays(sim.camera)
    cam = sim.camera
    rng = np.random.default_rng(3125)
    errors, flows = [], []
    for k in (15, 40):  # the robot drives straight at full speed
        assert abs(P[k + 1, 2] - P[k, 2]) < 1e-9 and abs(P[k + 1, 0] - P[k, 0]) > 0.009
        g0, g1 = (
            cv2.cvtColor(
                render_frame(
                    rays,
                    sim.scene,
                    P[j],
                    j / sim.fps,
                    gain_bgr=sim.sensor.gain(0.0),
                    noise_sigma=sim.sensor.noise_sigma,
                    rng=rng,
                ),
                cv2.COLOR_BGR2GRAY,
            )
            for j in (k, k + 1)
        )
        vv, uu = np.mgrid[0 : cam.height, 0 : cam.width]
        lo, hi = cam.radius_px(np.array([0.4, 3.0]))  # floor seen at 0.4-3 m, clear of the walls
        r = np.hypot(uu - cam.cx, vv - cam.cy)
        mask = ((r > lo) & (r < hi)).astype(np.uint8)
        p0 = cv2.goodFeaturesToTrack(g0, 300, 0.01, 5, mask=mask)
        p1, status, _ = cv2.calcOpticalFlowPyrLK(g0, g1, p0, None, winSize=(15, 15), maxLevel=2)
        uv0 = p0.reshape(-1, 2).astype(float)
        uv1 = p1.reshape(-1, 2).astype(float)
        ok = status.ravel() == 1
        # prediction: floor point of frame k -> world (true pose k) -> robot frame k + 1 -> pixel
        floor = cam.floor_point(uv0).points_robot_m
        world = floor @ rot2(P[k, 2]).T + P[k, :2]
        pred = cam.project((world - P[k + 1, :2]) @ rot2(P[k + 1, 2]))
        errors.append(np.hypot(*(uv1 - pred).T)[ok])
        flows.append(np.hypot(*(pred - uv0).T))
    e = np.concatenate(errors)
    assert e.size > 300
    assert np.median(np.concatenate(flows)) > 0.4  # the floor really moved
    assert np.median(e) < 0.5
