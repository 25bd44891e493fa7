"""Every reader, fed a corrupted variant of a valid input, refuses it with InputError naming the file, or reads it.

Corruption classes (hypothesis chooses class, place and value): a missing column, NaN, infinity, time
going backwards, a duplicated row, an unknown major format version, a truncated file, binary junk,
huge numbers. Readers: the sequence directory (sequence.yaml, odometry.csv, groundtruth.csv, a
frame), the camera file, the interaction directory (interaction.yaml, events.csv, people.csv,
labels.csv), detections.csv, the experiment config and board points; detections.csv and the
experiment config also through the command line (exit status 2 and one line naming the file). Any
other exception fails the test. Examples are derandomised and no example database is written.
"""

from __future__ import annotations

import contextlib
import io
import shutil
import tempfile
from pathlib import Path

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from probdet.calibration.board_types import BoardView
from probdet.cli import main
from probdet.errors import InputError
from probdet.experiments.config import load_experiment
from probdet.floor import FreeSpace
from probdet.io.board_points import read_board_points, write_board_csv
from probdet.io.camera_file import load_camera
from probdet.io.detections import read_detections
from probdet.io.interaction import read_interaction
from probdet.io.sequence import read_sequence, write_sequence

ROOT = Path(__file__).resolve().parents[2]
CLASSES = ("missing_column", "nan", "inf", "backwards", "duplicate", "version", "truncate", "junk", "huge")
HUGE = ("1e308", "-1e308", "1e400", "99999999999999999999999999", "1.7976931348623157e308", "-9e99")


def fuzz(n: int):
    return settings(
        max_examples=n,
        deadline=None,
        derandomize=True,
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.function_scoped_fixture],
    )


@st.composite
def corrupted(draw, data: bytes, *, kind: str) -> bytes:
    """``data`` (a CSV table, a YAML mapping or a binary file, by ``kind``) with one corruption class applied."""
    cls = draw(st.sampled_from(CLASSES))
    if cls == "truncate":
        return data[: draw(st.integers(0, len(data) - 1))]
    if cls == "junk":
        junk = draw(st.binary(min_size=1, max_size=64))
        if draw(st.booleans()):
            return junk
        pos = draw(st.integers(0, len(data)))
        return data[:pos] + junk + data[pos:]
    if kind == "binary":  # a PNG: the header's width made absurd, or bytes flipped
        buf = bytearray(data)
        if cls == "huge":
            buf[16:20] = b"\xff\xff\xff\xff"
        else:
            i = draw(st.integers(0, len(buf) - 1))
            buf[i] ^= draw(st.integers(1, 255))
        return bytes(buf)
    lines = data.decode().splitlines()
    if kind == "csv":
        header, rows = lines[0].split(","), [ln.split(",") for ln in lines[1:]]
        j = draw(st.integers(0, len(header) - 1))
        i = draw(st.integers(0, max(len(rows) - 1, 0)))
        if cls == "missing_column":
            header.pop(j)
            rows = [r[:j] + r[j + 1 :] for r in rows]
        elif cls in ("nan", "inf", "huge", "version") and rows:
            rows[i][j] = draw(
                st.sampled_from({"nan": ("nan", "NaN"), "inf": ("inf", "-inf", "Infinity")}.get(cls, HUGE))
            )
        elif cls == "backwards" and len(rows) > 1:
            k = min(i, len(rows) - 2)
            rows[k], rows[k + 1] = rows[k + 1], rows[k]
        elif cls == "duplicate" and rows:
            rows.insert(i, list(rows[i]))
        return ("\n".join(",".join(r) for r in [header, *rows]) + "\n").encode()
    # YAML: one "key: value" line changed
    i = draw(st.integers(0, len(lines) - 1))
    key = lines[i].partition(":")[0]
    if cls == "version":
        return "\n".join(
            ln.replace("/1", f"/{draw(st.sampled_from(['2', '0', '99', '2.0']))}") if ln.startswith("format:") else ln
            for ln in lines
        ).encode()
    if cls == "missing_column":
        del lines[i]
    elif cls == "duplicate":
        lines.insert(i, lines[i])
    elif cls == "backwards":
        lines[i] = f"{key}: -1" if key.strip() else lines[i]
    else:
        token = {"nan": (".nan", ".NaN"), "inf": (".inf", "-.inf")}.get(cls, HUGE)
        lines[i] = f"{key}: {draw(st.sampled_from(token))}"
    return ("\n".join(lines) + "\n").encode()


def refused(exc: InputError, inside: Path) -> None:
    """One line naming a file or directory of the input under test."""
    text = str(exc)
    assert text and "\n" not in text
    assert exc.source is not None, text
    src = Path(exc.source).resolve()
    assert src == inside.resolve() or inside.resolve() in src.parents, text


