"""Helpers for the tests on real omnidirectional pictures (``data/real/nubot-msl-omni``).

The NuBot soccer robot's camera looks up into a convex mirror of undocumented profile; the
folder holds two pictures of a green carpet field with white lines, the team's mirror region
(``ROI.xml``) and its radial distance law (``mirror_calib.xml``: floor distance
``a tan(b rho)``). Nothing here is a test: the test modules load this file through the
``nubot`` fixture (tests/real/conftest.py), and docs/real-cameras.md says how the figure
``docs/img/real_boundary.png`` is made from it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import cv2
import numpy as np
from scipy.optimize import least_squares

from probdet.camera import HyperbolicMirror, UnifiedCamera
from probdet.detectors.base import Frame
from probdet.detectors.frontend import FrontEnd
from probdet.floor import FloorColours, FloorParams, FreeSpace, scan_boundary

REAL = Path(__file__).resolve().parents[2].parent / "shared" / "data" / "real"
NUBOT = REAL / "nubot-msl-omni"

# The outer edge of the green carpet in pic_save1.bmp, traced by eye in a polar view (every 5 deg
# around (249, 235)); image points (u, v) [px], a closed polygon. Reference data for the tests.
CARPET_EDGE_PIC1 = np.array(
    [
        (61, 235),
        (70, 219),
        (72, 204),
        (70, 187),
        (73, 171),
        (77, 155),
        (84, 140),
        (95, 127),
        (115, 123),
        (136, 122),
        (151, 119),
        (162, 110),
        (169, 96),
        (182, 92),
        (195, 87),
        (209, 85),
        (223, 85),
        (236, 86),
        (249, 83),
        (263, 81),
        (276, 84),
        (289, 87),
        (302, 89),
        (315, 93),
        (328, 98),
        (341, 104),
        (353, 111),
        (368, 116),
        (381, 124),
        (392, 135),
        (401, 147),
        (409, 161),
        (416, 174),
        (421, 189),
        (426, 204),
        (428, 219),
        (427, 235),
        (426, 251),
        (426, 266),
        (423, 282),
        (420, 297),
        (415, 312),
        (409, 328),
        (403, 343),
        (396, 358),
        (381, 367),
        (366, 374),
        (349, 378),
        (334, 382),
        (320, 386),
        (306, 391),
        (291, 392),
        (277, 396),
        (263, 397),
        (249, 400),
        (235, 400),
        (220, 400),
        (205, 399),
        (190, 397),
        (175, 394),
        (160, 389),
        (145, 384),
        (129, 378),
        (113, 371),
        (98, 362),
        (85, 350),
        (77, 334),
        (70, 318),
        (68, 301),
        (65, 284),
        (64, 268),
        (62, 251),
    ],
    dtype=float,
)

# The board lying beside the robot in pic_save1.bmp (a white rectangle and its stick), traced by
# eye: bounding boxes (u0, v0, u1, v1) [px].
BOARD_PIC1 = ((189.0, 214.0, 216.0, 265.0), (215.0, 176.0, 220.0, 302.0))


@dataclass(frozen=True, slots=True)
class Roi:
    """The team's mirror region (ROI.xml): centre [px] and the usable annulus [px]."""

    cx: float
    cy: float
    r_inner: float
    r_outer: float


def read_storage(path: Path) -> dict[str, float]:
    """Scalar nodes of an OpenCV FileStorage file."""
    fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
    try:
        return {k: float(fs.getNode(k).real()) for k in fs.root().keys()}
    finally:
        fs.release()


def roi() -> Roi:
    """ROI.xml: centre (column, row), outer radius minus the 3 px the team's code takes off, inner radius."""
    d = read_storage(NUBOT / "ROI.xml")
    return Roi(
        cx=d["center_point_column"], cy=d["center_point_row"], r_inner=d["small_radius"], r_outer=d["big_radius"] - 3.0
    )


