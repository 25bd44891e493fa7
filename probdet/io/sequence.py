"""Sequence directories (FORMATS.md ``probdet-sequence/1``): frames, odometry, ground truth."""

from __future__ import annotations

import struct
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cv2
import numpy as np

from probdet.camera import HyperbolicMirror
from probdet.errors import InputError, check_format
from probdet.floor import FreeSpace
from probdet.io.atomic import atomic_write_text, building_dir
from probdet.io.camera_file import camera_from_spec, check_annulus_in_image
from probdet.io.groundtruth import GT_KINDS, GroundTruth, read_groundtruth
from probdet.io.output_dirs import MARKER
from probdet.io.plausibility import check_odometry
from probdet.io.tables import Column, format_float, read_csv_table, write_csv_rows
from probdet.io.yamlio import dump_yaml, load_yaml

__all__ = [
    "FORMAT",
    "Odometry",
    "GroundTruth",
    "Sequence",
    "read_sequence",
    "write_sequence",
    "write_sequence_frames",
    "read_groundtruth",
    "GT_KINDS",
    "SEQUENCE_WRITES",
]

FORMAT = "probdet-sequence/1"
# every file and folder probdet leaves in a sequence directory (a randomised scene's scenario.yaml, an output
# marker): a previous directory holding anything else is never replaced (a user's file would go with it)
SEQUENCE_WRITES = (
    "sequence.yaml", "odometry.csv", "groundtruth.csv", "scenario.yaml", MARKER, "frames", "frames/[0-9]*.png",
    ".*.part", "frames/.*.part",  # what a crash of an atomic write leaves behind
)  # fmt: skip
_PNG_SIG = b"\x89PNG\r\n\x1a\n"
_COLOUR_TYPES = (2, 3)  # PNG IHDR colour types of colour frames: RGB, palette
_OTHER_TYPES = {0: "greyscale", 4: "greyscale-with-alpha", 6: "RGBA (an alpha channel would be dropped)"}


@dataclass(frozen=True, slots=True)
class Odometry:
    """Wheel odometry, one row per frame.

    Attributes
    ----------
    frame : ndarray of int, shape (N,)
    t : ndarray, shape (N,) [s], strictly increasing
    pose : ndarray, shape (N, 3)
        (x [m], y [m], theta [rad]) of the robot in its odometry frame.
    """

    frame: np.ndarray
    t: np.ndarray
    pose: np.ndarray


@dataclass(frozen=True, slots=True)
class Sequence:
    """A sequence directory, validated; frames are decoded on demand by :meth:`image`."""

    root: Path
    name: str
    fps: float
    camera: HyperbolicMirror
    free_space: FreeSpace
    frame_paths: tuple[Path, ...]
    odometry: Odometry
    groundtruth: GroundTruth | None
    width: int
    height: int

    def __len__(self) -> int:
        return len(self.frame_paths)

    @property
    def path(self) -> Path:
        """The sequence directory (the name frame sources give their input by)."""
        return self.root

    def image(self, i: int) -> np.ndarray:
        """Frame ``i`` as (H, W, 3) uint8 BGR (OpenCV order); corrupt files raise InputError."""
        path = self.frame_paths[i]
        try:
            buf = np.fromfile(path, dtype=np.uint8)
        except OSError as exc:
            raise InputError(f"cannot read: {exc.strerror or exc}", source=path) from None
        img = cv2.imdecode(buf, cv2.IMREAD_COLOR) if buf.size else None
        if img is None:
            raise InputError("cannot decode the image (corrupt or truncated PNG)", source=path)
        if img.shape[1] != self.width or img.shape[0] != self.height:
            raise InputError(
                f"frame is {img.shape[1]}x{img.shape[0]}, the sequence is {self.width}x{self.height}", source=path
            )
        return img

    def frames(self) -> Iterator[tuple[int, float, np.ndarray, np.ndarray]]:
        """Yield ``(frame, t [s], image (H, W, 3) uint8 BGR, pose (3,) odom frame)`` in order."""
        for i in range(len(self)):
            yield int(self.odometry.frame[i]), float(self.odometry.t[i]), self.image(i), self.odometry.pose[i]


