"""Sequence directories: round trip, and every bad input refused with one line and exit status 2."""

import shutil

import cv2
import numpy as np
import pytest

from probdet.cli import main
from probdet.floor import FreeSpace
from probdet.io.sequence import read_sequence, write_sequence


@pytest.fixture
def seq_dir(tmp_path, camera):
    rng = np.random.default_rng(11)
    n = 5
    images = [rng.integers(0, 255, (240, 320, 3), dtype=np.uint8) for _ in range(n)]
    t = np.arange(n) / 30.0
    pose = np.column_stack([0.01 * np.arange(n), np.zeros(n), np.zeros(n)])
    gt = [dict(frame=i, object_id="p1", kind="person", moving=1, x=2.0, y=0.5, radius=0.2) for i in range(n)]
    return write_sequence(
        tmp_path / "seq",
        name="tiny",
        fps=30,
        camera=camera,
        free_space=FreeSpace((-0.5, 0.5), (-1.0, 1.0)),
        images=images,
        t=t,
        pose=pose,
        groundtruth=gt,
    )


def test_round_trip(seq_dir, camera):
    seq = read_sequence(seq_dir)
    assert len(seq) == 5 and seq.width == 320 and seq.height == 240 and seq.name == "tiny"
    assert seq.camera == camera
    np.testing.assert_allclose(seq.odometry.t, np.arange(5) / 30.0, atol=1e-6)
    assert seq.groundtruth.moving.all() and list(seq.groundtruth.kind) == ["person"] * 5
    assert seq.image(2).shape == (240, 320, 3)
    assert not (seq_dir.parent / "seq.partial").exists()


def _detect(seq_dir, tmp_path, capsys):
    out = tmp_path / "det.csv"
    code = main(["detect", str(seq_dir), "--method", "paper", "--output", str(out), "--progress", "off"])
    err = capsys.readouterr().err.strip()
    return code, err, out


def _replace_line(path, old, new):
    path.write_text(path.read_text().replace(old, new))


@pytest.mark.parametrize(
    "mutate, expect",
    [
        (lambda d: (d / "frames" / "000002.png").unlink(), "000002.png is missing"),
        (lambda d: cv2.imwrite(str(d / "frames" / "000001.png"), np.zeros((100, 100, 3), np.uint8)), "100x100"),
        (lambda d: _replace_line(d / "odometry.csv", "\n2,", "\n2,nan#"), "odometry.csv"),
        (lambda d: _replace_line(d / "odometry.csv", "0.066667", "0.01"), "time goes backwards"),
        (lambda d: _replace_line(d / "odometry.csv", "\n3,0.1,", "\n3,0.066667,"), "time repeats"),
        (lambda d: _replace_line(d / "odometry.csv", "frame,t,x,y,theta", "frame,t,x,y"), "missing column"),
        (
            lambda d: _replace_line(d / "sequence.yaml", "probdet-sequence/1", "probdet-sequence/2"),
            "unsupported version",
        ),
        (lambda d: (d / "odometry.csv").write_text(""), "empty file"),
        (lambda d: (d / "frames" / "000000.png").write_bytes(b"\x89PNG\r\n\x1a\n" + bytes(20)), "PNG"),
        (
            lambda d: (d / "frames" / "000003.png").write_bytes((d / "frames" / "000003.png").read_bytes()[:200]),
            "cannot decode",
        ),
        (lambda d: _replace_line(d / "sequence.yaml", "b: 0.0234", "b: 0.5"), "field 'c'"),
        (lambda d: shutil.rmtree(d / "frames"), "frames"),
        (lambda d: cv2.imwrite(str(d / "frames" / "000002.png"), np.zeros((240, 320), np.uint8)), "greyscale PNG"),
        (lambda d: cv2.imwrite(str(d / "frames" / "000004.png"), np.zeros((240, 320, 4), np.uint8)), "RGBA"),
        (lambda d: cv2.imwrite(str(d / "frames" / "000001.png"), np.zeros((240, 320, 3), np.uint16)), "16-bit"),
    ],
)
def test_bad_sequences_exit_2_with_one_line(seq_dir, tmp_path, capsys, mutate, expect):
    mutate(seq_dir)
    code, err, out = _detect(seq_dir, tmp_path, capsys)
    assert code == 2, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    if expect:
        assert expect in err
    assert not out.exists()  # nothing written when the input is refused


def test_missing_directory(tmp_path, capsys):
    code, err, out = _detect(tmp_path / "nope", tmp_path, capsys)
    assert code == 2 and "does not exist" in err


def _evaluate(seq_dir, tmp_path, capsys, *options):
    det = tmp_path / "det.csv"
    if not det.exists():
        code, err, det = _detect(seq_dir, tmp_path, capsys)
        assert code == 0, err
    code = main(["evaluate", str(seq_dir), str(det), *options])
    return code, capsys.readouterr().err.strip()


