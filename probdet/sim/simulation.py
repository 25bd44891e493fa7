"""A simulation: camera, world, the robot's route, odometry model and sensor; and running it.

:func:`write_simulation` renders every frame, corrupts the true motion into wheel odometry and
writes a sequence directory (FORMATS.md ``probdet-sequence/1``) through
:func:`probdet.io.sequence.write_sequence`, ground truth included. Randomness comes from one
``numpy.random.SeedSequence`` per (scenario name, seed), split into independent streams, so the
same name and seed give byte-identical files.
"""

from __future__ import annotations

import zlib
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from probdet.camera import HyperbolicMirror
from probdet.errors import InputError
from probdet.floor import FreeSpace
from probdet.io.atomic import atomic_write_text
from probdet.io.sequence import write_sequence
from probdet.io.yamlio import dump_yaml
from probdet.odometry import OdometryNoise
from probdet.sim.motion import RobotRoute, simulate_odometry
from probdet.sim.render import RayTable, make_rays, render_frame
from probdet.sim.scene import Scene
from probdet.sim.wheel_odometry import WheelErrors, simulate_wheel_odometry

__all__ = [
    "IlluminationChange",
    "SensorSpec",
    "Simulation",
    "streams",
    "true_poses",
    "groundtruth_rows",
    "render_frames",
    "write_simulation",
    "contact_sheet",
    "preview_sheet",
    "preview_frames",
    "MOVING_SPEED_M_S",
    "SCENARIO_FILE",
]

MOVING_SPEED_M_S = 0.05  # FORMATS.md: moving while the speed over the floor exceeds this
SCENARIO_FILE = "scenario.yaml"  # a randomised scene's factors, beside sequence.yaml


@dataclass(frozen=True, slots=True)
class IlluminationChange:
    """The light changes by ``factor_bgr`` over ``duration_s`` starting at ``t_start_s`` (smoothstep)."""

    t_start_s: float
    duration_s: float
    factor_bgr: tuple[float, float, float]

    def __post_init__(self) -> None:
        if not self.duration_s > 0 or not all(f > 0 for f in self.factor_bgr):
            raise InputError("needs duration_s > 0 and positive factors", where="field 'illumination'")

    def factor(self, t_s: float) -> np.ndarray:
        """Gain factor (3,) at ``t_s`` [s]: 1 before the change, ``factor_bgr`` after it."""
        a = float(np.clip((t_s - self.t_start_s) / self.duration_s, 0.0, 1.0))
        a = a * a * (3.0 - 2.0 * a)
        return 1.0 + a * (np.asarray(self.factor_bgr) - 1.0)


@dataclass(frozen=True, slots=True)
class SensorSpec:
    """Camera sensor effects: exposure gain per channel, pixel noise, optional light change."""

    gain_bgr: tuple[float, float, float] = (1.0, 1.0, 1.0)
    noise_sigma: float = 2.0  # [grey levels]
    change: IlluminationChange | None = None
    flicker: tuple[float, float, float] = (0.0, 0.0, 0.0)  # relative amplitude [1], frequency [Hz], phase [rad]
    exposure_s: float = 0.0  # shutter time; > 0 blurs what moves during it (motion blur) [s]

    def __post_init__(self) -> None:
        if not self.noise_sigma >= 0:
            raise InputError(f"must be >= 0, got {self.noise_sigma}", where="field 'noise_sigma'")
        if not 0.0 <= self.exposure_s <= 0.1:
            raise InputError(f"must be in [0, 0.1] s, got {self.exposure_s}", where="field 'exposure_s'")

    def gain(self, t_s: float) -> np.ndarray:
        """Exposure gain (3,) at ``t_s`` [s]."""
        g = np.asarray(self.gain_bgr, dtype=float)
        if self.flicker[0] != 0.0:
            g = g * (1.0 + self.flicker[0] * np.sin(2.0 * np.pi * self.flicker[1] * t_s + self.flicker[2]))
        return g * self.change.factor(t_s) if self.change is not None else g


@dataclass(frozen=True, slots=True, eq=False)
class Simulation:
    """Everything needed to produce one sequence."""

    name: str
    seed: int
    description: str
    fps: float
    n_frames: int
    camera: HyperbolicMirror
    scene: Scene
    robot: RobotRoute
    odometry: OdometryNoise
    sensor: SensorSpec
    free_space: FreeSpace
    wheels: WheelErrors | None = None  # wheel calibration errors: odometry through simulate_wheel_odometry
    factors: dict[str, Any] | None = None  # a randomised scene's draw, written as scenario.yaml

    def times(self) -> np.ndarray:
        """Frame times (N,) [s]."""
        return np.arange(self.n_frames) / self.fps