def _png_size(path: Path) -> tuple[int, int]:
    try:
        with open(path, "rb") as fh:
            head = fh.read(26)
    except OSError as exc:
        raise InputError(f"cannot read: {exc.strerror or exc}", source=path) from None
    if len(head) < 26 or head[:8] != _PNG_SIG or head[12:16] != b"IHDR":
        raise InputError("not a PNG image (bad or truncated header)", source=path)
    w, h = struct.unpack(">II", head[16:24])
    if w == 0 or h == 0:
        raise InputError(f"PNG header gives an empty image ({w}x{h})", source=path)
    if head[24] > 8:
        raise InputError(f"{head[24]}-bit PNG: frames must be 8-bit colour (pixels are never rescaled)", source=path)
    if head[25] not in _COLOUR_TYPES:
        kind = _OTHER_TYPES.get(head[25], f"colour type {head[25]}")
        raise InputError(f"{kind} PNG: frames must be 8-bit colour (RGB or palette), never converted", source=path)
    return int(w), int(h)


def _free_space(spec: Any, source: Path) -> FreeSpace:
    def pair(key: str) -> tuple[float, float]:
        v = spec.get(key) if isinstance(spec, dict) else None
        if (
            not isinstance(v, list | tuple)
            or len(v) != 2
            or not all(isinstance(e, int | float) and not isinstance(e, bool) and abs(e) < 1e300 for e in v)
            or not np.all(np.isfinite(np.asarray(v, dtype=float)))
            or not v[0] < v[1]
        ):
            raise InputError(
                f"must be [low, high] in metres with low < high, got {v!r}",
                source=source,
                where=f"field 'free_space.{key}'",
            )
        return float(v[0]), float(v[1])

    if not isinstance(spec, dict):
        raise InputError("must be a mapping {x: [lo, hi], y: [lo, hi]}", source=source, where="field 'free_space'")
    return FreeSpace(x=pair("x"), y=pair("y"))


def read_odometry(path: Path) -> Odometry:
    """Read and check ``odometry.csv``: finite values, frames 0..N-1, time strictly increasing, motion
    that a ground robot can make (:func:`probdet.io.plausibility.check_odometry`)."""
    cols = read_csv_table(path, [Column("frame", "int"), Column("t"), Column("x"), Column("y"), Column("theta")])
    frame = cols["frame"]
    expected = np.arange(len(frame))
    if not np.array_equal(frame, expected):
        i = int(np.flatnonzero(frame != expected)[0])
        raise InputError(
            f"frame numbers must run 0, 1, 2, ... one row per frame; expected {i}, got {int(frame[i])}",
            source=path,
            where=f"row {i + 2}, column 'frame'",
        )
    t = cols["t"]
    pose = np.stack([cols["x"], cols["y"], cols["theta"]], axis=1)
    check_odometry(t, pose, source=path, where=lambda i: f"row {i + 2}")
    return Odometry(frame=frame, t=t, pose=pose)


