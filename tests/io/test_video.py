"""Videos plus odometry CSV: round trip of a simulated sequence through a lossless and an MJPG video."""

from __future__ import annotations

import os
import subprocess
import sys
from types import SimpleNamespace

import cv2
import numpy as np
import pytest

from probdet.cli import main
from probdet.detectors.run_on_source import run_sequence
from probdet.errors import InputError
from probdet.geometry import wrap_angle_rad
from probdet.io.camera_file import save_camera
from probdet.io.open_input import DEFAULT_FREE_SPACE, open_source
from probdet.io.sequence import read_sequence
from probdet.io.tables import write_csv_rows
from probdet.io.video import VideoSource, read_video_odometry
from probdet.sim.scenarios import SCENARIOS


def _write_video(path, images, fps, fourcc):
    h, w = images[0].shape[:2]
    vw = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*fourcc), fps, (w, h))
    if not vw.isOpened():
        pytest.skip(f"OpenCV cannot write {fourcc} here")
    for img in images:
        vw.write(img)
    vw.release()
    return path


def _odometry(path, t, pose):
    write_csv_rows(
        path,
        ["t", "x", "y", "theta"],
        ([float(a), float(b), float(c), float(d)] for a, (b, c, d) in zip(t, pose, strict=True)),
    )
    return path


def trajectory(t_s):
    return np.column_stack([0.2 * t_s, -0.1 * t_s**2, wrap_angle_rad(-3.0 - 0.8 * t_s)])


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    base = tmp_path_factory.mktemp("video")
    seq = read_sequence(SCENARIOS["static_drive"](0, base / "sim", duration_s=1.0))
    images = [seq.image(i) for i in range(len(seq))]
    save_camera(seq.camera, base / "camera.yaml")
    n = len(images)
    t_video = np.arange(n) / seq.fps
    # odometry at 50 Hz from frame 1 to frame n-2 (frame 0 and the last one dropped)
    t_odo = np.round(np.linspace(t_video[1] - 0.003, t_video[-2] + 0.003, 50), 6)
    odo = _odometry(base / "odom.csv", t_odo, trajectory(t_odo))
    t_odo, pose = read_video_odometry(odo)  # the values as the file holds them
    return SimpleNamespace(
        base=base,
        seq=seq,
        images=images,
        camera=base / "camera.yaml",
        odo=odo,
        t_video=t_video,
        t_odo=t_odo,
        odo_pose=pose,
        kept=np.arange(1, n - 1),
    )


def _convert(video, sim, out, *extra):
    return main(
        ["convert", str(video), "--odometry", str(sim.odo), "--camera", str(sim.camera), "--output", str(out), *extra]
    )


@pytest.mark.parametrize("fourcc, ext, lossless", [("FFV1", ".mkv", True), ("MJPG", ".avi", False)])
def test_video_round_trip(sim, tmp_path, capsys, fourcc, ext, lossless):
    video = _write_video(tmp_path / f"walk{ext}", sim.images, sim.seq.fps, fourcc)
    out = tmp_path / "seq"
    assert _convert(video, sim, out) == 0
    assert "28 frames, 2 dropped (1 before the first odometry sample, 1 after" in capsys.readouterr().out
    seq = read_sequence(out)
    assert len(seq) == len(sim.kept) and seq.name == "walk" and seq.fps == sim.seq.fps
    assert seq.free_space == DEFAULT_FREE_SPACE
    np.testing.assert_allclose(seq.odometry.t, sim.t_video[sim.kept], atol=1e-6)  # the video's clock
    for i, k in enumerate(sim.kept):
        got, want = seq.image(i).astype(int), sim.images[k].astype(int)
        if lossless:
            np.testing.assert_array_equal(got, want)
        else:
            psnr = 10 * np.log10(255.0**2 / np.mean((got - want) ** 2))
            assert psnr > 28.0 and np.mean(np.abs(got - want)) < 4.0
    t_q = sim.t_video[sim.kept]
    want = np.column_stack(
        [
            np.interp(t_q, sim.t_odo, sim.odo_pose[:, 0]),
            np.interp(t_q, sim.t_odo, sim.odo_pose[:, 1]),
            wrap_angle_rad(np.interp(t_q, sim.t_odo, np.unwrap(sim.odo_pose[:, 2]))),
        ]
    )
    got = seq.odometry.pose
    np.testing.assert_allclose(got[:, :2], want[:, :2], atol=2e-6)  # the CSV's 6 decimals
    np.testing.assert_allclose(wrap_angle_rad(got[:, 2] - want[:, 2]), 0.0, atol=2e-8)
    # y = -0.1 t^2 interpolated linearly over h = 0.0193 s: error <= h^2/8 |y''| = 9.3e-6 m
    assert np.max(np.abs(got[:, 1] - trajectory(t_q)[:, 1])) < 9.5e-6


