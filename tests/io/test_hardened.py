"""Hardened input: every reader fed mutated files refuses them cleanly or reads them correctly.

Property-based (hypothesis): a valid file is truncated, has lines dropped, repeated or shuffled,
cells or values replaced by NaN, infinity, huge numbers, text or wrong YAML types, bytes flipped,
zeroed or appended. The reader must then either raise :class:`InputError` (one line, naming a file
of the input) or return data that satisfies the format's invariants; any other exception fails.
Examples are derandomised (the same cases every run) and no example database is written.
"""

from __future__ import annotations

import re
import shutil
import tempfile
from pathlib import Path
from types import SimpleNamespace

import cv2
import numpy as np
import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from probdet.camera import HyperbolicMirror
from probdet.detectors.run_on_source import method_config, run_sequence
from probdet.errors import InputError
from probdet.floor import FreeSpace
from probdet.io.camera_file import load_camera, load_unified, save_unified
from probdet.io.open_input import DEFAULT_FREE_SPACE
from probdet.io.sequence import read_sequence, write_sequence
from probdet.io.tables import Column, read_csv_table
from probdet.io.video import VideoSource
from probdet.io.yamlio import load_yaml

ROOT = Path(__file__).resolve().parents[2]
N = 60  # examples per reader (see CASES below for the total)


def fuzz(n: int = N):
    return settings(
        max_examples=n,
        deadline=None,
        derandomize=True,
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
    )


CSV_TOKENS = [
    "nan",
    "NaN",
    "inf",
    "-inf",
    "Infinity",
    "",
    " ",
    "abc",
    "1e400",
    "-1e999",
    "99999999999999999999999",
    "0x1F",
    "1_0",
    "\x00",
    '"',
    "1,2",
    "-0",
    "1e-400",
    "\u0663",
    "1.5.2",
    "+",
    "true",
    "-1",
    "0",
    "1e308",
]
YAML_TOKENS = [
    ".nan",
    ".inf",
    "-.inf",
    "[1, 2]",
    "{a: 1}",
    "null",
    "'x'",
    "true",
    "1e400",
    "1.0e+400",
    "99999999999999999999999999999",
    "-",
    "",
    "0",
    "-1",
    "1.0e-320",
    "'1.0'",
    "[]",
    "{}",
    "!!binary aGVsbG8=",
    "*b",
    ": :",
    "\t",
    "[",
    "'",
    "1 # c",
    "~",
]
SAFE_TEXT = st.text(alphabet=st.characters(blacklist_categories=("Cs",)), max_size=12)


@st.composite
def mutated_text(draw, text: str, *, csv: bool) -> bytes:
    """``text`` with one mutation, as bytes (some mutations are not valid UTF-8)."""
    lines = text.splitlines(keepends=True)
    kind = draw(
        st.sampled_from(
            ["truncate", "drop", "repeat", "shuffle", "swap", "value", "value", "insert", "bytes", "extra_field"]
        )
    )
    i = draw(st.integers(0, max(len(lines) - 1, 0)))
    if kind == "truncate":
        return text.encode()[: draw(st.integers(0, len(text.encode())))]
    if kind == "drop":
        del lines[i]
    elif kind == "repeat":
        lines.insert(i, lines[i])
    elif kind == "shuffle":
        head = 1 if csv and draw(st.booleans()) else 0
        lines = lines[:head] + draw(st.permutations(lines[head:]))
    elif kind == "swap":
        j = draw(st.integers(0, len(lines) - 1))
        lines[i], lines[j] = lines[j], lines[i]
    elif kind == "value":
        token = draw(st.sampled_from(CSV_TOKENS if csv else YAML_TOKENS) | SAFE_TEXT)
        line = lines[i].rstrip("\n")
        if csv:
            cells = line.split(",")
            cells[draw(st.integers(0, len(cells) - 1))] = token
            line = ",".join(cells)
        elif ":" in line:
            key, _, _ = line.partition(":")
            line = f"{key}: {token}"
        else:
            line = token
        lines[i] = line + "\n"
    elif kind == "extra_field":
        lines[i] = lines[i].rstrip("\n") + ("," + draw(st.sampled_from(CSV_TOKENS)) if csv else "\nextra_key: 1") + "\n"
    elif kind == "insert":
        pos = draw(st.integers(0, len(text)))
        return (text[:pos] + draw(SAFE_TEXT) + text[pos:]).encode()
    elif kind == "bytes":
        data = bytearray(text.encode())
        pos = draw(st.integers(0, len(data)))
        return bytes(data[:pos]) + draw(st.binary(min_size=1, max_size=8)) + bytes(data[pos:])
    return "".join(lines).encode()


