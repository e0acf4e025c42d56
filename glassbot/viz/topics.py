"""The channels of the live view and of a recording: names, frames, and glassbot's own JSON records.

Foxglove's schemas (protobuf) carry what a viewer draws: /scan, /map, /glass, /path, /pose, /tf,
/log. glassbot's JSON records carry what `glassbot replay` needs to run the daemon's codecs and map
again, exactly: the raw device bytes with their host receive stamps, a record per device connection,
and which odometry and which scans the daemon's loop took, in its order. Floats in these records
are JSON numbers written with `repr`, so a host monotonic stamp comes back bit for bit.

This module imports no foxglove package: the replay reads recordings with `mcap` alone.
"""

from __future__ import annotations

import base64
from dataclasses import dataclass
from typing import Any

from glassbot.config import BaseConfig
from glassbot.drivers.base_url import parse_url
from glassbot.types import Odometry, Pose2D

# Frames (REP 105): map → odom → base_link → laser.
MAP_FRAME = "map"
ODOM_FRAME = "odom"
BASE_FRAME = "base_link"
LASER_FRAME = "laser"

SCAN = "/scan"
MAP = "/map"
GLASS = "/glass"
PATH = "/path"
POSE = "/pose"
ODOM = "/odom"
TF = "/tf"
STATUS = "/status"
LOG = "/log"
RAW_LIDAR = "/raw/lidar"
RAW_BASE = "/raw/base"
SESSION = "/glassbot/session"
STEP = "/glassbot/step"

RAW_TOPICS = {"lidar": RAW_LIDAR, "base": RAW_BASE}

# The MCAP metadata record every recording starts with (its config, the clock offset).
METADATA_NAME = "glassbot"
PROFILE = "glassbot"

_POSE_SCHEMA: dict[str, Any] = {
    "type": "object",
    "properties": {"x": {"type": "number"}, "y": {"type": "number"}, "theta": {"type": "number"}},
}

JSON_SCHEMAS: dict[str, dict[str, Any]] = {
    RAW_LIDAR: {
        "title": "glassbot.RawBytes",
        "type": "object",
        "description": "Bytes as a driver read or wrote them; stamp: host monotonic seconds",
        "properties": {
            "session": {"type": "integer"},
            "direction": {"type": "string", "enum": ["rx", "tx", "expire"]},
            "stamp": {"type": "number"},
            "data": {"type": "string", "contentEncoding": "base64"},
        },
    },
    SESSION: {
        "title": "glassbot.DeviceSession",
        "type": "object",
        "description": "A driver instance connecting to a device (a reconnect is a new session)",
        "properties": {
            "device": {"type": "string"},
            "session": {"type": "integer"},
            "stamp": {"type": "number"},
            "settings": {"type": "object"},
        },
    },
    STEP: {
        "title": "glassbot.MapStep",
        "type": "object",
        "description": "The daemon mapped the scan with this stamp, from this robot pose",
        "properties": {
            "stamp": {"type": "number"},
            "scan_counter": {"type": "integer"},
            "telegram_counter": {"type": "integer"},
            "robot": _POSE_SCHEMA,
            "moved": {"type": "boolean"},
        },
    },
    ODOM: {
        "title": "glassbot.Odometry",
        "type": "object",
        "description": "An odometry reading as the daemon took it, in its session's odom frame and chained "
        "across sessions (the map frame before scan matching corrects it)",
        "properties": {
            "session": {"type": "integer"},
            "stamp": {"type": "number"},
            "pose": _POSE_SCHEMA,
            "map": _POSE_SCHEMA,
            "v": {"type": "number"},
            "omega": {"type": "number"},
            "motors_enabled": {"type": "boolean"},
            "stalled": {"type": "boolean"},
            "bumpers": {"type": "array", "items": {"type": "boolean"}},
            "battery_v": {"type": "number"},
        },
    },
    STATUS: {"title": "glassbot.Status", "type": "object", "description": "`glassbot status --json`"},
}
JSON_SCHEMAS[RAW_BASE] = JSON_SCHEMAS[RAW_LIDAR]


def pose_dict(p: Pose2D) -> dict[str, float]:
    return {"x": p.x, "y": p.y, "theta": p.theta}


def pose_of(d: dict[str, Any]) -> Pose2D:
    return Pose2D(float(d["x"]), float(d["y"]), float(d["theta"]))


def base_settings(b: BaseConfig) -> dict[str, Any]:
    """A base session's line, as the driver decodes it (a serial device, or tcp:// for simulators)."""
    serial = parse_url(b.port).kind == "serial"
    return {"url": b.port, "baud": b.baud, "subclass": b.subclass, "serial": serial}


def raw_record(session: int, direction: str, data: bytes, stamp: float) -> dict[str, Any]:
    return {
        "session": session,
        "direction": direction,
        "stamp": stamp,
        "data": base64.b64encode(data).decode("ascii"),
    }


@dataclass(frozen=True, slots=True)
class RawChunk:
    device: str
    session: int
    direction: str
    data: bytes
    stamp: float

    @classmethod
    def of(cls, device: str, d: dict[str, Any]) -> RawChunk:
        return cls(device, int(d["session"]), str(d["direction"]), base64.b64decode(d["data"]), d["stamp"])


def odometry_record(session: int, odo: Odometry, map_pose: Pose2D) -> dict[str, Any]:
    return {
        "session": session,
        "stamp": odo.stamp,
        "pose": pose_dict(odo.pose),
        "map": pose_dict(map_pose),
        "v": odo.v,
        "omega": odo.omega,
        "motors_enabled": odo.motors_enabled,
        "stalled": odo.stalled,
        "bumpers": list(odo.bumpers),
        "battery_v": odo.battery_v,
    }