def radial_law() -> tuple[float, float]:
    """(a [m], b [1/px]) of the team's law: floor distance ``a tan(b rho)`` [m] (mirror_calib.xml)."""
    d = read_storage(NUBOT / "mirror_calib.xml")
    return d["para_a"], d["para_b"]


def disc_centre(image: np.ndarray) -> tuple[float, float, float]:
    """Centre (u, v) and radius [px] of the bright mirror disc: a circle fitted to its outline."""
    gray = cv2.GaussianBlur(cv2.cvtColor(image, cv2.COLOR_BGR2GRAY), (0, 0), 2)
    mask = (gray > 60).astype(np.uint8)
    n, lab, stats, _ = cv2.connectedComponentsWithStats(mask)
    disc = (lab == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))).astype(np.uint8)
    disc = cv2.morphologyEx(disc, cv2.MORPH_CLOSE, np.ones((15, 15), np.uint8))
    contours, _ = cv2.findContours(disc, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    c = max(contours, key=len).reshape(-1, 2).astype(float)
    h, w = gray.shape
    c = c[(c[:, 0] > 1) & (c[:, 0] < w - 2) & (c[:, 1] > 1) & (c[:, 1] < h - 2)]  # not the image border
    A = np.column_stack([2.0 * c, np.ones(len(c))])
    s = np.linalg.lstsq(A, np.einsum("ni,ni->n", c, c), rcond=None)[0]
    return float(s[0]), float(s[1]), float(np.sqrt(s[2] + s[0] ** 2 + s[1] ** 2))


def plausible_camera(
    cx: float, cy: float, *, xi: float = 0.95, c: float = 0.0365, width: int = 482, height: int = 464
) -> tuple[HyperbolicMirror, float]:
    """A hyperbolic camera for the NuBot pictures, and its largest deviation from the team's law [px].

    Centre (cx, cy) and annulus from ROI.xml; with xi held at a typical hyperbolic mirror's 0.95,
    gamma and the focus height h are fitted to the team's radial law over the annulus. The mirror
    is no hyperbola, so h (about 1.7 m) is a fit parameter, not the robot's camera height.
    """
    r = roi()
    a, b = radial_law()
    rho = np.linspace(r.r_inner, r.r_outer, 200)
    R = a * np.tan(b * rho)

    def residual(p: np.ndarray) -> np.ndarray:
        gamma, h = p
        q = R / h
        return gamma * q / (1.0 + xi * np.sqrt(q * q + 1.0)) - rho

    fit = least_squares(residual, x0=[250.0, 1.0], bounds=([1.0, 0.05], [5000.0, 20.0]))
    gamma, h = (float(v) for v in fit.x)
    cam = HyperbolicMirror.from_unified(
        UnifiedCamera(xi=xi, gamma=gamma, cx=cx, cy=cy),
        c=c,
        Z=c - h,
        r_min_px=r.r_inner,
        r_max_px=r.r_outer,
        width=width,
        height=height,
    )
    return cam, float(np.max(np.abs(fit.fun)))


@dataclass(frozen=True, slots=True)
class ScanSetup:
    """Floor learning and ray scan on the NuBot pictures (docs/real-cameras.md says why)."""

    median_px: int = 5  # median filter against the captures' colour noise (sd 15-25 grey levels)
    T_D: float = 4000.0  # eq. 7 merge cost (paper: 18000; it scales with the number of colour data,
    # and 4000 keeps green, white and their blends apart here, stable to +-0.05 m of the patch)
    T_N: int = 10  # paper
    p: int = 5  # run of non-floor samples (paper: 3; these pictures are noisier)
    sigma: float = 3.5  # eq. 9 threshold of every ray (between the paper's sigma_min 3 and start 8)
    # free floor known in both pictures: 0.6 m x 0.9 m along the half-way line on the robot's right
    # (image top), green carpet with the white line through it, clear of the board and the person
    free_space: FreeSpace = field(default_factory=lambda: FreeSpace(x=(-0.3, 0.3), y=(-1.6, -0.7)))

    def detector_config(self) -> dict:
        """The same choices as overrides of the paper and probabilistic detectors."""
        return {"sigma_start": self.sigma, "floor": {"p": self.p, "T_D": self.T_D, "T_N": self.T_N}}


def prepare(image: np.ndarray, setup: ScanSetup) -> np.ndarray:
    """The picture as the scan sees it (median-filtered)."""
    return cv2.medianBlur(image, setup.median_px) if setup.median_px > 1 else image


def boundary_radii(
    image: np.ndarray, camera: HyperbolicMirror, setup: ScanSetup
) -> tuple[np.ndarray, np.ndarray, FloorColours]:
    """Floor learning (eqs. 6-8) and the 360-ray scan (eq. 9, p-run) of one picture.

    Returns the boundary radius of every ray (360,) [px] (r_max where a ray meets no obstacle),
    whether one was found (360,), and the learned colours.
    """
    img = prepare(image, setup)
    front = FrontEnd(camera, FloorParams(T_D=setup.T_D, T_N=setup.T_N, p=setup.p), setup.free_space, history=2)
    colours = front.learn(img)
    bd = scan_boundary(front.distance(img), setup.sigma, front.grid, p=setup.p)
    return np.where(bd.found, bd.radius_px, camera.r_max_px), bd.found, colours


def ray_polygon_radius(centre: tuple[float, float], polygon: np.ndarray, n_rays: int = 360) -> np.ndarray:
    """Distance (n_rays,) [px] from ``centre`` along each ray (ray k at k * 360/n deg) to a closed polygon."""
    a = np.arange(n_rays) * (2.0 * np.pi / n_rays)
    d = np.column_stack([np.cos(a), np.sin(a)])
    p0 = np.asarray(polygon, dtype=float)
    e = np.roll(p0, -1, axis=0) - p0
    w = p0 - np.asarray(centre, dtype=float)
    den = d[:, None, 0] * e[None, :, 1] - d[:, None, 1] * e[None, :, 0]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (w[None, :, 0] * e[None, :, 1] - w[None, :, 1] * e[None, :, 0]) / den
        s = (w[None, :, 0] * d[:, None, 1] - w[None, :, 1] * d[:, None, 0]) / den
    t = np.where((s >= 0.0) & (s <= 1.0) & (t > 0.0), t, np.inf)
    return t.min(axis=1)


def coloured_blob(image: np.ndarray, inside: np.ndarray) -> np.ndarray:
    """Pixels (K, 2) (u, v) of the largest saturated orange-red region within the mask ``inside`` (H, W)."""
    hsv = cv2.cvtColor(cv2.medianBlur(image, 5), cv2.COLOR_BGR2HSV).astype(int)
    m = ((hsv[..., 0] <= 15) | (hsv[..., 0] >= 170)) & (hsv[..., 1] > 110) & (hsv[..., 2] > 120) & inside
    n, lab, stats, _ = cv2.connectedComponentsWithStats(m.astype(np.uint8))
    k = 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))
    v, u = np.nonzero(lab == k)
    return np.column_stack([u, v]).astype(float)


