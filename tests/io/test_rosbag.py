"""ROS bags: real ROS 1 and ROS 2 bags written with rosbags from a simulated sequence, converted back.

Frames must come back exactly (raw, PNG), within JPEG tolerance, or exactly at the sampled
Bayer sites; odometry at 100 Hz on its own clock is interpolated to each image's stamp and
checked against an independent interpolation (np.interp over the unwrapped yaw) and against
the analytic trajectory it was sampled from.
"""

from __future__ import annotations

import csv
import sys
from types import SimpleNamespace

import cv2
import numpy as np
import pytest

pytest.importorskip("rosbags")

from probdet.cli import main  # noqa: E402
from probdet.errors import InputError  # noqa: E402
from probdet.geometry import wrap_angle_rad  # noqa: E402
from probdet.io.camera_file import save_camera  # noqa: E402
from probdet.io.open_input import DEFAULT_FREE_SPACE  # noqa: E402
from probdet.io.rosbag import BagSource, image_from_ros, list_topics, write_bag, yaw_from_quaternion  # noqa: E402
from probdet.io.sequence import read_sequence  # noqa: E402
from probdet.sim.scenarios import SCENARIOS  # noqa: E402

T0_NS = 1_700_000_000 * 10**9  # an epoch-sized origin, as real bags have


def trajectory(t_s: np.ndarray) -> np.ndarray:
    """Analytic odometry (x, y, yaw): yaw crosses +pi at t = 0.161 s."""
    return np.column_stack([0.1 + 0.3 * t_s, 0.05 * np.sin(3.0 * t_s), wrap_angle_rad(2.9 + 1.5 * t_s)])


@pytest.fixture(scope="module")
def sim(tmp_path_factory):
    base = tmp_path_factory.mktemp("bags")
    seq = read_sequence(SCENARIOS["static_drive"](0, base / "sim", duration_s=1.0))
    camera_path = base / "camera.yaml"
    save_camera(seq.camera, camera_path)
    images = [seq.image(i) for i in range(len(seq))]
    t_img = np.asarray(seq.odometry.t, dtype=float)
    stamps = T0_NS + np.round(t_img * 1e9).astype(np.int64)
    # odometry at 100 Hz from just before image 2 to just after image n-3: 2 + 2 frames dropped
    t_odo = np.arange(t_img[2] - 0.004, t_img[-3] + 0.004, 0.01)
    odo_stamps = T0_NS + np.round(t_odo * 1e9).astype(np.int64)
    t_odo = (odo_stamps - T0_NS) / 1e9
    return SimpleNamespace(
        base=base,
        seq=seq,
        camera_path=camera_path,
        images=images,
        t_img=t_img,
        stamps=stamps,
        t_odo=t_odo,
        odo_stamps=odo_stamps,
        odo_pose=trajectory(t_odo),
        kept=np.arange(2, len(images) - 2),
    )


def _write(sim, path, **kw):
    return write_bag(
        path,
        images=list(zip(sim.stamps, sim.images, strict=True)),
        odometry=list(zip(sim.odo_stamps, sim.odo_pose, strict=True)),
        **kw,
    )


def _convert(bag, sim, out, *extra):
    return main(
        [
            "convert",
            str(bag),
            "--image-topic",
            "/camera/image",
            "--odom-topic",
            "/odom",
            "--camera",
            str(sim.camera_path),
            "--output",
            str(out),
            *extra,
        ]
    )


CASES = [
    pytest.param(dict(ros=1, image_format="raw", encoding="bgr8"), "exact", id="ros1-raw-bgr8"),
    pytest.param(dict(ros=1, image_format="jpeg"), "jpeg", id="ros1-jpeg"),
    pytest.param(dict(ros=2, storage="sqlite3", image_format="raw", encoding="rgb8"), "exact", id="ros2-db3-raw-rgb8"),
    pytest.param(dict(ros=2, storage="mcap", image_format="png"), "exact", id="ros2-mcap-png"),
    pytest.param(dict(ros=2, storage="mcap", image_format="raw", encoding="mono8"), "mono", id="ros2-mcap-mono8"),
    pytest.param(dict(ros=1, image_format="raw", encoding="bayer_rggb8"), "bayer", id="ros1-bayer"),
]