@st.composite
def mutated_bytes(draw, data: bytes) -> bytes:
    """``data`` truncated, with bytes flipped or zeroed (biased to the first and last 4 KiB), or extended."""
    n = len(data)
    kind = draw(st.sampled_from(["truncate", "flip", "flip", "zero", "append", "cut"]))

    def pos() -> int:
        where = draw(st.sampled_from(["head", "tail", "any"]))
        if where == "head":
            return draw(st.integers(0, min(n, 4096) - 1))
        if where == "tail":
            return draw(st.integers(max(0, n - 4096), n - 1))
        return draw(st.integers(0, n - 1))

    if kind == "truncate":
        return data[: draw(st.integers(0, n - 1))]
    if kind == "append":
        return data + draw(st.binary(min_size=1, max_size=64))
    buf = bytearray(data)
    if kind == "flip":
        for _ in range(draw(st.integers(1, 6))):
            buf[pos()] ^= draw(st.integers(1, 255))
        return bytes(buf)
    a = pos()
    b = min(n, a + draw(st.integers(1, 256)))
    if kind == "zero":
        buf[a:b] = bytes(b - a)
        return bytes(buf)
    return bytes(buf[:a] + buf[b:])


def refused_cleanly(exc: InputError, inside: Path) -> None:
    """One line, naming a file or directory of the input under test."""
    text = str(exc)
    event("refused: " + re.sub(r"[0-9]+", "N", exc.problem)[:60])
    assert "\n" not in text and text
    assert exc.source is not None, text
    src = Path(exc.source).resolve()
    assert src == inside.resolve() or inside.resolve() in src.parents, text


def _scratch(base: Path) -> tempfile.TemporaryDirectory:
    return tempfile.TemporaryDirectory(dir=base)


# ---------------------------------------------------------------- camera files
@pytest.fixture(scope="module")
def base(tmp_path_factory):
    return tmp_path_factory.mktemp("hardened")


CAMERA_TEXT = (ROOT / "models" / "cameras" / "default.yaml").read_text()


@fuzz()
@given(data=st.data())
def test_camera_file(base, data):
    mutated = data.draw(mutated_text(CAMERA_TEXT, csv=False))
    with _scratch(base) as d:
        path = Path(d) / "camera.yaml"
        path.write_bytes(mutated)
        try:
            cam = load_camera(path)
        except InputError as exc:
            refused_cleanly(exc, path)
            return
        assert isinstance(cam, HyperbolicMirror) and 0 < cam.b < cam.c and cam.r_min_px < cam.r_max_px


@fuzz(40)
@given(data=st.data())
def test_unified_camera_file(base, data, camera):
    path0 = base / "unified.yaml"
    if not path0.exists():
        save_unified(camera, path0)
    mutated = data.draw(mutated_text(path0.read_text(), csv=False))
    with _scratch(base) as d:
        path = Path(d) / "unified.yaml"
        path.write_bytes(mutated)
        try:
            cam = load_unified(path)
        except InputError as exc:
            refused_cleanly(exc, path)
            return
        assert np.isfinite(cam.f) and 0 < cam.unified().xi < 1