def test_a_ground_truth_object_twice_in_one_frame_is_refused(seq_dir, tmp_path, capsys):
    assert _evaluate(seq_dir, tmp_path, capsys)[0] == 0
    gt = seq_dir / "groundtruth.csv"
    lines = gt.read_text().splitlines()
    gt.write_text("\n".join([*lines, lines[4].replace("2.0", "3.0")]) + "\n")  # p1 again in frame 3
    code, err = _evaluate(seq_dir, tmp_path, capsys)
    assert code == 2 and len(err.splitlines()) == 1, err
    assert f"groundtruth.csv: row {len(lines) + 1}: object p1 appears twice in frame 3" in err
    # another object in the same frame is fine
    gt.write_text("\n".join([*lines, lines[4].replace("p1", "p2")]) + "\n")
    assert _evaluate(seq_dir, tmp_path, capsys)[0] == 0


@pytest.mark.parametrize(
    "option, value", [("--match-deg", v) for v in ("nan", "-5", "0", "181", "1e9")] + [("--max-range", "nan")]
)
def test_evaluate_refuses_an_impossible_window(seq_dir, tmp_path, capsys, option, value):
    code, err = _evaluate(seq_dir, tmp_path, capsys, option, value)
    assert code == 2 and len(err.splitlines()) == 1, err
    assert f"option '{option}'" in err and value.replace("1e9", "1000000000.0") in err


def test_a_palette_frame_is_colour_and_is_read(seq_dir, tmp_path, capsys):
    from PIL import Image

    path = seq_dir / "frames" / "000002.png"
    rgb = cv2.cvtColor(cv2.imread(str(path)), cv2.COLOR_BGR2RGB)
    Image.fromarray(rgb).quantize(colors=256).save(path)  # PNG colour type 3: 8-bit indices into a palette
    assert path.read_bytes()[25] == 3
    expect = cv2.imread(str(path), cv2.IMREAD_COLOR)
    np.testing.assert_array_equal(read_sequence(seq_dir).image(2), expect)
    code, err, _ = _detect(seq_dir, tmp_path, capsys)
    assert code == 0, err


@pytest.mark.parametrize(
    "method, text, expect",
    [
        ("paper", "history: 100000000000000000000000\n", "'history' must be at most 1000000"),
        ("paper", "lk: {max_iter: 100000000000}\n", "'lk.max_iter' must be at most"),
        ("paper", "lk: {max_iter: 5000}\n", "max_iter in 1 .. 1000"),
        ("paper", "floor: {n_rays: 100000}\n", "n_rays in 8 .. 7200"),
        ("paper", "lk: {min_eig: -5}\n", "min_eig >= 0"),
        ("paper", "lk: {window_px: 1001}\n", "odd integer in 3 .. 101"),
        ("probabilistic", "accel_sigma: 1.0e+300\n", "'accel_sigma' must be at most 1e+09"),
        ("previous", "background_iterations: 100000\n", "must be in 1 .. 100"),
        ("previous", "panorama_width: 100000\n", "must be in 36 .. 8192 columns"),
        ("previous", "close_px: 100000\n", "must be in 0 .. 101 px"),
    ],
)
def test_a_setting_beyond_any_use_is_refused_before_it_overflows(seq_dir, tmp_path, capsys, method, text, expect):
    cfg = tmp_path / "c.yaml"
    cfg.write_text(text)
    out = tmp_path / "det.csv"
    argv = ["detect", str(seq_dir), "--method", method, "--config", str(cfg), "--output", str(out)]
    assert main([*argv, "--progress", "off"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and f"{cfg}: " in err and expect in err, err


def test_a_history_too_short_for_dt_is_refused_not_silent(seq_dir, tmp_path, capsys):
    cfg = tmp_path / "c.yaml"
    cfg.write_text("history: 3\n")  # 3 frames at 30 fps span 0.067 s, and dt_s is 0.33 s: nothing ever compared
    out = tmp_path / "det.csv"
    argv = ["detect", str(seq_dir), "--method", "paper", "--config", str(cfg), "--output", str(out)]
    assert main([*argv, "--progress", "off"]) == 2
    err = capsys.readouterr().err.strip()
    assert (
        len(err.splitlines()) == 1
        and "frame 2: the detector's history of 3 frames spans 0.067 s at this frame rate" in err
    ), err
    assert not out.exists()


@pytest.mark.parametrize(
    "value, hint",
    [("1e-1", "a dot and a signed exponent"), ("2.5e3", "1.0e-1, 2.5e+3"), ("'0.1'", "without quotes"), ("abc", None)],
)
def test_a_number_yaml_reads_as_text_is_explained(seq_dir, tmp_path, capsys, value, hint):
    cfg = tmp_path / "c.yaml"
    cfg.write_text(f"epsilon_m: {value}\n")
    argv = ["detect", str(seq_dir), "--method", "paper", "--config", str(cfg), "--output", str(tmp_path / "d.csv")]
    assert main([*argv, "--progress", "off"]) == 2
    err = capsys.readouterr().err.strip()
    assert "parameter 'epsilon_m' must be a number" in err and (hint in err if hint else "(" not in err), err