# ---------------------------------------------------------------- valid inputs
@pytest.fixture(scope="module")
def base(tmp_path_factory):
    return tmp_path_factory.mktemp("readers")


@pytest.fixture(scope="module")
def sequence_dir(base):
    cam = load_camera(ROOT / "models" / "cameras" / "default.yaml")
    v, u = np.mgrid[0:240, 0:320]
    images = [np.dstack([(u + 5 * k) % 256, (v * 3) % 256, np.full_like(u, 30 * k)]).astype(np.uint8) for k in range(3)]
    gt = [
        dict(frame=i, object_id=o, kind="person", moving=1, x=2.0, y=0.4 * j + 0.05 * i, radius=0.2)
        for i in range(3)
        for j, o in enumerate(("p1", "p2"))
    ]
    pose = np.column_stack([0.012 * np.arange(3), 0.001 * np.arange(3), 0.004 * np.arange(3)])
    return write_sequence(
        base / "seq",
        name="prop",
        fps=30,
        camera=cam,
        free_space=FreeSpace((-0.5, 0.5), (-1, 1)),
        images=images,
        t=np.arange(3) / 30.0,
        pose=pose,
        groundtruth=gt,
    )


@pytest.fixture(scope="module")
def interaction_dir(base):
    root = base / "run"
    root.mkdir()
    (root / "interaction.yaml").write_text(
        "format: probdet-interaction/1\nname: prop\nduration_s: 4.0\nstep_s: 1.0\nsector_deg: 15\n"
    )
    (root / "events.csv").write_text(
        "t,function,bearing_deg,range_m,stimulus\n0.50,face,35.0,2.10,\n"
        "1.20,sound,40.0,,\n2.00,speech,,,\n3.10,tactile,90.0,,comfortable\n"
    )
    (root / "people.csv").write_text(
        "t,person_id,bearing_deg,range_m\n0.0,a,30.0,2.0\n1.0,a,32.0,1.8\n"
        "2.0,a,34.0,1.6\n3.0,a,36.0,1.4\n4.0,a,38.0,1.2\n"
    )
    (root / "labels.csv").write_text(
        "t,labeler,partner_id\n0.0,l1,a\n0.0,l2,a\n1.0,l1,a\n1.0,l2,\n2.0,l1,a\n2.0,l2,a\n"
    )
    read_interaction(root)  # valid as written
    return root


DETECTIONS = (
    "frame,t,bearing_deg,range_m,x,y,score\n0,0.000,19.5,2.31,2.18,0.77,0.93\n"
    "1,0.033,20.0,2.30,2.16,0.79,0.90\n2,0.067,21.0,2.28,2.13,0.82,0.88\n"
)
EXPERIMENT = (
    "format: probdet-experiment/1\nname: prop\nscenarios: [p1]\nmethods: [paper]\nseeds: [0, 1]\nduration_s: 0.5\n"
)


@pytest.fixture(scope="module")
def board_csv(base):
    rng = np.random.default_rng(8)
    P = np.column_stack([np.repeat(np.arange(3.0), 3), np.tile(np.arange(3.0), 3), np.zeros(9)]) * 0.03
    views = [BoardView(f"v{k}.png", P, rng.uniform(100, 400, (9, 2))) for k in range(2)]
    path = base / "board.csv"
    write_board_csv(path, views)
    return path


# ---------------------------------------------------------------- the readers
SEQ_TARGETS = {"sequence.yaml": "yaml", "odometry.csv": "csv", "groundtruth.csv": "csv", "frames/000001.png": "binary"}


@fuzz(45)
@given(data=st.data())
def test_sequence_directory(base, sequence_dir, data):
    target = data.draw(st.sampled_from(sorted(SEQ_TARGETS)))
    with tempfile.TemporaryDirectory(dir=base) as d:
        root = Path(d) / "seq"
        shutil.copytree(sequence_dir, root)
        path = root / target
        path.write_bytes(data.draw(corrupted(path.read_bytes(), kind=SEQ_TARGETS[target])))
        try:
            seq = read_sequence(root)
            frames = list(seq.frames())
        except InputError as exc:
            refused(exc, root)
            return
        assert len(frames) == len(seq.odometry.t) and np.all(np.diff(seq.odometry.t) > 0)
        assert np.all(np.isfinite(seq.odometry.pose)) and np.all(np.abs(seq.odometry.pose[:, :2]) < 1e6)
        if seq.groundtruth is not None:
            assert np.all(np.isfinite(seq.groundtruth.x)) and np.all(seq.groundtruth.frame < len(seq))