# ---------------------------------------------------------------- sequence directories
@pytest.fixture(scope="module")
def sequence_dir(base, camera):
    v, u = np.mgrid[0:240, 0:320]
    images = [np.dstack([(u + 7 * k) % 256, (v * 2) % 256, np.full_like(u, 40 * k)]).astype(np.uint8) for k in range(4)]
    gt = [dict(frame=i, object_id="p1", kind="person", moving=1, x=2.0, y=0.5 + 0.1 * i, radius=0.2) for i in range(4)]
    return write_sequence(
        base / "seq",
        name="fuzz",
        fps=30,
        camera=camera,
        free_space=FreeSpace((-0.5, 0.5), (-1.0, 1.0)),
        images=images,
        t=np.arange(4) / 30.0,
        pose=np.column_stack([0.01 * np.arange(4), np.zeros(4), np.zeros(4)]),
        groundtruth=gt,
    )


SEQUENCE_TARGETS = [
    "sequence.yaml",
    "odometry.csv",
    "odometry.csv",
    "groundtruth.csv",
    "frames/000001.png",
    "frames/000003.png",
    "structure",
]


@fuzz(80)
@given(data=st.data())
def test_sequence_directory(base, sequence_dir, data):
    target = data.draw(st.sampled_from(SEQUENCE_TARGETS))
    with _scratch(base) as d:
        root = Path(d) / "seq"
        shutil.copytree(sequence_dir, root)
        if target == "structure":
            op = data.draw(st.sampled_from(["delete", "rename", "extra", "empty_dir", "dir_as_file"]))
            frame = root / "frames" / f"{data.draw(st.integers(0, 3)):06d}.png"
            if op == "delete":
                frame.unlink()
            elif op == "rename":
                frame.rename(
                    root
                    / "frames"
                    / data.draw(st.sampled_from(["7.png", "x.png", "000009.png", "1.png", "000002.PNG"]))
                )
            elif op == "extra":
                shutil.copy(frame, root / "frames" / "000004.png")
            elif op == "empty_dir":
                (root / "odometry.csv").unlink()
                (root / "odometry.csv").mkdir()
            else:
                shutil.rmtree(root / "frames")
                (root / "frames").write_text("not a directory")
        else:
            path = root / target
            original = path.read_bytes()
            path.write_bytes(
                data.draw(mutated_bytes(original))
                if target.endswith(".png")
                else data.draw(mutated_text(original.decode(), csv=target.endswith(".csv")))
            )
        try:
            seq = read_sequence(root)
            frames = list(seq.frames())
        except InputError as exc:
            refused_cleanly(exc, root)
            return
        # a correct read: one finite odometry row per frame, time increasing, frames decoded alike
        assert len(frames) == len(seq) == len(seq.odometry.t) >= 1
        assert np.all(np.diff(seq.odometry.t) > 0) and np.all(np.isfinite(seq.odometry.pose))
        assert all(img.shape == (seq.height, seq.width, 3) and img.dtype == np.uint8 for _, _, img, _ in frames)
        if seq.groundtruth is not None:
            gt = seq.groundtruth
            assert np.all(gt.frame < len(seq)) and np.all(np.isfinite(gt.x))
            pairs = set(zip(gt.frame.tolist(), gt.object_id.tolist(), strict=True))
            assert len(pairs) == len(gt.frame)  # one row per object and frame


# ---------------------------------------------------------------- strict CSV tables
TABLE = [
    Column("frame", "int"),
    Column("t"),
    Column("r", "opt_float"),
    Column("kind", "str", choices=("a", "b")),
    Column("note", "opt_str", required=False),
]
CELLS = st.sampled_from(CSV_TOKENS + ["1", "2.5", "a", "b", "-3", "4e2", ".5"])


@fuzz(80)
@given(
    header=st.permutations(["frame", "t", "r", "kind", "note"]).map(list),
    drop=st.one_of(st.just(-1), st.integers(0, 4)),
    rows=st.lists(st.lists(CELLS, min_size=5, max_size=5), max_size=6),
    ragged=st.one_of(st.just(None), st.tuples(st.integers(0, 5), st.integers(-1, 1))),
    tail=st.sampled_from(["", "\n", "\n\n", "\r\n", ","]),
)
def test_csv_table(base, header, drop, rows, tail, ragged):
    if drop >= 0:
        del header[drop]
        rows = [r[:-1] for r in rows]
    if ragged is not None and rows:
        r = rows[ragged[0] % len(rows)]
        rows[ragged[0] % len(rows)] = r[:-1] if ragged[1] < 0 else r + ["1"] * ragged[1]
    text = ",".join(header) + "\n" + "\n".join(",".join(r) for r in rows) + tail
    with _scratch(base) as d:
        path = Path(d) / "t.csv"
        path.write_text(text, encoding="utf-8")
        try:
            cols = read_csv_table(path, TABLE)
        except InputError as exc:
            refused_cleanly(exc, path)
            return
    assert cols["frame"].dtype == np.int64 and np.all(np.isfinite(cols["t"]))
    assert set(cols["kind"]) <= {"a", "b"} and not np.any(np.isinf(cols["r"]))
    assert len({len(v) for v in cols.values()}) == 1 and len(cols["t"]) >= 1