def extent_on_rays(
    pixels_uv: np.ndarray, centre: tuple[float, float], *, r_min: float = 0.0, n_rays: int = 360
) -> tuple[np.ndarray, np.ndarray]:
    """Nearest and farthest radius [px] of a set of pixels on each ray (within half a ray spacing),
    counting only pixels at ``r >= r_min``; (inf, -inf) on rays that miss them. Shapes (n_rays,)."""
    du, dv = pixels_uv[:, 0] - centre[0], pixels_uv[:, 1] - centre[1]
    r = np.hypot(du, dv)
    keep = r >= r_min
    k = np.round(np.degrees(np.arctan2(dv[keep], du[keep])) * n_rays / 360.0).astype(int) % n_rays
    near = np.full(n_rays, np.inf)
    far = np.full(n_rays, -np.inf)
    np.minimum.at(near, k, r[keep])
    np.maximum.at(far, k, r[keep])
    return near, far


def board_pixels_pic1() -> np.ndarray:
    """Pixels (K, 2) filling the traced boxes of the board beside the robot in pic_save1."""
    pts = []
    for u0, v0, u1, v1 in BOARD_PIC1:
        uu, vv = np.meshgrid(np.arange(u0, u1 + 0.01, 0.5), np.arange(v0, v1 + 0.01, 0.5))
        pts.append(np.column_stack([uu.ravel(), vv.ravel()]))
    return np.vstack(pts)