def read_sequence(root: str | Path) -> Sequence:
    """Open and validate a sequence directory; every problem is an InputError naming the file.

    Checks: ``sequence.yaml`` (format, fps, camera, free_space), ``frames/NNNNNN.png`` numbered
    0..N-1 with equal PNG sizes (header only; pixels are decoded by :meth:`Sequence.image`),
    ``odometry.csv`` with one finite row per frame and increasing time, optional ground truth.
    """
    root = Path(root)
    if not root.is_dir():
        raise InputError(
            "not a sequence directory (does not exist)" if not root.exists() else "not a directory", source=root
        )
    meta_path = root / "sequence.yaml"
    if not meta_path.exists():
        raise InputError("not a sequence directory (no sequence.yaml)", source=root)
    meta = load_yaml(meta_path)
    if "format" not in meta:
        raise InputError(f"missing 'format: {FORMAT}'", source=meta_path, where="field 'format'")
    try:
        check_format(meta["format"], FORMAT)
    except InputError as exc:
        raise exc.with_source(meta_path) from None
    known = {"format", "name", "fps", "camera", "free_space"}
    for k in meta:
        if k not in known:
            raise InputError(f"unknown field; known fields are {sorted(known)}", source=meta_path, where=f"field '{k}'")
    for k in ("fps", "camera", "free_space"):
        if k not in meta:
            raise InputError("missing required field", source=meta_path, where=f"field '{k}'")
    fps = meta["fps"]
    if isinstance(fps, bool) or not isinstance(fps, int | float) or not np.isfinite(fps) or fps <= 0:
        raise InputError(f"must be a positive number, got {fps!r}", source=meta_path, where="field 'fps'")
    camera = camera_from_spec(meta["camera"], base=root, source=meta_path)
    free_space = _free_space(meta["free_space"], meta_path)
    name = str(meta.get("name", root.name))

    frames_dir = root / "frames"
    if not frames_dir.is_dir():
        raise InputError("missing frames/ directory", source=root)
    pngs = sorted(p for p in frames_dir.iterdir() if p.suffix.lower() == ".png")
    if not pngs:
        raise InputError("no PNG frames", source=frames_dir)
    numbers = []
    for p in pngs:
        if not p.stem.isdigit():
            raise InputError("frame files must be named NNNNNN.png", source=p)
        numbers.append(int(p.stem))
    order = np.argsort(numbers, kind="stable")
    pngs = [pngs[i] for i in order]
    numbers = [numbers[i] for i in order]
    for a, b in zip(pngs, pngs[1:], strict=False):
        if int(a.stem) == int(b.stem):
            raise InputError(f"{a.name} and {b.name} are the same frame number", source=frames_dir)
    for i, n in enumerate(numbers):
        if n != i:
            raise InputError(f"frame {i:06d}.png is missing (frames must run 0..N-1)", source=frames_dir)
    w, h = _png_size(pngs[0])
    for p in pngs[1:]:
        if _png_size(p) != (w, h):
            pw, ph = _png_size(p)
            raise InputError(f"frame is {pw}x{ph}, frame 000000.png is {w}x{h}", source=p)
    if camera.width is not None and (camera.width, camera.height) != (w, h):
        raise InputError(
            f"frames are {w}x{h} but the camera is {camera.width}x{camera.height}",
            source=meta_path,
            where="field 'camera'",
        )
    check_annulus_in_image(camera, w, h, source=meta_path, where="field 'camera'", image=pngs[0].name)
    odo_path = root / "odometry.csv"
    odometry = read_odometry(odo_path)
    if len(odometry.frame) != len(pngs):
        raise InputError(
            f"has {len(odometry.frame)} rows but there are {len(pngs)} frames (one row per frame)", source=odo_path
        )
    gt_path = root / "groundtruth.csv"
    groundtruth = read_groundtruth(gt_path, len(pngs)) if gt_path.exists() else None
    return Sequence(
        root=root,
        name=name,
        fps=float(fps),
        camera=camera,
        free_space=free_space,
        frame_paths=tuple(pngs),
        odometry=odometry,
        groundtruth=groundtruth,
        width=w,
        height=h,
    )


def write_sequence(
    root: str | Path,
    *,
    name: str,
    fps: float,
    camera: HyperbolicMirror | str,
    free_space: FreeSpace,
    images: Iterable[np.ndarray],
    t: np.ndarray,
    pose: np.ndarray,
    groundtruth: Iterable[dict[str, Any]] | None = None,
) -> Path:
    """Write a sequence directory atomically (built in ``ROOT.partial``, then renamed).

    Parameters
    ----------
    camera : HyperbolicMirror or str
        Written inline, or as a path relative to ``root``.
    images : iterable of ndarray (H, W, 3) uint8 BGR
        One per frame, as many as ``t``.
    t : ndarray, shape (N,) [s]
    pose : ndarray, shape (N, 3)
        Odometry (x [m], y [m], theta [rad]).
    groundtruth : iterable of dict, optional
        Rows with keys frame, object_id, kind, moving, x, y, radius.
    """
    t = np.asarray(t, dtype=float)
    pose = np.asarray(pose, dtype=float)
    if pose.shape != (len(t), 3):
        raise ValueError(f"{len(t)} times but pose shape {pose.shape}")
    frames = ((float(ti), img, pi) for ti, img, pi in zip(t, images, pose, strict=True))
    return write_sequence_frames(
        root,
        name=name,
        fps=fps,
        camera=camera,
        free_space=free_space,
        frames=frames,
        groundtruth=groundtruth,
        check_frames=False,
    )[0]