# ---------------------------------------------------------------- interaction logs
@pytest.fixture(scope="module")
def interaction_dir(base):
    sim = pytest.importorskip("probdet.sim.interaction_generator")
    return sim.INTERACTION_SCENARIOS["interaction_default"](0, base / "run")


@fuzz(60)
@given(data=st.data())
def test_interaction_log(base, interaction_dir, data):
    from probdet.io.interaction import read_interaction

    target = data.draw(st.sampled_from(["interaction.yaml", "events.csv", "events.csv", "people.csv", "labels.csv"]))
    with _scratch(base) as d:
        root = Path(d) / "run"
        shutil.copytree(interaction_dir, root)
        path = root / target
        path.write_bytes(data.draw(mutated_text(path.read_text(), csv=target.endswith(".csv"))))
        try:
            run = read_interaction(root)
        except InputError as exc:
            refused_cleanly(exc, root)
            return
        assert np.all(np.diff(run.events.t) >= 0) and run.meta.duration_s > 0


# ---------------------------------------------------------------- detector configs
CONFIG_TEXT = """paper:
  epsilon_m: 0.15
  dt_s: 0.25
  floor:
    p: 3
    T_D: 18000.0
probabilistic:
  confidence: 0.99
"""


@fuzz(50)
@given(data=st.data())
def test_detector_config(base, camera, data):
    empty = SimpleNamespace(
        name="none", camera=camera, free_space=DEFAULT_FREE_SPACE, fps=30.0, frames=lambda: iter(())
    )
    with _scratch(base) as d:
        path = Path(d) / "config.yaml"
        path.write_bytes(data.draw(mutated_text(CONFIG_TEXT, csv=False)))
        for method in ("paper", "probabilistic"):
            try:
                config = load_yaml(path)
                assert run_sequence(empty, method, config, config_source=path) == []
            except InputError as exc:
                refused_cleanly(exc, path)
                continue
            assert all(np.isfinite(v) for v in _numbers(method_config(config, method)))


def _numbers(mapping):
    for v in mapping.values():
        if isinstance(v, dict):
            yield from _numbers(v)
        elif isinstance(v, float):
            yield v


# ---------------------------------------------------------------- bags
SMALL_CAM = HyperbolicMirror(b=0.0234, c=0.0365, f=60.0, Z=-1.0, cx=32.0, cy=24.0, r_min_px=3.0, r_max_px=20.0)


def _small_frames(n: int = 4):
    rng = np.random.default_rng(42)
    return [rng.integers(0, 255, (48, 64, 3), dtype=np.uint8) for _ in range(n)]


@pytest.fixture(scope="module")
def bags(base):
    pytest.importorskip("rosbags")
    from probdet.io.rosbag import write_bag

    t0 = 1_600_000_000 * 10**9
    images = [(t0 + k * 10**8, img) for k, img in enumerate(_small_frames())]
    odometry = [(t0 - 10**7 + k * 5 * 10**7, np.array([0.01 * k, 0.0, 0.02 * k])) for k in range(9)]
    return {
        "ros1": write_bag(base / "fuzz.bag", images=images, odometry=odometry, ros=1),
        "ros2-db3": write_bag(base / "fuzz_db3", images=images, odometry=odometry, ros=2, image_format="png"),
        "ros2-mcap": write_bag(
            base / "fuzz_mcap", images=images, odometry=odometry, ros=2, storage="mcap", image_format="jpeg"
        ),
    }