EXPOSURE_SAMPLES = 3  # instants averaged over a frame's exposure (motion blur)


def streams(name: str, seed: int) -> dict[str, np.random.Generator]:
    """Independent generators ``layout``, ``camera``, ``odometry``, ``pixels`` for (name, seed).

    Examples
    --------
    >>> a = streams("static_drive", 3)["layout"].random()
    >>> b = streams("static_drive", 3)["layout"].random()
    >>> a == b, a == streams("static_drive", 4)["layout"].random()
    (True, False)
    """
    if isinstance(seed, bool) or not isinstance(seed, int | np.integer) or seed < 0:
        raise InputError(f"seed must be a non-negative integer, got {seed!r}", where="field 'seed'")
    ss = np.random.SeedSequence([int(seed), zlib.crc32(name.encode("utf-8"))])
    keys = ("layout", "camera", "odometry", "pixels")
    return {k: np.random.default_rng(child) for k, child in zip(keys, ss.spawn(len(keys)), strict=True)}


def true_poses(sim: Simulation) -> np.ndarray:
    """True world poses (N, 3) of the robot at the frame times."""
    return sim.robot.poses(sim.times())


def groundtruth_rows(sim: Simulation, poses_world: np.ndarray) -> list[dict[str, Any]]:
    """Ground-truth rows (FORMATS.md ``groundtruth.csv``) in the robot frame of the TRUE poses.

    Moving is decided from the speed over the floor (> :data:`MOVING_SPEED_M_S`), measured by a
    central difference of the footprint centre over one frame.
    """
    t = sim.times()
    dt = 0.5 / sim.fps
    P = np.asarray(poses_world, dtype=float)
    c, s = np.cos(P[:, 2]), np.sin(P[:, 2])
    per_object: list[tuple[str, str, np.ndarray, np.ndarray, float]] = []
    for ob in sim.scene.obstacles:
        xy = np.broadcast_to(np.array([ob.x, ob.y]), (len(t), 2))
        per_object.append((ob.object_id, ob.kind, xy, np.zeros(len(t), dtype=bool), ob.radius))
    for a in sim.scene.actors:
        xy, _ = a.footprint(t)
        ahead, _ = a.footprint(t + dt)
        behind, _ = a.footprint(t - dt)
        speed = np.hypot(*(ahead - behind).T) / (2 * dt)
        per_object.append((a.object_id, a.kind, xy, speed > MOVING_SPEED_M_S, float(a.radius)))
    rows: list[dict[str, Any]] = []
    robot_xy = []  # per object: (N,) x and y in the robot frame, batched over frames
    for _, _, xy, _, _ in per_object:
        d = xy - P[:, :2]
        robot_xy.append((c * d[:, 0] + s * d[:, 1], -s * d[:, 0] + c * d[:, 1]))
    for k in range(len(t)):
        for (oid, kind, _, mv, r), (x, y) in zip(per_object, robot_xy, strict=True):
            rows.append(
                {
                    "frame": k,
                    "object_id": oid,
                    "kind": kind,
                    "moving": bool(mv[k]),
                    "x": float(x[k]),
                    "y": float(y[k]),
                    "radius": r,
                }
            )
    return rows


def render_frames(
    sim: Simulation,
    poses_world: np.ndarray,
    *,
    rng: np.random.Generator,
    rays: RayTable | None = None,
    frames: np.ndarray | None = None,
) -> Iterator[np.ndarray]:
    """Yield the (H, W, 3) uint8 BGR images of ``frames`` (default: all), in order.

    With a sensor exposure (``sim.sensor.exposure_s``), each frame averages the scene at
    :data:`EXPOSURE_SAMPLES` instants spread over the exposure that ends at the frame time.
    """
    rays = rays if rays is not None else make_rays(sim.camera)
    t = sim.times()
    idx = np.arange(sim.n_frames) if frames is None else np.asarray(frames, dtype=int)
    spread = sim.sensor.exposure_s * np.linspace(-1.0, 0.0, EXPOSURE_SAMPLES)
    for k in idx:
        exposure = None
        if sim.sensor.exposure_s > 0:
            times = np.maximum(t[k] + spread, 0.0)
            exposure = (sim.robot.poses(times), times)
        yield render_frame(
            rays,
            sim.scene,
            poses_world[k],
            float(t[k]),
            gain_bgr=sim.sensor.gain(t[k]),
            noise_sigma=sim.sensor.noise_sigma,
            rng=rng,
            exposure=exposure,
        )