@pytest.mark.parametrize("kw, compare", CASES)
def test_bag_round_trip(sim, tmp_path, capsys, kw, compare):
    bag = _write(sim, tmp_path / ("run.bag" if kw["ros"] == 1 else "run"), **kw)
    out = tmp_path / "seq"
    assert _convert(bag, sim, out) == 0
    assert "26 frames, 4 dropped (2 before the first odometry sample, 2 after" in capsys.readouterr().out
    seq = read_sequence(out)
    assert len(seq) == len(sim.kept) and seq.camera == sim.seq.camera
    assert seq.free_space == DEFAULT_FREE_SPACE
    # times: seconds from the first image of the topic (kept or not)
    np.testing.assert_allclose(seq.odometry.t, sim.t_img[sim.kept] - sim.t_img[0], atol=1e-6)
    for i, k in enumerate(sim.kept):
        got, want = seq.image(i).astype(int), sim.images[k].astype(int)
        if compare == "exact":
            np.testing.assert_array_equal(got, want)
        elif compare == "jpeg":
            mse = np.mean((got - want) ** 2)
            assert 10 * np.log10(255.0**2 / mse) > 32.0  # quality 95
            assert np.mean(np.abs(got - want)) < 3.0
        elif compare == "mono":
            grey = cv2.cvtColor(sim.images[k], cv2.COLOR_BGR2GRAY).astype(int)
            np.testing.assert_array_equal(got, np.repeat(grey[:, :, None], 3, axis=2))
        else:  # Bayer RGGB: each site keeps the colour it sampled (interior; borders extrapolate)
            for (dv, du), c in (((0, 0), 2), ((0, 1), 1), ((1, 0), 1), ((1, 1), 0)):
                np.testing.assert_array_equal(got[dv::2, du::2, c][1:-1, 1:-1], want[dv::2, du::2, c][1:-1, 1:-1])


def test_interpolated_odometry(sim, tmp_path):
    bag = _write(sim, tmp_path / "run.bag")
    src = BagSource(
        bag, image_topic="/camera/image", odom_topic="/odom", camera=sim.seq.camera, free_space=DEFAULT_FREE_SPACE
    )
    got = np.array([pose for _, _, _, pose in src.frames()])
    t_q = sim.t_img[sim.kept]
    # independent: np.interp per coordinate, yaw interpolated unwrapped, then wrapped
    want = np.column_stack(
        [
            np.interp(t_q, sim.t_odo, sim.odo_pose[:, 0]),
            np.interp(t_q, sim.t_odo, sim.odo_pose[:, 1]),
            wrap_angle_rad(np.interp(t_q, sim.t_odo, np.unwrap(sim.odo_pose[:, 2]))),
        ]
    )
    np.testing.assert_allclose(got[:, :2], want[:, :2], atol=1e-12)
    np.testing.assert_allclose(wrap_angle_rad(got[:, 2] - want[:, 2]), 0.0, atol=1e-9)
    # and the analytic trajectory: x, yaw linear in t (exact); y within h^2/8 max|y''| = 5.7e-6 m
    truth = trajectory(t_q)
    np.testing.assert_allclose(got[:, 0], truth[:, 0], atol=1e-9)
    np.testing.assert_allclose(wrap_angle_rad(got[:, 2] - truth[:, 2]), 0.0, atol=1e-9)
    assert np.max(np.abs(got[:, 1] - truth[:, 1])) < 5.7e-6
    assert np.any(np.abs(truth[:, 2]) > 3.0)  # the yaw really crossed +-pi
    assert src.counts.before == 2 and src.counts.after == 2 and src.counts.kept == len(sim.kept)


