"""The live view's parts without a daemon: the optional dependency, the messages a viewer decodes, the
recorder's rotation, and the MapPipeline's odometry frames."""

from __future__ import annotations

import socket
import struct
import sys
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from glassbot.config import Config
from glassbot.mapper.grid import CellClass, GridSpec
from glassbot.mapping_pipeline import OdometryFrames
from glassbot.types import Pose2D
from glassbot.viz import NullViz, VizError, open_viz, with_viz
from tests.fakes.foxglove_client import laser_scan, protobuf_fields

fm = pytest.importorskip("foxglove.messages")


def test_without_foxglove_the_daemon_starts_and_enabling_it_says_what_to_install(
    monkeypatch: pytest.MonkeyPatch, tmp_path: Path
) -> None:
    from glassbot.daemon import Daemon

    monkeypatch.setitem(sys.modules, "foxglove", None)  # import fails as if not installed
    monkeypatch.delitem(sys.modules, "glassbot.viz.live", raising=False)
    monkeypatch.delitem(sys.modules, "glassbot.viz.channels", raising=False)
    daemon = Daemon(Config(), socket_path=tmp_path / "control.sock", state_dir=tmp_path)
    assert isinstance(daemon.viz, NullViz)
    with pytest.raises(
        VizError, match=r"viz\.foxglove\.enabled needs the package foxglove: pip install 'glassbot\[viz\]'"
    ):
        open_viz(with_viz(Config(), 8765, None))
    with pytest.raises(VizError, match=r"viz\.record\.path needs"):
        open_viz(with_viz(Config(), None, str(tmp_path / "x.mcap")))


def test_the_test_client_reads_a_laser_scan_as_foxglove_encodes_it() -> None:
    msg = fm.LaserScan(
        frame_id="laser",
        start_angle=-2.25,
        end_angle=2.25,
        ranges=[1.5, float("nan")],
        intensities=[7.0, 9.0],
    )
    got = laser_scan(msg.encode())
    assert got["frame_id"] == "laser"
    assert (got["start_angle"], got["end_angle"]) == (-2.25, 2.25)
    assert got["ranges"][0] == 1.5 and np.isnan(got["ranges"][1])
    assert got["intensities"].tolist() == [7.0, 9.0]


def _grid(payload: bytes) -> tuple[int, dict[str, np.ndarray[Any, Any]], Pose2D]:
    """foxglove.Grid → column count, one array per field, origin (as a viewer reads it)."""
    f = protobuf_fields(payload)
    columns = struct.unpack("<I", f[4][0])[0]
    cell_stride = struct.unpack("<I", f[7][0])[0]
    data = f[9][0]
    types = {1: "u1", 2: "i1", 3: "u2", 4: "i2", 5: "u4", 6: "i4", 7: "f4", 8: "f8"}
    fields = {}
    for raw in f[8]:
        pf = protobuf_fields(raw)
        offset = struct.unpack("<I", pf[2][0])[0] if 2 in pf else 0
        dtype = np.dtype(types[pf[3][0]]).newbyteorder("<")
        rows = len(data) // (columns * cell_stride)
        a = np.ndarray(
            (rows, columns),
            dtype=dtype,
            buffer=data,
            offset=offset,
            strides=(columns * cell_stride, cell_stride),
        )
        fields[pf[1][0].decode()] = a.copy()
    pose = protobuf_fields(f[3][0])
    position = protobuf_fields(pose[1][0])
    x, y = (struct.unpack("<d", position[k][0])[0] if k in position else 0.0 for k in (1, 2))
    return columns, fields, Pose2D(x, y)