@fuzz(30)
@given(data=st.data())
def test_camera_file(base, data):
    with tempfile.TemporaryDirectory(dir=base) as d:
        path = Path(d) / "camera.yaml"
        path.write_bytes(data.draw(corrupted((ROOT / "models" / "cameras" / "default.yaml").read_bytes(), kind="yaml")))
        try:
            cam = load_camera(path)
        except InputError as exc:
            refused(exc, path)
            return
        uc = cam.unified()
        assert 0 < cam.b < cam.c and cam.r_min_px < cam.r_max_px < uc.gamma / uc.xi
        if cam.width is not None:  # every annulus pixel (cx + r cos a, cy + r sin a) indexes the image
            a = np.linspace(-np.pi, np.pi, 3601)
            u, v = cam.cx + cam.r_max_px * np.cos(a), cam.cy + cam.r_max_px * np.sin(a)
            assert u.min() >= 0 and v.min() >= 0 and u.max() <= cam.width - 1 and v.max() <= cam.height - 1


INTERACTION_TARGETS = {"interaction.yaml": "yaml", "events.csv": "csv", "people.csv": "csv", "labels.csv": "csv"}


@fuzz(40)
@given(data=st.data())
def test_interaction_directory(base, interaction_dir, data):
    target = data.draw(st.sampled_from(sorted(INTERACTION_TARGETS)))
    with tempfile.TemporaryDirectory(dir=base) as d:
        root = Path(d) / "run"
        shutil.copytree(interaction_dir, root)
        path = root / target
        path.write_bytes(data.draw(corrupted(path.read_bytes(), kind=INTERACTION_TARGETS[target])))
        try:
            run = read_interaction(root)
        except InputError as exc:
            refused(exc, root)
            return
        assert run.meta.duration_s > 0 and run.meta.step_s > 0 and np.all(np.diff(run.events.t) >= 0)
        assert np.all(np.isfinite(run.events.t))


@fuzz(25)
@given(data=st.data())
def test_detections_csv(base, data):
    with tempfile.TemporaryDirectory(dir=base) as d:
        path = Path(d) / "detections.csv"
        path.write_bytes(data.draw(corrupted(DETECTIONS.encode(), kind="csv")))
        try:
            det = read_detections(path)
        except InputError as exc:
            refused(exc, path)
            return
        assert np.all(np.isfinite(det.t)) and np.all((det.score >= 0) & (det.score <= 1)) and np.all(det.frame >= 0)


@fuzz(25)
@given(data=st.data())
def test_experiment_config(base, data):
    with tempfile.TemporaryDirectory(dir=base) as d:
        path = Path(d) / "exp.yaml"
        path.write_bytes(data.draw(corrupted(EXPERIMENT.encode(), kind="yaml")))
        try:
            exp = load_experiment(path)
        except InputError as exc:
            refused(exc, path)
            return
        assert exp.name and len(exp.seeds) >= 1


@fuzz(25)
@given(data=st.data())
def test_board_points(base, board_csv, data):
    with tempfile.TemporaryDirectory(dir=base) as d:
        path = Path(d) / "board.csv"
        path.write_bytes(data.draw(corrupted(board_csv.read_bytes(), kind="csv")))
        try:
            pts = read_board_points(path)
        except InputError as exc:
            refused(exc, path)
            return
        assert pts.views and all(np.all(np.isfinite(v.pixels_uv)) for v in pts.views)


# ---------------------------------------------------------------- the command line path
def _cli(args: list[str]) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        status = main(args)
    return status, err.getvalue()


@fuzz(15)
@given(data=st.data())
def test_evaluate_and_run_refuse_in_one_line_naming_the_file(base, sequence_dir, data):
    which = data.draw(st.sampled_from(["evaluate", "run"]))
    with tempfile.TemporaryDirectory(dir=base) as d:
        if which == "evaluate":
            path = Path(d) / "detections.csv"
            path.write_bytes(data.draw(corrupted(DETECTIONS.encode(), kind="csv")))
            status, err = _cli(["evaluate", str(sequence_dir), str(path)])
        else:
            path = Path(d) / "exp.yaml"
            text = data.draw(corrupted(EXPERIMENT.encode(), kind="yaml"))
            path.write_bytes(text)
            try:
                load_experiment(path)
            except InputError:
                pass
            else:
                return  # a legitimate config would start a real run: covered by tests/experiments
            status, err = _cli(["run", str(path), "--results", str(Path(d) / "results")])
        assert status in (0, 2)
        if status == 2:
            assert err.count("\n") == 1 and str(path) in err, err