def write_sequence_frames(
    root: str | Path,
    *,
    name: str,
    fps: float,
    camera: HyperbolicMirror | str,
    free_space: FreeSpace,
    frames: Iterable[tuple[float, np.ndarray, np.ndarray]],
    groundtruth: Iterable[dict[str, Any]] | None = None,
    check_frames: bool = True,
) -> tuple[Path, int]:
    """Write a sequence directory from a stream of frames, atomically; return it and its length.

    Frames are encoded as they arrive (constant memory); the directory is built in a private
    folder beside ``ROOT`` and swapped in by renames only when every frame has been written
    (:func:`probdet.io.atomic.building_dir`), so an input refused half-way (an :class:`InputError`
    raised by ``frames``) or a Ctrl-C leaves the previous ``ROOT``. An existing ``ROOT`` is
    replaced only when it is empty or a sequence directory (holds ``sequence.yaml``)
    holding nothing but what probdet writes there (``SEQUENCE_WRITES``): a user's file in it is refused
    before the build.

    Parameters
    ----------
    frames : iterable of (t [s], image (H, W, 3) uint8 BGR, pose (3,))
        In time order; pose is odometry (x [m], y [m], theta [rad]).
    check_frames : bool
        Refuse frames of differing sizes, non-increasing or non-finite times and poses.
    """
    root = Path(root)
    with building_dir(root, own="sequence.yaml", writes=SEQUENCE_WRITES) as tmp:
        (tmp / "frames").mkdir(parents=True)
        cam_spec: Any = camera if isinstance(camera, str) else dict(camera.to_mapping())
        meta = {
            "format": FORMAT,
            "name": name,
            "fps": float(fps),
            "camera": cam_spec,
            "free_space": {"x": list(free_space.x), "y": list(free_space.y)},
        }
        atomic_write_text(tmp / "sequence.yaml", dump_yaml(meta))
        ts: list[float] = []
        poses: list[np.ndarray] = []
        size: tuple[int, ...] | None = None
        for i, (ti, img, pi) in enumerate(frames):
            if check_frames:
                _check_frame(i, ti, img, pi, size, ts[-1] if ts else None)
                size = img.shape
            ok, enc = cv2.imencode(".png", img)
            if not ok:
                raise RuntimeError(f"PNG encoding failed for frame {i}")
            (tmp / "frames" / f"{i:06d}.png").write_bytes(enc.tobytes())
            ts.append(float(ti))
            poses.append(np.asarray(pi, dtype=float))
        n = len(ts)
        if check_frames and n == 0:
            raise InputError("no frames to write", source=root)
        t = np.asarray(ts, dtype=float)
        pose = np.asarray(poses, dtype=float).reshape(n, 3)
        write_csv_rows(
            tmp / "odometry.csv",
            ["frame", "t", "x", "y", "theta"],
            (
                [i, format_float(t[i]), format_float(pose[i, 0]), format_float(pose[i, 1]), format_float(pose[i, 2], 8)]
                for i in range(n)
            ),
        )
        if groundtruth is not None:
            header = ["frame", "object_id", "kind", "moving", "x", "y", "radius"]
            write_csv_rows(
                tmp / "groundtruth.csv",
                header,
                (
                    [
                        r["frame"],
                        r["object_id"],
                        r["kind"],
                        int(bool(r["moving"])),
                        format_float(float(r["x"])),
                        format_float(float(r["y"])),
                        format_float(float(r["radius"])),
                    ]
                    for r in groundtruth
                ),
            )
    return root, n


def _check_frame(
    i: int, t: float, img: np.ndarray, pose: np.ndarray, size: tuple[int, ...] | None, t_prev: float | None
) -> None:
    where = f"frame {i}"
    if not isinstance(img, np.ndarray) or img.dtype != np.uint8 or img.ndim != 3 or img.shape[2] != 3:
        got = (img.dtype, img.shape) if isinstance(img, np.ndarray) else type(img).__name__
        raise InputError(f"expected an (H, W, 3) uint8 image, got {got}", where=where)
    if size is not None and img.shape != size:
        raise InputError(f"frame is {img.shape[1]}x{img.shape[0]}, frame 0 is {size[1]}x{size[0]}", where=where)
    if not np.isfinite(t) or (t_prev is not None and t <= t_prev):
        raise InputError(f"time {t} s is not finite and greater than the previous {t_prev} s", where=where)
    if t_prev is not None and float(format_float(t)) <= float(format_float(t_prev)):  # as odometry.csv holds them
        raise InputError(
            f"time {t} s is within a microsecond of the previous {t_prev} s: odometry.csv holds times to the "
            "microsecond, so the two would read as one",
            where=where,
        )
    p = np.asarray(pose, dtype=float)
    if p.shape != (3,) or not np.all(np.isfinite(p)):
        raise InputError(f"pose must be 3 finite numbers (x, y, theta), got {p}", where=where)
