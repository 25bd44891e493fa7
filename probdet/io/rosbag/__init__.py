"""ROS 1 and ROS 2 bags as frame sources, read with the pure-Python ``rosbags`` library (no ROS).

Images come from a ``sensor_msgs/Image`` topic (encodings in :data:`RAW_ENCODINGS`) or a
``sensor_msgs/CompressedImage`` topic (JPEG or PNG, decoded by OpenCV); odometry from a
``nav_msgs/Odometry`` topic: x, y of ``pose.pose.position`` and the yaw of
``pose.pose.orientation``. Each image's pose is interpolated at its time stamp (paper Section
4.4.2: unsynchronised odometry hurts) by :func:`probdet.io.sources.interpolate_poses`; an image
without an odometry sample on both sides, or inside a gap between samples longer than
``max_gap_s``, is dropped and counted. Stamps are the messages' ``header.stamp`` (or, with
``time_source="bag"``, the time the bag recorded them); stamps that repeat or go backwards on
either topic are refused. Frame times are seconds from the topic's first image (kept or not);
frame numbers count the kept frames from 0.

Accepted inputs: a ROS 1 ``.bag`` file; a ROS 2 bag directory (``metadata.yaml`` with ``.db3``
or ``.mcap`` storage), or one of its ``.db3`` / ``.mcap`` files. ``rosbags`` is an optional
dependency (``pip install 'probdet[ros]'``), imported only when a bag is opened.

Every problem is an :class:`~probdet.errors.InputError` naming the bag, the topic and the message
(counted from 1 on its topic).
"""

from probdet.io.rosbag.messages import (
    IMAGE_TYPES,
    ODOMETRY_TYPE,
    RAW_ENCODINGS,
    image_from_compressed,
    image_from_ros,
    pose_from_odometry,
    yaw_from_quaternion,
)
from probdet.io.rosbag.reader import BagSource, BagTopic, list_topics
from probdet.io.rosbag.writer import write_bag

__all__ = [
    "BagTopic",
    "BagSource",
    "list_topics",
    "write_bag",
    "image_from_ros",
    "image_from_compressed",
    "yaw_from_quaternion",
    "pose_from_odometry",
    "RAW_ENCODINGS",
    "IMAGE_TYPES",
    "ODOMETRY_TYPE",
]