def test_detect_reads_a_video_like_the_sequence(sim, tmp_path, capsys):
    """The simulated frames as a lossless video with the simulator's odometry: the same detector state."""
    video = _write_video(tmp_path / "walk.mkv", sim.images, sim.seq.fps, "FFV1")
    odo = _odometry(tmp_path / "true.csv", sim.seq.odometry.t, sim.seq.odometry.pose)
    assert (
        main(
            [
                "detect",
                str(video),
                "--odometry",
                str(odo),
                "--camera",
                str(sim.camera),
                "--method",
                "paper",
                "--output",
                str(tmp_path / "video.csv"),
                "--progress",
                "off",
            ]
        )
        == 0
    )
    assert f"{len(sim.images)} frames (0 dropped without odometry)" in capsys.readouterr().out
    assert (tmp_path / "video.csv").read_text().startswith("frame,t,bearing_deg")

    def states(source):
        out = []
        run_sequence(
            source,
            "paper",
            on_frame=lambda f, d, det: out.append((f.t, f.pose, det.last.label.copy(), det.last.error_m.copy())),
        )
        return out

    a = states(open_source(video, odometry=odo, camera=sim.seq.camera))
    b = states(sim.seq)
    assert len(a) == len(b) == len(sim.images)
    for (ta, pa, la, ea), (tb, pb, lb, eb) in zip(a, b, strict=True):
        assert abs(ta - tb) < 1e-6 and np.allclose(pa, pb, atol=1e-6)
        np.testing.assert_array_equal(la, lb)
        np.testing.assert_allclose(ea, eb, atol=1e-5)
    assert sum(int((la >= 0).sum()) for _, _, la, _ in a) > 10 * len(a)  # points were really classified


def test_detect_overlays_from_a_video(sim, tmp_path, capsys):
    video = _write_video(tmp_path / "walk.mkv", sim.images[:8], sim.seq.fps, "FFV1")
    overlay = tmp_path / "overlay"
    overlay.mkdir()
    (overlay / "keep.txt").write_text("not ours")
    argv = [
        "detect",
        str(video),
        "--odometry",
        str(sim.odo),
        "--camera",
        str(sim.camera),
        "--output",
        str(tmp_path / "det.csv"),
        "--overlay",
        str(overlay),
        "--mp4",
        "--progress",
        "off",
    ]
    assert main(argv) == 2  # a directory probdet did not write: refused without --force
    assert "not written by probdet detect" in capsys.readouterr().err
    assert sorted(p.name for p in overlay.iterdir()) == ["keep.txt"] and not (tmp_path / "det.csv").exists()
    assert main([*argv, "--force"]) == 0
    pngs = sorted(p.name for p in overlay.glob("*.png"))
    assert pngs == [f"{i:06d}.png" for i in range(7)]  # frames 1..7 kept, numbered from 0
    cap = cv2.VideoCapture(str(overlay / "overlay.mp4"))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 7
    cap.release()
    assert (overlay / "keep.txt").exists() and not (tmp_path / "overlay.partial").exists()


def test_fps_override_sets_frame_times(sim, tmp_path):
    video = _write_video(tmp_path / "walk.mkv", sim.images[:10], sim.seq.fps, "FFV1")
    t = np.arange(0.0, 1.5, 0.05)
    odo = _odometry(tmp_path / "o.csv", t, np.zeros((t.size, 3)))
    src = VideoSource(video, odometry=odo, camera=sim.seq.camera, free_space=DEFAULT_FREE_SPACE, fps=10.0)
    times = [t for _, t, _, _ in src.frames()]
    np.testing.assert_allclose(times, np.arange(10) / 10.0, atol=1e-12)


def test_frames_closer_than_the_written_precision_are_refused(sim, tmp_path, capsys):
    video = _write_video(tmp_path / "walk.mkv", sim.images[:5], sim.seq.fps, "FFV1")
    t = np.arange(0.0, 1.5, 0.05)
    odo = _odometry(tmp_path / "o.csv", t, np.zeros((t.size, 3)))
    out = tmp_path / "seq"
    argv = ["convert", str(video), "--odometry", str(odo), "--camera", str(sim.camera), "--output", str(out)]
    # 2 MHz: frames 0.5 us apart, which odometry.csv's microseconds would write as one time
    expect = f"{video}: frame 1: time 5e-07 s is within a microsecond"
    _one_line_refusal(capsys, [*argv, "--fps", "2000000"], out, expect)


def _one_line_refusal(capsys, argv, out, expect):
    code = main(argv)
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert len(err.splitlines()) == 1 and "Traceback" not in err
    assert expect in err, err
    assert not out.exists() and not out.with_name(out.name + ".partial").exists()