def rotation_sequence(
    image: np.ndarray,
    centre: tuple[float, float],
    *,
    rate_deg_s: float,
    fps: float,
    n_frames: int,
    setup: ScanSetup,
    blob: tuple[np.ndarray, tuple[float, float], tuple[float, float]] | None = None,
) -> tuple[list[Frame], np.ndarray]:
    """Frames of a robot turning in place (counter-clockwise, ``rate_deg_s``) built from one picture.

    Frame k is ``image`` rotated about the mirror centre by ``a_k = rate k / fps`` with
    ``cv2.getRotationMatrix2D(centre, a_k)``, which turns the picture counter-clockwise on screen:
    image angles ``atan2(v - cy, u - cx)``, the floor bearings, fall by ``a_k``, as static points
    do when the robot turns counter-clockwise by ``a_k`` (odometry theta = ``a_k``). With
    ``blob = (texture, start_uv, velocity_uv_per_frame)`` a round patch of that texture is pasted
    after the rotation, moving on its own. Returns the frames (median-filtered like the scan's
    pictures) and the blob's centre in each frame (n, 2) [px] (NaN without a blob).
    """
    h, w = image.shape[:2]
    frames, centres = [], np.full((n_frames, 2), np.nan)
    for k in range(n_frames):  # loop over frames
        a_deg = rate_deg_s * k / fps
        M = cv2.getRotationMatrix2D((float(centre[0]), float(centre[1])), a_deg, 1.0)
        img = cv2.warpAffine(image, M, (w, h), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_CONSTANT)
        if blob is not None:
            tex, start, vel = blob
            s = tex.shape[0]
            half = (s - 1) / 2.0
            yy, xx = np.mgrid[0:s, 0:s]
            alpha = (xx - half) ** 2 + (yy - half) ** 2 <= half * half
            cu, cv_ = start[0] + vel[0] * k, start[1] + vel[1] * k
            u0, v0 = int(round(cu - half)), int(round(cv_ - half))
            img[v0 : v0 + s, u0 : u0 + s][alpha] = tex[alpha]
            centres[k] = (u0 + half, v0 + half)
        frames.append(
            Frame(index=k, t=k / fps, image=prepare(img, setup), pose=np.array([0.0, 0.0, np.radians(a_deg)]))
        )
    return frames, centres