def test_odometry_gap_drops_frames(sim, tmp_path):
    keep = (sim.t_odo < 0.3) | (sim.t_odo > 0.85)  # a 0.55 s hole, over the 0.5 s default
    bag = write_bag(
        tmp_path / "gap.bag",
        images=list(zip(sim.stamps, sim.images, strict=True)),
        odometry=list(zip(sim.odo_stamps[keep], sim.odo_pose[keep], strict=True)),
    )
    src = BagSource(
        bag, image_topic="/camera/image", odom_topic="/odom", camera=sim.seq.camera, free_space=DEFAULT_FREE_SPACE
    )
    t = np.array([t for _, t, _, _ in src.frames()]) + sim.t_img[0]
    t_odo_kept = sim.t_odo[keep]
    lo, hi = t_odo_kept[t_odo_kept < 0.3][-1], t_odo_kept[t_odo_kept > 0.85][0]
    in_gap = (sim.t_img > lo) & (sim.t_img < hi)
    assert src.counts.gap == int(in_gap.sum()) > 10
    assert not np.any((t > lo) & (t < hi))
    wide = BagSource(
        bag,
        image_topic="/camera/image",
        odom_topic="/odom",
        camera=sim.seq.camera,
        free_space=DEFAULT_FREE_SPACE,
        max_gap_s=0.6,
    )
    assert sum(1 for _ in wide.frames()) == len(sim.kept) and wide.counts.gap == 0


def test_list_topics_and_cli(sim, tmp_path, capsys):
    bag = _write(sim, tmp_path / "run", ros=2, storage="mcap", image_format="jpeg")
    topics = list_topics(bag)
    assert [(t.topic, t.msgtype, t.count) for t in topics] == [
        ("/camera/image", "sensor_msgs/msg/CompressedImage", len(sim.images)),
        ("/odom", "nav_msgs/msg/Odometry", len(sim.t_odo)),
    ]
    assert main(["convert", str(bag), "--list-topics"]) == 0
    out = capsys.readouterr().out
    assert "/camera/image" in out and "CompressedImage" in out and str(len(sim.t_odo)) in out
    # a .mcap file inside the bag directory opens the bag
    assert list_topics(next(bag.glob("*.mcap")))[0].count == len(sim.images)


def test_detect_reads_a_bag_like_its_conversion(sim, tmp_path, capsys):
    bag = _write(sim, tmp_path / "run.bag")
    assert _convert(bag, sim, tmp_path / "seq") == 0
    common = ["--method", "paper", "--progress", "off"]
    assert main(["detect", str(tmp_path / "seq"), "--output", str(tmp_path / "a.csv"), *common]) == 0
    assert (
        main(
            [
                "detect",
                str(bag),
                "--image-topic",
                "/camera/image",
                "--odom-topic",
                "/odom",
                "--camera",
                str(sim.camera_path),
                "--output",
                str(tmp_path / "b.csv"),
                *common,
            ]
        )
        == 0
    )
    assert "26 frames (4 dropped without odometry)" in capsys.readouterr().out

    def rows(p):
        with open(p) as fh:
            return [[float(v) for v in r] for r in list(csv.reader(fh))[1:]]

    a, b = rows(tmp_path / "a.csv"), rows(tmp_path / "b.csv")
    assert len(a) == len(b)
    if a:  # the file's rounding of the poses (1e-6 m) must not change a detection
        np.testing.assert_allclose(np.array(a), np.array(b), atol=2e-3)