def test_truncated_video_refused(sim, tmp_path, capsys):
    video = _write_video(tmp_path / "walk.avi", sim.images, sim.seq.fps, "FFV1")
    data = video.read_bytes()
    video.write_bytes(data[: int(len(data) * 0.8)])
    out = tmp_path / "seq"
    _one_line_refusal(
        capsys,
        ["convert", str(video), "--odometry", str(sim.odo), "--camera", str(sim.camera), "--output", str(out)],
        out,
        "truncated",
    )


@pytest.mark.parametrize(
    "text, expect",
    [
        ("t,x,y,theta,z\n0,0,0,0,0\n1,0,0,0,0\n", "unknown column(s) z"),
        ("t,x,y\n0,0,0\n1,0,0\n", "missing column(s) theta"),
        ("t,x,y,theta\n0,0,0,0\n1,nan,0,0\n", "row 3, column 'x': non-finite"),
        ("t,x,y,theta\n0,0,0,0\n1,0,0,inf\n", "row 3, column 'theta': non-finite"),
        ("t,x,y,theta\n0,0,0,0\n0.5,0,0,0\n0.4,0,0,0\n", "row 4, column 't': time goes backwards"),
        ("t,x,y,theta\n0,0,0,0\n0,0,0,0\n", "row 3, column 't': time repeats"),
        ("t,x,y,theta\n0,0,0,0\n1,0,abc,0\n", "expected a number, got 'abc'"),
        ("", "empty file"),
        ("t,x,y,theta\n0,0,0,0\n", "at least 2"),
    ],
)
def test_bad_odometry_csv_refused(sim, tmp_path, capsys, text, expect):
    video = _write_video(tmp_path / "walk.mkv", sim.images[:5], sim.seq.fps, "FFV1")
    odo = tmp_path / "odom.csv"
    odo.write_text(text)
    out = tmp_path / "seq"
    _one_line_refusal(
        capsys,
        ["convert", str(video), "--odometry", str(odo), "--camera", str(sim.camera), "--output", str(out)],
        out,
        expect,
    )


@pytest.mark.parametrize(
    "make, expect",
    [
        (lambda p: p.write_bytes(b""), "empty file"),
        (lambda p: p.write_bytes(b"RIFF" + bytes(200)), "cannot open the video"),
        (lambda p: None, "video file not found"),
        (lambda p: p.mkdir(), "is not a bag or a video"),
    ],
)
def test_unreadable_videos_refused(sim, tmp_path, capsys, make, expect):
    video = tmp_path / "walk.avi"
    make(video)
    out = tmp_path / "seq"
    _one_line_refusal(
        capsys,
        ["convert", str(video), "--odometry", str(sim.odo), "--camera", str(sim.camera), "--output", str(out)],
        out,
        expect,
    )


def test_odometry_outside_the_video_refused(sim, tmp_path):
    video = _write_video(tmp_path / "walk.mkv", sim.images[:5], sim.seq.fps, "FFV1")
    odo = _odometry(tmp_path / "late.csv", np.array([10.0, 11.0]), np.zeros((2, 3)))
    src = VideoSource(video, odometry=odo, camera=sim.seq.camera, free_space=DEFAULT_FREE_SPACE)
    with pytest.raises(InputError, match=r"late.csv: no frame has odometry on both sides"):
        list(src.frames())


def test_video_of_the_wrong_size_for_the_camera(sim, tmp_path):
    small = [cv2.resize(img, (160, 120)) for img in sim.images[:3]]
    video = _write_video(tmp_path / "small.mkv", small, sim.seq.fps, "FFV1")
    src = VideoSource(video, odometry=sim.odo, camera=sim.seq.camera, free_space=DEFAULT_FREE_SPACE, fps=10.0)
    with pytest.raises(InputError, match="frames are 160x120 but the camera file says 320x240"):
        list(src.frames())


def test_a_corrupt_video_gives_one_line_and_no_ffmpeg_chatter(sim, tmp_path):
    """FFmpeg writes its own complaint ("moov atom not found") to the process's stderr, below Python:
    in a fresh process the refusal is still the one line."""
    video = tmp_path / "walk.mp4"
    video.write_bytes(b"not a video at all")
    argv = ["convert", str(video), "--odometry", str(sim.odo), "--camera", str(sim.camera), "--output",
            str(tmp_path / "seq")]  # fmt: skip
    env = {k: v for k, v in os.environ.items() if k != "OPENCV_FFMPEG_LOGLEVEL"}
    run = subprocess.run(
        [sys.executable, "-c", f"from probdet.cli import main; raise SystemExit(main({argv!r}))"],
        capture_output=True, text=True, env=env, timeout=120,
    )  # fmt: skip
    assert run.returncode == 2
    assert run.stderr.splitlines() == [f"probdet convert: error: {video}: cannot open the video (corrupt, "
                                       "truncated or an unknown codec)"]  # fmt: skip
    assert not (tmp_path / "seq").exists()