def _check_bag(path: Path, inside: Path) -> None:
    from probdet.io.rosbag import BagSource

    try:
        src = BagSource(
            path, image_topic="/camera/image", odom_topic="/odom", camera=SMALL_CAM, free_space=DEFAULT_FREE_SPACE
        )
        frames = list(src.frames())
    except InputError as exc:
        refused_cleanly(exc, inside)
        return
    t = np.array([f[1] for f in frames])
    assert len(frames) == src.counts.kept >= 1 and np.all(np.diff(t) > 0)
    assert all(f[2].shape == frames[0][2].shape and f[2].dtype == np.uint8 for f in frames)
    assert np.all(np.isfinite(np.array([f[3] for f in frames])))


@pytest.mark.parametrize("kind", ["ros1", "ros2-db3", "ros2-mcap"])
@fuzz(40)
@given(data=st.data())
def test_bag(base, bags, kind, data):
    original = bags[kind]
    with _scratch(base) as d:
        if kind == "ros1":
            path = Path(d) / "fuzz.bag"
            path.write_bytes(data.draw(mutated_bytes(original.read_bytes())))
            _check_bag(path, path)
            return
        root = Path(d) / original.name
        shutil.copytree(original, root)
        if data.draw(st.booleans()):
            meta = root / "metadata.yaml"
            meta.write_bytes(data.draw(mutated_text(meta.read_text(), csv=False)))
        else:
            store = next(p for p in root.iterdir() if p.suffix in (".db3", ".mcap"))
            store.write_bytes(data.draw(mutated_bytes(store.read_bytes())))
        _check_bag(root, root)


# ---------------------------------------------------------------- videos
@pytest.fixture(scope="module")
def video(base):
    path = base / "fuzz.mkv"
    vw = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"FFV1"), 10.0, (64, 48))
    if not vw.isOpened():
        pytest.skip("OpenCV cannot write FFV1 here")
    for img in _small_frames(6):
        vw.write(img)
    vw.release()
    odo = base / "fuzz_odom.csv"
    odo.write_text("t,x,y,theta\n" + "".join(f"{0.05 * k:.2f},{0.01 * k},0,{0.03 * k}\n" for k in range(12)))
    return SimpleNamespace(path=path, odometry=odo)


@fuzz(40)
@given(data=st.data())
def test_video(base, video, data):
    with _scratch(base) as d:
        path, odo = Path(d) / "v.mkv", Path(d) / "o.csv"
        shutil.copy(video.path, path)
        shutil.copy(video.odometry, odo)
        if data.draw(st.booleans()):
            path.write_bytes(data.draw(mutated_bytes(video.path.read_bytes())))
        else:
            odo.write_bytes(data.draw(mutated_text(video.odometry.read_text(), csv=True)))
        try:
            src = VideoSource(path, odometry=odo, camera=SMALL_CAM, free_space=DEFAULT_FREE_SPACE)
            frames = list(src.frames())
        except InputError as exc:
            refused_cleanly(exc, Path(d))
            return
        t = np.array([f[1] for f in frames])
        assert len(frames) >= 1 and np.all(np.diff(t) > 0)
        assert all(f[2].shape == (48, 64, 3) for f in frames)
        assert np.all(np.isfinite(np.array([f[3] for f in frames])))


# examples per run: 60 + 40 camera, 80 sequence, 80 table, 60 interaction, 50 config,
# 3 x 40 bags, 40 video = 530
CASES = 60 + 40 + 80 + 80 + 60 + 50 + 3 * 40 + 40  # = 530


