"""ROS 2 bags (MCAP, CDR): sensor_msgs/LaserScan and nav_msgs/Odometry as glassbot's types.

Decoded with mcap-ros2-support, which builds each decoder from the message definition stored in the
bag itself: no ROS installation and no type store. The laser's mount is taken from /tf_static when
the bag has a transform from the odometry's child frame to the scan's frame, else from the config.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import numpy as np
from mcap_ros2.decoder import DecoderFactory

from glassbot.config import Mount
from glassbot.replay.recording import Record
from glassbot.types import LaserScan, Odometry, Pose2D

LASER_SCAN = "sensor_msgs/msg/LaserScan"
ODOMETRY = "nav_msgs/msg/Odometry"
TF = "tf2_msgs/msg/TFMessage"


def stamp_s(header: Any) -> float:
    return float(header.stamp.sec) + float(header.stamp.nanosec) * 1e-9


def yaw(q: Any) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def laser_scan(msg: Any) -> LaserScan:
    """Ranges outside [range_min, range_max] (inf, NaN, 0) are "no echo" (0.0), as the LMS reports."""
    r = np.asarray(msg.ranges, dtype=np.float32)
    with np.errstate(invalid="ignore"):
        valid = np.isfinite(r) & (r >= msg.range_min) & (r <= msg.range_max) & (r > 0.0)
    ranges = np.where(valid, r, np.float32(0.0)).astype(np.float32)
    intensities = None
    if len(msg.intensities) == len(r):
        i = np.nan_to_num(np.asarray(msg.intensities, dtype=np.float64))
        intensities = np.clip(i, 0, 65535).astype(np.uint16)
    return LaserScan(
        ranges,
        float(msg.angle_min),
        float(msg.angle_increment),
        stamp_s(msg.header),
        intensities=intensities,
        time_increment=float(msg.time_increment),
        scan_period=float(msg.scan_time),
    )


def odometry(msg: Any) -> Odometry:
    p = msg.pose.pose
    return Odometry(
        Pose2D(float(p.position.x), float(p.position.y), yaw(p.orientation)),
        float(msg.twist.twist.linear.x),
        float(msg.twist.twist.angular.z),
        stamp_s(msg.header),
    )


class Ros2Decoder:
    """Bag records → scans, odometry and static transforms (parent, child) → Mount."""

    def __init__(self) -> None:
        self._factory = DecoderFactory()
        self._decoders: dict[int, Callable[[bytes], Any]] = {}
        self.scan_topic: str | None = None  # the first LaserScan topic; others are ignored
        self.base_frame: str | None = None  # the odometry's child frame
        self.scan_frame: str | None = None
        self.static: dict[tuple[str, str], Mount] = {}

    def decode(self, rec: Record) -> Any:
        schema = rec.schema
        if schema is None:
            return None
        decoder = self._decoders.get(schema.id)
        if decoder is None:
            found = self._factory.decoder_for(rec.message_encoding, schema)
            if found is None:
                return None
            decoder = self._decoders[schema.id] = found
        return decoder(rec.data)

    def mount(self) -> Mount | None:
        """base frame → scan frame, when /tf_static has that transform."""
        if self.base_frame is None or self.scan_frame is None:
            return None
        return self.static.get((self.base_frame, self.scan_frame))

    def tf_static(self, msg: Any) -> None:
        for t in msg.transforms:
            tr = t.transform
            self.static[(str(t.header.frame_id), str(t.child_frame_id))] = Mount(
                x=float(tr.translation.x), y=float(tr.translation.y), theta=yaw(tr.rotation)
            )