def write_boundary_figure(path: str | Path, *, scale: float = 0.75) -> None:
    """docs/img/real_boundary.png: both pictures with their 360 boundary rays drawn.

    pic_save0 (ROI.xml's centre): rays cyan, those at the crouching person's bearings red.
    pic_save1 (the mirror disc's centre): rays green where they end within 12 px of the traced
    carpet edge (yellow), orange at the ball or the board, magenta beyond the edge, blue short of it.
    """
    from probdet.io.images import write_image

    setup = ScanSetup()
    r = roi()
    tiles = []
    img0 = cv2.imread(str(NUBOT / "pic_save0.bmp"))
    cam0, _ = plausible_camera(r.cx, r.cy)
    rad0, _, _ = boundary_radii(img0, cam0, setup)
    v, u = np.mgrid[0 : img0.shape[0], 0 : img0.shape[1]]
    near, _ = extent_on_rays(coloured_blob(img0, np.hypot(u - r.cx, v - r.cy) < 170.0), (r.cx, r.cy))
    colours0 = np.tile(np.array([255, 255, 0]), (360, 1))
    colours0[np.isfinite(near)] = (0, 0, 255)
    tiles.append(_draw(img0, (r.cx, r.cy), rad0, colours0, None, scale=scale))
    img1 = cv2.imread(str(NUBOT / "pic_save1.bmp"))
    c1 = disc_centre(img1)[:2]
    cam1, _ = plausible_camera(*c1)
    rad1, _, _ = boundary_radii(img1, cam1, setup)
    ref = ray_polygon_radius(c1, CARPET_EDGE_PIC1)
    cls = classify_pic1(img1, c1, rad1, ref, r_min=cam1.r_min_px)
    palette = {"edge": (0, 200, 0), "object": (0, 140, 255), "beyond": (255, 0, 255), "short": (255, 80, 0)}
    colours1 = np.array([palette[c] for c in cls])
    tiles.append(_draw(img1, c1, rad1, colours1, CARPET_EDGE_PIC1, scale=scale))
    write_image(path, np.hstack(tiles))


def classify_pic1(
    image: np.ndarray,
    centre: tuple[float, float],
    radius: np.ndarray,
    edge: np.ndarray,
    *,
    r_min: float,
    tol_px: float = 12.0,
) -> list[str]:
    """Each ray of pic_save1: "edge" (its boundary within ``tol_px`` of the carpet edge), "object"
    (on the ball or the board, within 3 px of their extent on the ray), "beyond" or "short" (of the edge)."""
    field = np.zeros(image.shape[:2], np.uint8)
    cv2.fillPoly(field, [CARPET_EDGE_PIC1.astype(np.int32)], 1)
    spans = [
        extent_on_rays(coloured_blob(image, field.astype(bool)), centre, r_min=r_min),
        extent_on_rays(board_pixels_pic1(), centre, r_min=r_min),
    ]
    on_object = np.zeros(radius.size, dtype=bool)
    for near, far in spans:
        on_object |= (radius >= near - 3.0) & (radius <= far + 3.0)
    d = radius - edge
    return [
        "edge" if abs(d[k]) <= tol_px else "object" if on_object[k] else ("beyond" if d[k] > 0 else "short")
        for k in range(radius.size)
    ]