# ---------------------------------------------------------------- the command line: exit 2, one line, nothing written
def _compressed_bag(path: Path, payloads: list[bytes]) -> Path:
    """A ROS 1 bag of CompressedImage messages with the given payloads, and steady odometry."""
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS1_NOETIC)
    T = ts.types
    G = "geometry_msgs/msg/"

    def header(ns):
        return T["std_msgs/msg/Header"](
            seq=0, stamp=T["builtin_interfaces/msg/Time"](sec=ns // 10**9, nanosec=ns % 10**9), frame_id="c"
        )

    zero = T[G + "Vector3"](x=0.0, y=0.0, z=0.0)
    with Writer(path) as w:
        ci = w.add_connection("/camera/image", "sensor_msgs/msg/CompressedImage", typestore=ts)
        co = w.add_connection("/odom", "nav_msgs/msg/Odometry", typestore=ts)
        for k in range(len(payloads) * 2 + 3):
            ns = 10**9 + k * 5 * 10**7
            pose = T[G + "Pose"](
                position=T[G + "Point"](x=0.01 * k, y=0.0, z=0.0),
                orientation=T[G + "Quaternion"](x=0.0, y=0.0, z=0.0, w=1.0),
            )
            msg = T["nav_msgs/msg/Odometry"](
                header=header(ns),
                child_frame_id="b",
                pose=T[G + "PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
                twist=T[G + "TwistWithCovariance"](
                    twist=T[G + "Twist"](linear=zero, angular=zero), covariance=np.zeros(36)
                ),
            )
            w.write(co, ns, ts.serialize_ros1(msg, "nav_msgs/msg/Odometry"))
        for k, data in enumerate(payloads):
            ns = 11 * 10**8 + k * 10**8
            msg = T["sensor_msgs/msg/CompressedImage"](
                header=header(ns), format="jpeg", data=np.frombuffer(data, np.uint8)
            )
            w.write(ci, ns, ts.serialize_ros1(msg, "sensor_msgs/msg/CompressedImage"))
    return path


def _cli_refuses(capsys, argv, expect, out: Path | None = None) -> None:
    from probdet.cli import main

    code = main(argv)
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert expect in err, err
    if out is not None:
        assert not out.exists() and not out.with_name(out.name + ".partial").exists()


def test_cli_bag_with_a_corrupt_image_midway(tmp_path, capsys):
    pytest.importorskip("rosbags")
    from probdet.io.camera_file import save_camera

    ok = cv2.imencode(".jpg", _small_frames(1)[0])[1].tobytes()
    bag = _compressed_bag(tmp_path / "c.bag", [ok, ok, ok[: len(ok) // 3], ok])
    save_camera(SMALL_CAM, tmp_path / "cam.yaml")
    out = tmp_path / "seq"
    _cli_refuses(
        capsys,
        [
            "convert",
            str(bag),
            "--image-topic",
            "/camera/image",
            "--odom-topic",
            "/odom",
            "--camera",
            str(tmp_path / "cam.yaml"),
            "--output",
            str(out),
        ],
        "topic '/camera/image', message 3: cannot decode the compressed image",
        out,
    )
    det, overlay = tmp_path / "det.csv", tmp_path / "overlay"
    _cli_refuses(
        capsys,
        [
            "detect",
            str(bag),
            "--image-topic",
            "/camera/image",
            "--odom-topic",
            "/odom",
            "--camera",
            str(tmp_path / "cam.yaml"),
            "--output",
            str(det),
            "--progress",
            "off",
            "--overlay",
            str(overlay),
            "--mp4",
        ],
        "message 3: cannot decode the compressed image",
        det,
    )
    assert not overlay.exists() and not (tmp_path / "overlay.partial").exists()


@pytest.mark.parametrize(
    "mutate, expect",
    [
        (
            lambda p: p.write_text(p.read_text().replace("probdet-camera/1", "probdet-camera/2")),
            "field 'format': unsupported version 'probdet-camera/2'",
        ),
        (lambda p: p.write_text(""), "expected a mapping of fields, the file is empty"),
        (lambda p: p.write_text(p.read_text().replace("f: 320.0", "f: .nan")), "field 'f': must be a finite"),
        (lambda p: p.write_text(p.read_text().replace("f: 320.0", "f: [320]")), "field 'f': must be a finite"),
        (lambda p: p.write_text(p.read_text() + "colour: red\n"), "field 'colour': unknown field"),
        (lambda p: (p.unlink(), p.mkdir()), "is a directory"),
    ],
)
def test_cli_bad_camera_file(tmp_path, capsys, mutate, expect):
    pytest.importorskip("rosbags")
    cam = tmp_path / "cam.yaml"
    shutil.copy(ROOT / "models" / "cameras" / "default.yaml", cam)
    mutate(cam)
    bag = tmp_path / "b.bag"
    bag.write_bytes(b"#ROSBAG V2.0\n")
    out = tmp_path / "seq"
    _cli_refuses(
        capsys,
        ["convert", str(bag), "--image-topic", "/c", "--odom-topic", "/o", "--camera", str(cam), "--output", str(out)],
        f"cam.yaml: {expect}" if "directory" not in expect else expect,
        out,
    )


@pytest.mark.parametrize(
    "text, expect",
    [
        ("paper: {epsilon_m: .nan}\n", "config.yaml: parameter 'epsilon_m' must be a finite number"),
        ("paper: {epsilon_m: .inf}\n", "config.yaml: parameter 'epsilon_m' must be a finite number"),
        ("paper: {epsilonm: 0.1}\n", "config.yaml: unknown parameter 'epsilonm'"),
        ("paper: {epsilon_m: fast}\n", "config.yaml: parameter 'epsilon_m' must be a number"),
        ("paper: [1, 2]\n", "config.yaml: section 'paper': must be a mapping"),
        ("", "config.yaml: expected a mapping of fields, the file is empty"),
        # never read in part: a format of another file or version, a key beside the sections, a section not a mapping
        ("format: probdet-detector/99\n", "config.yaml: field 'format': unsupported version 'probdet-detector/99'"),
        ("format: 17\n", "config.yaml: field 'format': format must look like"),
        ("format: probdet-camera/1\n", "config.yaml: field 'format': expected a 'probdet-detector' file"),
        ("paper: {epsilon_m: 0.2}\nepsilon_m: 5\n", "config.yaml: key 'epsilon_m': a config with method sections"),
        ("paper: {epsilon_m: 0.2}\npapr: {epsilon_m: 5}\n", "config.yaml: key 'papr': a config with method sections"),
        ("paper: false\n", "config.yaml: section 'paper': must be a mapping"),
    ],
)
def test_cli_bad_config(sequence_dir, tmp_path, capsys, text, expect):
    cfg = tmp_path / "config.yaml"
    cfg.write_text(text)
    out = tmp_path / "det.csv"
    _cli_refuses(
        capsys,
        ["detect", str(sequence_dir), "--config", str(cfg), "--output", str(out), "--progress", "off"],
        expect,
        out,
    )


def test_cli_config_of_sections_only(sequence_dir, tmp_path, capsys):
    from probdet.cli import main

    cfg = tmp_path / "config.yaml"
    cfg.write_text("format: probdet-detector/1\npaper: {epsilon_m: 0.2}\nsimple:\n")  # one section empty
    out = tmp_path / "det.csv"
    assert main(["detect", str(sequence_dir), "--config", str(cfg), "--output", str(out), "--progress", "off"]) == 0
    capsys.readouterr()


@pytest.mark.parametrize(
    "path, expect",
    [
        ("missing.bag", "bag not found"),
        ("file.txt/inside.bag", "bag not found"),
        ("empty.bag", "empty file"),
        ("nometa", "not a sequence directory"),
        ("notes.txt", "unknown input file type '.txt'"),
    ],
)
def test_cli_unreadable_inputs(tmp_path, capsys, path, expect):
    (tmp_path / "file.txt").write_text("x")
    (tmp_path / "notes.txt").write_text("x")
    (tmp_path / "empty.bag").write_bytes(b"")
    (tmp_path / "nometa").mkdir()
    (tmp_path / "nometa" / "data.db3").write_bytes(b"x")
    out = tmp_path / "det.csv"
    _cli_refuses(
        capsys,
        [
            "detect",
            str(tmp_path / path),
            "--image-topic",
            "/c",
            "--odom-topic",
            "/o",
            "--camera",
            str(ROOT / "models" / "cameras" / "default.yaml"),
            "--output",
            str(out),
            "--progress",
            "off",
        ]
        if path.endswith(".bag")
        else ["detect", str(tmp_path / path), "--output", str(out), "--progress", "off"],
        expect,
        out,
    )