# ---------------------------------------------------------------- refused bags
def _raw_bag(path, stamps_ns, record_ns=None, *, images=None, odom_stamps=None, odom_pose=None):
    """A ROS 1 bag written message by message with rosbags (header stamps may differ from record time)."""
    from rosbags.rosbag1 import Writer
    from rosbags.typesys import Stores, get_typestore

    ts = get_typestore(Stores.ROS1_NOETIC)
    T = ts.types
    record_ns = stamps_ns if record_ns is None else record_ns
    img = np.zeros((48, 64, 3), np.uint8) if images is None else None

    def header(ns):
        return T["std_msgs/msg/Header"](
            seq=0, stamp=T["builtin_interfaces/msg/Time"](sec=int(ns) // 10**9, nanosec=int(ns) % 10**9), frame_id="c"
        )

    with Writer(path) as w:
        ci = w.add_connection("/camera/image", "sensor_msgs/msg/Image", typestore=ts)
        co = w.add_connection("/odom", "nav_msgs/msg/Odometry", typestore=ts)
        G = "geometry_msgs/msg/"
        zero = T[G + "Vector3"](x=0.0, y=0.0, z=0.0)
        o_st = (
            odom_stamps
            if odom_stamps is not None
            else list(range(min(stamps_ns) - 10**8, max(stamps_ns) + 2 * 10**8, 10**8))
        )
        o_ps = odom_pose if odom_pose is not None else [(0.0, 0.0, 0.0)] * len(o_st)
        for ns, (x, y, yaw) in zip(o_st, o_ps, strict=True):
            pose = T[G + "Pose"](
                position=T[G + "Point"](x=x, y=y, z=0.0),
                orientation=T[G + "Quaternion"](x=0.0, y=0.0, z=np.sin(yaw / 2), w=np.cos(yaw / 2)),
            )
            msg = T["nav_msgs/msg/Odometry"](
                header=header(ns),
                child_frame_id="b",
                pose=T[G + "PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
                twist=T[G + "TwistWithCovariance"](
                    twist=T[G + "Twist"](linear=zero, angular=zero), covariance=np.zeros(36)
                ),
            )
            w.write(co, max(int(ns), 1), ts.serialize_ros1(msg, "nav_msgs/msg/Odometry"))
        for k, (ns, rec) in enumerate(zip(stamps_ns, record_ns, strict=True)):
            im = img if images is None else images[k]
            msg = T["sensor_msgs/msg/Image"](
                header=header(ns),
                height=im.shape[0],
                width=im.shape[1],
                encoding="bgr8",
                is_bigendian=0,
                step=im.shape[1] * 3,
                data=im.reshape(-1),
            )
            w.write(ci, int(rec), ts.serialize_ros1(msg, "sensor_msgs/msg/Image"))
    return path


SMALL_CAM = dict(b=0.0234, c=0.0365, f=60.0, Z=-1.0, cx=32.0, cy=24.0, r_min_px=3.0, r_max_px=20.0)


def _small_source(path, **kw):
    from probdet.camera import HyperbolicMirror

    return BagSource(
        path,
        image_topic="/camera/image",
        odom_topic="/odom",
        camera=HyperbolicMirror(**SMALL_CAM),
        free_space=DEFAULT_FREE_SPACE,
        **kw,
    )


@pytest.mark.parametrize(
    "stamps, expect",
    [
        ([1, 3, 2, 4], "message 3: time stamp 2.000000000 s goes backwards"),
        ([1, 2, 2, 4], "message 3: time stamp 2.000000000 s repeats"),
    ],
)
def test_images_out_of_order_refused(tmp_path, stamps, expect):
    ns = [s * 10**9 for s in stamps]
    bag = _raw_bag(tmp_path / "b.bag", ns, record_ns=[(k + 1) * 10**9 for k in range(len(ns))])
    with pytest.raises(InputError, match=expect) as info:
        list(_small_source(bag).frames())
    assert "b.bag" in str(info.value) and "topic '/camera/image'" in str(info.value)


def test_odometry_repeated_or_nan_refused(tmp_path):
    bag = _raw_bag(
        tmp_path / "r.bag", [2 * 10**9, 3 * 10**9], odom_stamps=[10**9, 10**9, 4 * 10**9], odom_pose=[(0, 0, 0)] * 3
    )
    with pytest.raises(InputError, match=r"topic '/odom', message 2: time stamp .* repeats"):
        _small_source(bag)
    bag = _raw_bag(
        tmp_path / "n.bag",
        [2 * 10**9, 3 * 10**9],
        odom_stamps=[10**9, 4 * 10**9],
        odom_pose=[(0, 0, 0), (np.nan, 0, 0)],
    )
    with pytest.raises(InputError, match=r"message 2, field 'pose.pose': .*non-finite"):
        _small_source(bag)


def test_zero_header_stamps_need_bag_time(tmp_path):
    rec = [1 * 10**9 + k * 10**8 for k in range(3)]
    bag = _raw_bag(tmp_path / "z.bag", [0, 0, 0], record_ns=rec, odom_stamps=[9 * 10**8, 13 * 10**8])
    with pytest.raises(InputError, match="header stamp is zero.*--time-source bag"):
        _small_source(bag)
    frames = list(_small_source(bag, time_source="bag").frames())
    np.testing.assert_allclose([t for _, t, _, _ in frames], [0.0, 0.1, 0.2], atol=1e-12)


def test_frames_of_differing_sizes_refused_and_nothing_written(tmp_path, capsys):
    from probdet.camera import HyperbolicMirror
    from probdet.io.camera_file import save_camera

    imgs = [np.zeros((48, 64, 3), np.uint8)] * 3 + [np.zeros((40, 64, 3), np.uint8)]
    bag = _raw_bag(tmp_path / "s.bag", [(k + 1) * 10**9 for k in range(4)], images=imgs)
    save_camera(HyperbolicMirror(**SMALL_CAM), tmp_path / "cam.yaml")
    out = tmp_path / "out"
    code = main(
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
        ]
    )
    err = capsys.readouterr().err.strip()
    assert code == 2 and len(err.splitlines()) == 1
    assert "message 4: frame is 64x40, the first frame is 64x48" in err
    assert not out.exists() and not (tmp_path / "out.partial").exists()


def test_image_decoding_refusals():
    def msg(**kw):
        base = dict(height=2, width=2, encoding="bgr8", step=6, data=bytes(12))
        return SimpleNamespace(**{**base, **kw})

    assert image_from_ros(msg()).shape == (2, 2, 3)
    for kw, expect in [
        (dict(encoding="mono16", step=4, data=bytes(8)), "not supported"),
        (dict(data=bytes(11)), "11 bytes, expected step x height = 12"),
        (dict(step=5, data=bytes(10)), "shorter than width"),
        (dict(width=0, step=0, data=b""), "empty"),
    ]:
        with pytest.raises(InputError, match=expect):
            image_from_ros(msg(**kw), source="x.bag", where="topic '/c', message 1")
    # padded rows (step > width * 3) are cropped, not misread
    padded = np.arange(2 * 8, dtype=np.uint8).reshape(2, 8)
    out = image_from_ros(msg(step=8, data=padded.tobytes()))
    np.testing.assert_array_equal(out.reshape(2, 6), padded[:, :6])


def test_yaw_from_quaternion_independent():
    rng = np.random.default_rng(808)
    yaw = rng.uniform(-np.pi, np.pi, 50)
    scale = rng.uniform(0.5, 2.0, 50)[:, None]  # unnormalised quaternions are normalised
    q = np.column_stack([np.zeros(50), np.zeros(50), np.sin(yaw / 2), np.cos(yaw / 2)]) * scale
    np.testing.assert_allclose(wrap_angle_rad(yaw_from_quaternion(q) - yaw), 0.0, atol=1e-12)
    # with roll and pitch, the yaw of the Z-Y-X Euler decomposition (rotation matrix atan2(R10, R00))
    from scipy.spatial.transform import Rotation

    r = Rotation.from_euler("ZYX", np.column_stack([yaw, rng.uniform(-0.2, 0.2, (50, 2))]))
    m = r.as_matrix()
    np.testing.assert_allclose(yaw_from_quaternion(r.as_quat()), np.arctan2(m[:, 1, 0], m[:, 0, 0]), atol=1e-12)


def test_missing_rosbags_is_one_line(tmp_path, monkeypatch, capsys):
    bag = tmp_path / "x.bag"
    bag.write_bytes(b"#ROSBAG V2.0\n")
    monkeypatch.setitem(sys.modules, "rosbags.highlevel", None)
    assert main(["convert", str(bag), "--list-topics"]) == 2
    assert "needs the optional package 'rosbags'" in capsys.readouterr().err