def _draw(
    image: np.ndarray,
    centre: tuple[float, float],
    radius: np.ndarray,
    colours: np.ndarray,
    polygon: np.ndarray | None,
    *,
    scale: float,
    every: int = 2,
) -> np.ndarray:
    """Every ``every``-th ray on the picture, median-filtered, scaled and posterised (a small PNG)."""
    base = cv2.resize(cv2.medianBlur(image, 5), None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)
    out = (base // 32 * 32 + 16).astype(np.uint8)
    c = (int(round(centre[0] * scale)), int(round(centre[1] * scale)))
    a = np.arange(radius.size) * (2.0 * np.pi / radius.size)
    ends = scale * np.column_stack([centre[0] + radius * np.cos(a), centre[1] + radius * np.sin(a)])
    for k in range(0, radius.size, every):  # drawing only
        cv2.line(out, c, (int(round(ends[k, 0])), int(round(ends[k, 1]))), tuple(int(x) for x in colours[k]), 1)
    if polygon is not None:
        cv2.polylines(out, [np.round(polygon * scale).astype(np.int32)], True, (0, 255, 255), 1)
    return out


def report() -> None:
    """Print the figures docs/real-cameras.md quotes (floor scan, turning in place, moving patch)."""
    import collections

    from probdet.detectors.base import make_detector

    setup = ScanSetup()
    r = roi()
    img0 = cv2.imread(str(NUBOT / "pic_save0.bmp"))
    img1 = cv2.imread(str(NUBOT / "pic_save1.bmp"))
    c1 = disc_centre(img1)
    print(
        f"pic_save1 mirror disc: centre ({c1[0]:.1f}, {c1[1]:.1f}), radius {c1[2]:.1f} px; "
        f"ROI.xml centre ({r.cx:g}, {r.cy:g}), {np.hypot(c1[0] - r.cx, c1[1] - r.cy):.1f} px away"
    )
    cam0, dev = plausible_camera(r.cx, r.cy)
    print(
        f"camera: xi 0.95, gamma {cam0.unified().gamma:.1f} px, h {cam0.h:.3f} m; largest deviation from "
        f"the team's law {dev:.2f} px"
    )
    for name, centre in (("ROI.xml centre", (r.cx, r.cy)), ("disc centre", c1[:2])):
        cam, _ = plausible_camera(*centre)
        rad, _, col = boundary_radii(img1, cam, setup)
        edge = ray_polygon_radius(centre, CARPET_EDGE_PIC1)
        cls = collections.Counter(classify_pic1(img1, centre, rad, edge, r_min=cam.r_min_px))
        print(
            f"pic_save1 with the {name}: {len(col.size)} floor colours; rays "
            + ", ".join(f"{k} {v} ({100 * v / 360:.1f}%)" for k, v in sorted(cls.items()))
        )
    tex = img0[420:452, 300:332].copy()
    scenes = {"pic_save0": (img0, (r.cx, r.cy)), "pic_save1": (img1, c1[:2])}
    for rate in (20.0, 30.0, 45.0):
        for name, (img, centre) in scenes.items():
            cam, _ = plausible_camera(*centre)
            frames, _ = rotation_sequence(img, centre, rate_deg_s=rate, fps=10.0, n_frames=20, setup=setup)
            line = []
            for method in ("paper", "probabilistic"):
                det = make_detector(method, cam, setup.detector_config(), free_space=setup.free_space)
                s = m = 0
                for f in frames:  # loop over frames
                    det.step(f)
                    s += int(np.sum(det.last.label == 0))
                    m += int(np.sum(det.last.label == 1))
                line.append(f"{method} {s}/{s + m} static ({100 * s / max(s + m, 1):.2f}%)")
            print(f"turning {rate:g} deg/s, {name}: " + "; ".join(line))
    paths = [
        ((380.0, 150.0), (-4.0, 0.0)),
        ((360.0, 330.0), (-3.0, -3.0)),
        ((120.0, 330.0), (5.0, 0.0)),
        ((330.0, 120.0), (0.0, 4.0)),
        ((150.0, 150.0), (3.0, 3.0)),
        ((250.0, 120.0), (4.0, 1.0)),
        ((120.0, 240.0), (0.0, -4.0)),
        ((380.0, 300.0), (0.0, -5.0)),
    ]
    img, centre = scenes["pic_save1"]
    cam, _ = plausible_camera(*centre)
    for start, vel in paths:
        frames, uv = rotation_sequence(
            img, centre, rate_deg_s=20.0, fps=10.0, n_frames=24, setup=setup, blob=(tex, start, vel)
        )
        line = []
        for method in ("paper", "probabilistic"):
            det = make_detector(method, cam, setup.detector_config(), free_space=setup.free_space)
            n = hit = 0
            for f in frames:  # loop over frames
                dets = det.step(f)
                rr = np.hypot(*(uv[f.index] - np.asarray(centre)))
                if f.index < 4 or not (cam.r_min_px + 8.0 <= rr - 16.0 and rr + 16.0 <= cam.r_max_px - 8.0):
                    continue
                b = np.arctan2(uv[f.index, 1] - centre[1], uv[f.index, 0] - centre[0])
                n += 1
                hit += any(abs(np.angle(np.exp(1j * (d.bearing_rad - b)))) < np.radians(10.0) for d in dets)
            line.append(f"{method} {hit}/{n}")
        print(f"patch from {start} moving {vel} px/frame: " + "; ".join(line))
