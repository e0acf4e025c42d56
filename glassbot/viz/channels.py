"""The channels on one foxglove Context, and the messages built from glassbot's values.

Stamps are host monotonic seconds everywhere in glassbot; a viewer shows wall-clock time, so messages
carry `stamp + wall_offset` (fixed when the live view starts). The JSON records keep the monotonic
stamps, exactly, for the replay.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import foxglove
import msgspec
import numpy as np
import numpy.typing as npt
from foxglove import channels as fc
from foxglove import messages as fm

from glassbot.mapper.glass_aware import Segment
from glassbot.mapper.grid import CellClass, GridSpec
from glassbot.types import LaserScan, Pose2D
from glassbot.viz import topics

_NUMERIC: dict[str, tuple[fm.PackedElementFieldNumericType, np.dtype[Any]]] = {
    "u1": (fm.PackedElementFieldNumericType.Uint8, np.dtype("<u1")),
    "i1": (fm.PackedElementFieldNumericType.Int8, np.dtype("<i1")),
    "u2": (fm.PackedElementFieldNumericType.Uint16, np.dtype("<u2")),
    "i2": (fm.PackedElementFieldNumericType.Int16, np.dtype("<i2")),
    "u4": (fm.PackedElementFieldNumericType.Uint32, np.dtype("<u4")),
    "i4": (fm.PackedElementFieldNumericType.Int32, np.dtype("<i4")),
    "f4": (fm.PackedElementFieldNumericType.Float32, np.dtype("<f4")),
    "f8": (fm.PackedElementFieldNumericType.Float64, np.dtype("<f8")),
}
GLASS_COLOUR = fm.Color(r=0.0, g=0.65, b=0.84, a=1.0)


class Channels:
    def __init__(self, ctx: foxglove.Context) -> None:
        self.scan = fc.LaserScanChannel(topics.SCAN, context=ctx)
        self.map = fc.GridChannel(topics.MAP, context=ctx)
        self.glass = fc.SceneUpdateChannel(topics.GLASS, context=ctx)
        self.path = fc.PosesInFrameChannel(topics.PATH, context=ctx)
        self.pose = fc.PoseInFrameChannel(topics.POSE, context=ctx)
        self.tf = fc.FrameTransformsChannel(topics.TF, context=ctx)
        self.log = fc.LogChannel(topics.LOG, context=ctx)
        json = {
            topic: foxglove.Channel(topic, schema=schema, context=ctx)
            for topic, schema in topics.JSON_SCHEMAS.items()
        }
        self.odom = json[topics.ODOM]
        self.status = json[topics.STATUS]
        self.session = json[topics.SESSION]
        self.step = json[topics.STEP]
        self.raw = {device: json[topic] for device, topic in topics.RAW_TOPICS.items()}


def log_json(channel: foxglove.Channel, record: Mapping[str, Any]) -> None:
    """A JSON record (msgspec writes each float as the shortest text that reads back exactly)."""
    if channel.has_sinks():
        channel.log(msgspec.json.encode(record))


def stamp(seconds: float) -> fm.Timestamp:
    return fm.Timestamp.from_epoch_secs(seconds)


def quaternion(theta: float) -> fm.Quaternion:
    return fm.Quaternion(x=0.0, y=0.0, z=math.sin(theta / 2.0), w=math.cos(theta / 2.0))


def pose3(p: Pose2D) -> fm.Pose:
    return fm.Pose(position=fm.Vector3(x=p.x, y=p.y, z=0.0), orientation=quaternion(p.theta))


def transform(parent: str, child: str, p: Pose2D, t: fm.Timestamp) -> fm.FrameTransform:
    return fm.FrameTransform(
        timestamp=t,
        parent_frame_id=parent,
        child_frame_id=child,
        translation=fm.Vector3(x=p.x, y=p.y, z=0.0),
        rotation=quaternion(p.theta),
    )


def scan_message(scan: LaserScan, t: fm.Timestamp) -> fm.LaserScan:
    """The scan in the laser frame; beams without an echo (range 0) as NaN, which a viewer skips."""
    r = np.asarray(scan.ranges, dtype=np.float64)
    ranges = np.where(r > 0.0, r, np.nan)
    return fm.LaserScan(
        timestamp=t,
        frame_id=topics.LASER_FRAME,
        start_angle=scan.angle_min,
        end_angle=scan.angle_max,
        ranges=ranges.tolist(),
        intensities=None if scan.intensities is None else scan.intensities.astype(np.float64).tolist(),
    )


def known_window(classes: npt.NDArray[np.int8], margin: int = 2) -> tuple[slice, slice] | None:
    """The rows and columns around every observed cell (a 50 m map is mostly unknown)."""
    known = classes != CellClass.UNKNOWN
    rows = np.flatnonzero(known.any(axis=1))
    if rows.size == 0:
        return None
    cols = np.flatnonzero(known.any(axis=0))
    h, w = classes.shape
    return (
        slice(max(int(rows[0]) - margin, 0), min(int(rows[-1]) + margin + 1, h)),
        slice(max(int(cols[0]) - margin, 0), min(int(cols[-1]) + margin + 1, w)),
    )


def _field_dtype(a: npt.NDArray[Any]) -> np.dtype[Any] | None:
    """The little-endian type a layer travels as (64-bit integers as 32-bit: counts fit)."""
    kind = a.dtype.kind
    if kind == "b":
        return np.dtype("<u1")
    if kind in "iu":
        size = min(a.dtype.itemsize, 4)
        return np.dtype(f"<{kind}{size}")
    if kind == "f":
        return np.dtype(f"<f{min(max(a.dtype.itemsize, 4), 8)}")
    return None


def grid_message(
    classes: npt.NDArray[np.int8],
    layers: Mapping[str, npt.NDArray[Any]],
    grid: GridSpec,
    t: fm.Timestamp,
) -> fm.Grid:
    """The map's observed part: `class` (CellClass), then every other layer of the grid's shape
    (WDC, SDC, ...) as a field of its own. Row 0 is the lowest y, as in the arrays."""
    window = known_window(classes)
    if window is None:
        window = (slice(0, 1), slice(0, 1))
    rs, cs = window
    named: dict[str, npt.NDArray[Any]] = {"class": classes[rs, cs]}
    for name, layer in layers.items():
        if name != "classes" and layer.shape == classes.shape and name not in named:
            named[name] = layer[rs, cs]
    dtypes = {name: _field_dtype(a) for name, a in named.items()}
    kept = [(name, dt) for name, dt in dtypes.items() if dt is not None]
    packed = np.empty(named["class"].shape, dtype=np.dtype([(name, dt) for name, dt in kept]))
    fields = []
    for name, dt in kept:
        a = named[name]
        if dt.kind in "iu" and a.dtype.itemsize > dt.itemsize:
            info = np.iinfo(dt)
            a = np.clip(a, info.min, info.max)
        packed[name] = a
        offset = packed.dtype.fields[name][1]  # type: ignore[index]
        fields.append(fm.PackedElementField(name=name, offset=offset, type=_NUMERIC[dt.str[1:]][0]))
    width = cs.stop - cs.start
    r = grid.resolution
    origin = Pose2D(grid.origin_x + cs.start * r, grid.origin_y + rs.start * r)
    return fm.Grid(
        timestamp=t,
        frame_id=topics.MAP_FRAME,
        pose=pose3(origin),
        column_count=width,
        cell_size=fm.Vector2(x=r, y=r),
        row_stride=width * packed.dtype.itemsize,
        cell_stride=packed.dtype.itemsize,
        fields=fields,
        data=packed.tobytes(),
    )


def panes_message(panes: Sequence[Segment], t: fm.Timestamp) -> fm.SceneUpdate:
    """The panes the mapper found, as one line list; an empty update when it has none."""
    if not panes:
        return fm.SceneUpdate()
    points = [fm.Point3(x=x, y=y, z=0.0) for seg in panes for (x, y) in seg]
    line = fm.LinePrimitive(
        type=fm.LinePrimitiveLineType.LineList, thickness=0.05, points=points, color=GLASS_COLOUR
    )
    entity = fm.SceneEntity(timestamp=t, frame_id=topics.MAP_FRAME, id="panes", lines=[line])
    return fm.SceneUpdate(entities=[entity])


def path_message(
    start: Pose2D | None, waypoints: Sequence[tuple[float, float]], t: fm.Timestamp
) -> fm.PosesInFrame:
    poses = [] if start is None else [pose3(start)]
    poses += [pose3(Pose2D(x, y)) for x, y in waypoints]
    return fm.PosesInFrame(timestamp=t, frame_id=topics.MAP_FRAME, poses=poses)


LOG_LEVELS = {
    "debug": fm.LogLevel.Debug,
    "info": fm.LogLevel.Info,
    "warning": fm.LogLevel.Warning,
    "warn": fm.LogLevel.Warning,
    "error": fm.LogLevel.Error,
    "exception": fm.LogLevel.Error,
    "critical": fm.LogLevel.Fatal,
}
_LOG_META = {"event", "level", "logger", "timestamp"}


def log_message(event_dict: Mapping[str, Any], t: fm.Timestamp) -> fm.Log:
    """A log event as one line: the event, then key=value (structlog's context included)."""
    extra = " ".join(
        f"{k}={v}" for k, v in event_dict.items() if k not in _LOG_META and not k.startswith("_")
    )
    event = str(event_dict.get("event", ""))
    return fm.Log(
        timestamp=t,
        level=LOG_LEVELS.get(str(event_dict.get("level", "")).lower(), fm.LogLevel.Unknown),
        message=f"{event} {extra}" if extra else event,
        name=str(event_dict.get("logger", "")),
    )