def write_simulation(sim: Simulation, output: str | Path) -> Path:
    """Render ``sim`` and write its sequence directory at ``output``; returns the directory."""
    rs = streams(sim.name, sim.seed)
    poses = true_poses(sim)
    if sim.wheels is None:
        odo = simulate_odometry(poses, sim.odometry, rs["odometry"])
    else:
        odo = simulate_wheel_odometry(poses, sim.times(), sim.wheels, sim.odometry, rs["odometry"])
    images = render_frames(sim, poses, rng=rs["pixels"])
    root = write_sequence(
        output,
        name=sim.name,
        fps=sim.fps,
        camera=sim.camera,
        free_space=sim.free_space,
        images=images,
        t=sim.times(),
        pose=odo,
        groundtruth=groundtruth_rows(sim, poses),
    )
    if sim.factors is not None:
        atomic_write_text(root / SCENARIO_FILE, dump_yaml(sim.factors))
    return root


def contact_sheet(images: list[np.ndarray], labels: list[str] | None = None, *, columns: int = 4) -> np.ndarray:
    """Tile equal-sized (H, W, 3) uint8 images into one (rows H, columns W, 3) uint8 sheet.

    Labels, when given, are written in the top-left corner of each tile.
    """
    if not images:
        raise InputError("no images for the contact sheet")
    h, w = images[0].shape[:2]
    n = len(images)
    cols = min(columns, n)
    rows = -(-n // cols)
    sheet = np.zeros((rows * h, cols * w, 3), dtype=np.uint8)
    for i, img in enumerate(images):
        r, c = divmod(i, cols)
        tile = img.copy()
        if labels is not None:
            cv2.putText(tile, labels[i], (3, 11), cv2.FONT_HERSHEY_SIMPLEX, 0.35, (255, 255, 255), 1, cv2.LINE_AA)
        sheet[r * h : (r + 1) * h, c * w : (c + 1) * w] = tile
    return sheet


def preview_frames(sim: Simulation, n_frames: int) -> np.ndarray:
    """Frame numbers for a preview: frame 0, then frames spread over those where a moving object is
    within the floor ring the camera sees (all frames when nothing moves in view)."""
    poses = true_poses(sim)
    lo, hi = sim.camera.floor_ring_m()
    rows = groundtruth_rows(sim, poses)
    seen = sorted({r["frame"] for r in rows if r["moving"] and lo + 0.3 < np.hypot(r["x"], r["y"]) < hi - 0.5})
    if len(seen) < n_frames:
        return np.unique(np.linspace(0, sim.n_frames - 1, n_frames).round().astype(int))
    pick = np.asarray(seen)[np.linspace(0, len(seen) - 1, max(n_frames - 1, 1)).round().astype(int)]
    return np.unique(np.concatenate([[0], pick]))[:n_frames]


def _crop_annulus(img: np.ndarray, camera: HyperbolicMirror, scale: float) -> np.ndarray:
    h = int(np.ceil(camera.r_max_px)) + 2
    cx, cy = int(round(camera.cx)), int(round(camera.cy))
    pad = cv2.copyMakeBorder(img, h, h, h, h, cv2.BORDER_CONSTANT)
    tile = pad[cy : cy + 2 * h, cx : cx + 2 * h]
    return tile if scale == 1.0 else cv2.resize(tile, None, fx=scale, fy=scale, interpolation=cv2.INTER_AREA)


def preview_sheet(sim: Simulation, *, n_frames: int = 8, columns: int = 4, scale: float = 1.0) -> np.ndarray:
    """Contact sheet (uint8 BGR) of ``n_frames`` frames of ``sim`` (see :func:`preview_frames`),
    each cropped to the mirror's annulus, scaled by ``scale`` and labelled with its time."""
    if not 0.1 <= scale <= 4.0:
        raise InputError(f"must be in [0.1, 4], got {scale}", where="field 'scale'")
    idx = preview_frames(sim, n_frames)
    poses = true_poses(sim)
    images = [
        _crop_annulus(im, sim.camera, scale)
        for im in render_frames(sim, poses, rng=streams(sim.name, sim.seed)["pixels"], frames=idx)
    ]
    labels = [f"t={k / sim.fps:.1f}s" for k in idx]
    return contact_sheet(images, labels, columns=columns)
