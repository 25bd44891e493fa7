"""docs/streaming.md: its runnable loop runs; the ROS 2 node (needs rclpy) only compiles, it is not run."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

DOC = Path(__file__).resolve().parents[2] / "docs" / "streaming.md"


def _blocks(info: str) -> list[str]:
    text = DOC.read_text(encoding="utf-8")
    return re.findall(rf"^```{re.escape(info)}\n(.*?)^```", text, flags=re.S | re.M)


def test_streaming_loop_runs():
    blocks = _blocks("python")
    assert len(blocks) == 1 and "StreamingDetector" in blocks[0] and "OdometryBuffer" in blocks[0]
    namespace: dict[str, object] = {}
    try:
        exec(compile(blocks[0], f"{DOC.name}[loop]", "exec"), namespace)  # noqa: S102
    except Exception as exc:
        pytest.fail(f"docs/streaming.md loop failed: {type(exc).__name__}: {exc}")
    assert namespace["processed"] == 28 and namespace["dropped"] == 1


def test_ros2_node_compiles_and_uses_existing_names():
    (node,) = _blocks("python ros2-node")
    code = compile(node, f"{DOC.name}[ros2-node]", "exec")  # syntax only: rclpy is not a dependency
    assert "rclpy" in code.co_names
    import probdet.io.rosbag as rosbag
    import probdet.stream as stream

    for name in ("image_from_ros", "pose_from_odometry", "yaw_from_quaternion"):
        assert f"{name}" in node and hasattr(rosbag, name)
    for name in ("OdometryBuffer", "StreamingDetector"):
        assert hasattr(stream, name)
