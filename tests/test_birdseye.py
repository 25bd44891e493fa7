"""Tests of probdet.birdseye (paper Fig. 3b) and probdet.io.images."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
from numpy.testing import assert_allclose

from probdet.birdseye import birdseye_map, render_birdseye
from probdet.camera import HyperbolicMirror
from probdet.cli import main
from probdet.errors import InputError
from probdet.io.camera_file import load_camera, save_camera
from probdet.io.images import read_image, write_image

REPO = Path(__file__).resolve().parents[1]
DEFAULT = REPO / "models" / "cameras" / "default.yaml"
SPACING_M = 0.5
STRIPE_M = 0.08
SCALE_M = 0.02
RANGE_M = 2.6


def _floor_grid_image(cam: HyperbolicMirror, supersample: int = 4) -> np.ndarray:
    """(H, W) float image of a floor with stripes at X, Y = k * SPACING_M, as ``cam`` sees it.

    Every camera pixel is split into supersample^2 sub-pixels, each inverse-mapped to the floor
    with floor_point; a sub-pixel is 1 on a stripe, 0 on the floor, NaN outside the annulus.
    """
    s = supersample
    offs = (np.arange(s) + 0.5) / s - 0.5
    u = (np.arange(cam.width)[:, None] + offs).ravel()
    v = (np.arange(cam.height)[:, None] + offs).ravel()
    U, V = np.meshgrid(u, v)
    fp = cam.floor_point(np.stack([U.ravel(), V.ravel()], axis=1))
    with np.errstate(invalid="ignore"):
        d = np.abs(fp.points_robot_m - SPACING_M * np.round(fp.points_robot_m / SPACING_M))
        on = (d < STRIPE_M / 2).any(axis=1)
    img = np.where(fp.valid, on.astype(float), np.nan)
    return img.reshape(cam.height, s, cam.width, s).mean(axis=(1, 3))


def _stripe_offsets_m(bird: np.ndarray, floor_xy: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """Centroid minus true position [m] of the stripes X = k SPACING_M, one per usable output row.

    A row is used for a stripe when a +-0.2 m window around the stripe is inside the annulus,
    at least 0.5 m from the mirror axis, and clear of the crossing stripes (Y within 0.15 m of a
    multiple of SPACING_M).
    """
    H, W = bird.shape
    X = floor_xy[0, :, 0]
    Y = floor_xy[:, 0, 1]
    half = int(round(0.2 / SCALE_M))
    out = []
    for k in range(-4, 5):
        x_k = k * SPACING_M
        j = int(np.argmin(np.abs(X - x_k)))
        cols = slice(j - half, j + half + 1)
        for i in range(H):
            y = Y[i]
            if abs(y - SPACING_M * round(y / SPACING_M)) < 0.15 or np.hypot(x_k, y) < 0.5:
                continue
            if not valid[i, cols].all():
                continue
            w = bird[i, cols] - bird[i, cols].min()
            if w.sum() <= 0:
                out.append(np.inf)
                continue
            out.append(float((w * X[cols]).sum() / w.sum()) - x_k)
    return np.array(out)


@pytest.mark.parametrize("mount", [(0.0, 0.0), (0.07, -0.04)])
def test_floor_grid_comes_out_straight(mount: tuple[float, float]) -> None:
    cam = load_camera(DEFAULT).with_params(mount_x=mount[0], mount_y=mount[1])
    camera_img = _floor_grid_image(cam)
    picture = np.nan_to_num(camera_img, nan=0.0).astype(np.float32)
    bmap = birdseye_map(cam, scale_m=SCALE_M, range_m=RANGE_M)
    floor_xy = bmap.floor_points() + cam.mount
    bird = render_birdseye(picture, bmap)
    for transpose in (False, True):  # stripes of constant X (columns), then constant Y (rows)
        b, v = (bird.T, bmap.valid.T) if transpose else (bird, bmap.valid)
        xy = floor_xy.transpose(1, 0, 2)[:, :, ::-1] if transpose else floor_xy
        off = _stripe_offsets_m(b, xy, v)
        assert len(off) > 500
        # every stripe, on every row, sits on its true line: straight and in place (the camera
        # image has 15-60 mm pixels here; a 2 cm error in the mirror height moves stripes 40 mm)
        assert np.abs(off).max() < 0.5 * SCALE_M
        assert np.sqrt(np.mean(off**2)) < 0.1 * SCALE_M

    # the same test tells a wrong camera: the mirror 5 cm lower bends and shifts the stripes
    wrong = cam.with_params(Z=cam.Z + 0.05)
    bird_wrong = render_birdseye(picture, birdseye_map(wrong, scale_m=SCALE_M, range_m=RANGE_M))
    off_wrong = _stripe_offsets_m(bird_wrong, floor_xy, bmap.valid)
    assert np.abs(off_wrong).max() > 2 * SCALE_M


def test_map_geometry_and_validity() -> None:
    cam = load_camera(DEFAULT).with_params(mount_x=0.1)
    bmap = birdseye_map(cam, scale_m=0.05, range_m=3.0)
    assert bmap.shape == (120, 120) and bmap.map_u.dtype == np.float32
    xy = bmap.floor_points() + cam.mount
    uv = np.stack([bmap.map_u, bmap.map_v], axis=-1).reshape(-1, 2)
    ok = bmap.valid.ravel()
    assert_allclose(uv[ok], cam.project(xy.reshape(-1, 2)[ok]), atol=1e-4)  # float32 maps
    R = np.hypot(*(xy.reshape(-1, 2) - cam.mount).T)
    lo, hi = cam.floor_ring_m()
    inside = (R > lo + 0.01) & (R < hi - 0.01)
    assert np.array_equal(ok[inside | (R < lo - 0.01)], inside[inside | (R < lo - 0.01)])
    # orientation: forward (+X) is to the right, left (+Y) is down, like the camera picture
    assert xy[0, -1, 0] > xy[0, 0, 0] and xy[-1, 0, 1] > xy[0, 0, 1]
    with pytest.raises(InputError, match="scale"):
        birdseye_map(cam, scale_m=0.0)
    with pytest.raises(InputError, match="px wide"):
        birdseye_map(cam, scale_m=1e-4)


def test_render_keeps_dtype_and_channels() -> None:
    cam = load_camera(DEFAULT)
    bmap = birdseye_map(cam, scale_m=0.1)
    img = np.full((cam.height, cam.width, 3), 200, np.uint8)
    out = render_birdseye(img, bmap, fill=7)
    assert out.dtype == np.uint8 and out.shape == (*bmap.shape, 3)
    assert (out[bmap.valid] == 200).all() and (out[~bmap.valid] == 7).all()


def test_read_write_image(tmp_path: Path) -> None:
    img = np.random.default_rng(4).integers(0, 256, (30, 40, 3), dtype=np.uint8)
    write_image(tmp_path / "a.png", img)
    assert np.array_equal(read_image(tmp_path / "a.png"), img)
    assert read_image(tmp_path / "a.png", mode="gray").shape == (30, 40)
    assert not list(tmp_path.glob(".*part"))  # no temporary left behind
    (tmp_path / "bad.png").write_bytes(b"\x89PNG\r\n\x1a\n not really")
    (tmp_path / "empty.png").write_bytes(b"")
    for name, problem in (
        ("bad.png", "not a readable image"),
        ("empty.png", "not a readable image"),
        ("missing.png", "not found"),
    ):
        with pytest.raises(InputError, match=problem) as info:
            read_image(tmp_path / name)
        assert name in str(info.value)
    with pytest.raises(InputError, match="extension"):
        write_image(tmp_path / "a.xyz", img)
    with pytest.raises(InputError, match="uint8"):
        write_image(tmp_path / "a.png", img.astype(float))


def test_birdseye_command(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    cam = load_camera(DEFAULT)
    picture = (255 * np.nan_to_num(_floor_grid_image(cam, supersample=2))).astype(np.uint8)
    write_image(tmp_path / "omni.png", picture)
    out = tmp_path / "bird.png"
    assert (
        main(
            ["birdseye", str(tmp_path / "omni.png"), "--camera", str(DEFAULT), "--scale", "0.05", "--output", str(out)]
        )
        == 0
    )
    bird = read_image(out)
    side = 2 * int(np.ceil(cam.floor_ring_m()[1] / 0.05))
    assert bird.shape == (side, side, 3)
    assert "wrote" in capsys.readouterr().out
    # an image of another size than the camera's, and a corrupt image: status 2, one line
    write_image(tmp_path / "small.png", picture[:100])
    (tmp_path / "junk.png").write_bytes(b"junk")
    for name in ("small.png", "junk.png"):
        assert (
            main(["birdseye", str(tmp_path / name), "--camera", str(DEFAULT), "--output", str(tmp_path / "x.png")]) == 2
        )
        err = capsys.readouterr().err.strip()
        assert name in err and len(err.splitlines()) == 1
    # a camera file with a mount is honoured
    save_camera(cam.with_params(mount_x=0.2), tmp_path / "moved.yaml")
    assert (
        main(["birdseye", str(tmp_path / "omni.png"), "--camera", str(tmp_path / "moved.yaml"), "--output", str(out)])
        == 0
    )


def test_a_wide_mirror_needs_the_range_to_show() -> None:
    cam = load_camera(Path(__file__).resolve().parents[1] / "models" / "cameras" / "default.yaml")
    wide = cam.with_params(width=640, height=480, cx=320.0, cy=240.0, r_max_px=round(cam.horizon_px + 8.0, 1))
    with pytest.raises(InputError, match="give the range"):
        birdseye_map(wide, scale_m=0.05)
    assert birdseye_map(wide, scale_m=0.05, range_m=3.0).valid.any()


def test_birdseye_refuses_float_pixels_and_an_annulus_outside_the_image(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    cam = load_camera(DEFAULT)
    cv2.imwrite(str(tmp_path / "float.tif"), np.full((cam.height, cam.width, 3), 0.5, np.float32))
    argv = ["birdseye", str(tmp_path / "float.tif"), "--camera", str(DEFAULT), "--output", str(tmp_path / "b.png")]
    assert main(argv) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "float.tif: float32 pixels: the image must be 8- or 16-bit unsigned" in err, (
        err
    )
    # a camera file without an image size, and an image the annulus does not fit in
    save_camera(cam.with_params(width=None, height=None), tmp_path / "nosize.yaml")
    write_image(tmp_path / "tiny.png", np.zeros((10, 10, 3), np.uint8))
    argv = ["birdseye", str(tmp_path / "tiny.png"), "--camera", str(tmp_path / "nosize.yaml")]
    assert main([*argv, "--output", str(tmp_path / "b.png")]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "the usable annulus leaves the 10x10 image" in err, err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["float.tif", "nosize.yaml", "tiny.png"]