def test_the_map_goes_out_as_its_observed_part_with_every_layer_a_field() -> None:
    from glassbot.viz.channels import grid_message

    grid = GridSpec(0.5, 40, 30, -10.0, -7.5)
    classes = np.zeros(grid.shape, dtype=np.int8)
    classes[10:14, 20:25] = CellClass.FREE
    classes[12, 22] = CellClass.OBSTACLE
    sdc = np.zeros(grid.shape, dtype=np.int64)
    sdc[12, 22] = 2**40  # a count past int32 saturates rather than wraps
    sdc[11, 21] = 7
    wdc = np.arange(grid.width * grid.height, dtype=np.int32).reshape(grid.shape)
    seen = classes != CellClass.UNKNOWN
    msg = grid_message(
        classes, {"wdc": wdc, "sdc": sdc, "seen": seen, "classes": classes}, grid, fm.Timestamp(0, 0)
    )
    columns, fields, origin = _grid(msg.encode())
    assert list(fields) == ["class", "wdc", "sdc", "seen"]
    rs, cs = slice(8, 16), slice(18, 27)  # two cells of margin round the observed ones
    assert columns == 9
    assert np.array_equal(fields["class"], classes[rs, cs])
    assert np.array_equal(fields["wdc"], wdc[rs, cs])
    assert fields["sdc"][4, 4] == 2**31 - 1 and fields["sdc"][3, 3] == 7
    assert np.array_equal(fields["seen"].astype(bool), seen[rs, cs])
    assert origin == Pose2D(-10.0 + 18 * 0.5, -7.5 + 8 * 0.5)


def test_a_recording_rotates_by_size_into_numbered_files(tmp_path: Path) -> None:
    import foxglove
    from mcap.reader import make_reader

    from glassbot.viz.recorder import Recorder

    ctx = foxglove.Context()
    channel = foxglove.Channel("/x", schema={"type": "object"}, context=ctx)
    rec = Recorder(tmp_path / "run.mcap", ctx, max_bytes=20_000, flush_interval_s=0.01, metadata={"k": "v"})
    rec.open()
    for i in range(400):
        channel.log({"i": i, "pad": "x" * 200})
        rec.tick(float(i))
    rec.close()
    assert len(rec.files) >= 3
    assert rec.files[:3] == [tmp_path / "run.mcap", tmp_path / "run.1.mcap", tmp_path / "run.2.mcap"]
    seen = []
    for path in rec.files:
        with path.open("rb") as f:
            reader = make_reader(f)
            seen += [int(m.data.split(b",")[0].split(b":")[1]) for _, _, m in reader.iter_messages()]
            assert next(iter(reader.iter_metadata())).metadata["k"] == "v"
    assert seen == list(range(400))  # nothing lost or doubled between the files


def test_odometry_of_a_new_base_session_continues_where_the_old_one_stopped() -> None:
    frames = OdometryFrames()
    a, b = object(), object()
    assert frames.to_map(a, Pose2D(1.0, 0.0, 0.0)) == Pose2D(1.0, 0.0, 0.0)
    assert frames.to_map(a, Pose2D(2.0, 0.0, np.pi / 2)) == Pose2D(2.0, 0.0, np.pi / 2)
    # The new connection counts from zero; the robot stood still: the same place in the map.
    first = frames.to_map(b, Pose2D(0.0, 0.0, 0.0))
    assert (first.x, first.y) == pytest.approx((2.0, 0.0)) and first.theta == pytest.approx(np.pi / 2)
    moved = frames.to_map(b, Pose2D(1.0, 0.0, 0.0))  # 1 m ahead of where it stood: +y in the map
    assert (moved.x, moved.y) == pytest.approx((2.0, 1.0))


async def test_a_live_view_port_in_use_stops_the_daemon_with_the_reason(tmp_path: Path) -> None:
    from glassbot.daemon import Daemon

    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        port = taken.getsockname()[1]
        cfg = with_viz(Config(), port, str(tmp_path / "rec"))
        daemon = Daemon(cfg, socket_path=tmp_path / "control.sock", state_dir=tmp_path)
        with pytest.raises(VizError, match=rf"viz\.foxglove: cannot listen on 127\.0\.0\.1:{port}: .*in use"):
            await daemon.run()
    assert not (tmp_path / "control.sock").exists()  # it never listened
    assert not (tmp_path / "rec").exists()  # nor recorded


async def test_a_recording_that_cannot_be_written_stops_the_daemon_with_the_reason(tmp_path: Path) -> None:
    from glassbot.daemon import Daemon

    (tmp_path / "file").write_text("not a directory")
    cfg = with_viz(Config(), None, str(tmp_path / "file" / "run.mcap"))
    daemon = Daemon(cfg, socket_path=tmp_path / "control.sock", state_dir=tmp_path)
    with pytest.raises(VizError, match=r"viz\.record\.path: .*file"):
        await daemon.run()
