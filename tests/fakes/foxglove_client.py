"""A minimal client of the Foxglove WebSocket protocol (subprotocol foxglove.websocket.v1), as a viewer.

foxglove-sdk's server (as ros-foxglove-bridge 3) serves the same protocol under the name
foxglove.sdk.v1 and refuses a handshake that offers only the old name; the Foxglove app offers both,
and so does this client.

Written from RFC 6455 and the protocol's spec: the HTTP upgrade, unfragmented and fragmented frames,
masked client frames; then serverInfo/advertise (JSON text), subscribe, and Message Data (binary:
opcode 0x01, u32 subscription id, u64 timestamp, payload). Also a protobuf wire-format reader,
enough for foxglove.LaserScan. For tests and benchmarks; no dependency beyond the standard library.
"""

from __future__ import annotations

import asyncio
import base64
import contextlib
import hashlib
import json
import os
import signal
import struct
from dataclasses import dataclass
from typing import Any

import numpy as np

SUBPROTOCOLS = ("foxglove.websocket.v1", "foxglove.sdk.v1")
_GUID = b"258EAFA5-E914-47DA-95CA-C5AB0DC85B11"
TEXT, BINARY, CLOSE, PING, PONG, CONTINUATION = 0x1, 0x2, 0x8, 0x9, 0xA, 0x0
MESSAGE_DATA = 0x01

# foxglove.LaserScan field numbers (checked against foxglove-sdk's encoder in tests/test_viz.py).
LASER_SCAN_FIELDS = {"timestamp": 1, "frame_id": 2, "pose": 3, "start_angle": 4, "end_angle": 5}
LASER_SCAN_RANGES, LASER_SCAN_INTENSITIES = 6, 7


class ProtocolError(Exception):
    pass


@dataclass(frozen=True, slots=True)
class Channel:
    id: int
    topic: str
    encoding: str
    schema_name: str
    schema_encoding: str | None


class FoxgloveClient:
    def __init__(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter, protocol: str) -> None:
        self._reader = reader
        self._writer = writer
        self.protocol = protocol
        self.server_info: dict[str, Any] | None = None
        self.channels: dict[str, Channel] = {}
        self._next_sub = 0

    @classmethod
    async def connect(cls, host: str, port: int) -> FoxgloveClient:
        reader, writer = await asyncio.open_connection(host, port)
        key = base64.b64encode(os.urandom(16)).decode()
        writer.write(
            (
                f"GET / HTTP/1.1\r\nHost: {host}:{port}\r\nUpgrade: websocket\r\nConnection: Upgrade\r\n"
                f"Sec-WebSocket-Key: {key}\r\nSec-WebSocket-Version: 13\r\n"
                f"Sec-WebSocket-Protocol: {', '.join(SUBPROTOCOLS)}\r\n\r\n"
            ).encode()
        )
        await writer.drain()
        head = (await reader.readuntil(b"\r\n\r\n")).decode("latin-1").split("\r\n")
        if " 101 " not in head[0] + " ":
            writer.close()
            raise ProtocolError(f"no upgrade: {head[0]!r}")
        headers = {k.strip().lower(): v.strip() for k, _, v in (h.partition(":") for h in head[1:] if h)}
        accept = base64.b64encode(hashlib.sha1(key.encode() + _GUID).digest()).decode()
        if headers.get("sec-websocket-accept") != accept:
            writer.close()
            raise ProtocolError("wrong Sec-WebSocket-Accept")
        return cls(reader, writer, headers.get("sec-websocket-protocol", ""))

    async def close(self) -> None:
        with contextlib.suppress(OSError):
            await self._send(CLOSE, struct.pack(">H", 1000))
        self._writer.close()
        with contextlib.suppress(OSError):
            await self._writer.wait_closed()

    # ---- frames --------------------------------------------------------------------------------------

    async def _send(self, opcode: int, payload: bytes) -> None:
        mask = os.urandom(4)
        n = len(payload)
        if n < 126:
            head = struct.pack(">BB", 0x80 | opcode, 0x80 | n)
        elif n < 1 << 16:
            head = struct.pack(">BBH", 0x80 | opcode, 0x80 | 126, n)
        else:
            head = struct.pack(">BBQ", 0x80 | opcode, 0x80 | 127, n)
        masked = bytes(b ^ mask[i % 4] for i, b in enumerate(payload))
        self._writer.write(head + mask + masked)
        await self._writer.drain()

    async def _frame(self) -> tuple[bool, int, bytes]:
        b0, b1 = await self._reader.readexactly(2)
        n = b1 & 0x7F
        if n == 126:
            (n,) = struct.unpack(">H", await self._reader.readexactly(2))
        elif n == 127:
            (n,) = struct.unpack(">Q", await self._reader.readexactly(8))
        mask = await self._reader.readexactly(4) if b1 & 0x80 else None
        data = await self._reader.readexactly(n)
        if mask is not None:
            data = bytes(b ^ mask[i % 4] for i, b in enumerate(data))
        return bool(b0 & 0x80), b0 & 0x0F, data

    async def receive(self) -> tuple[int, bytes]:
        """The next whole message: (TEXT or BINARY, payload). Answers pings; a close ends it."""
        opcode, parts = None, []
        while True:
            fin, op, data = await self._frame()
            if op == PING:
                await self._send(PONG, data)
                continue
            if op == CLOSE:
                raise ConnectionError("the server closed the connection")
            if op != CONTINUATION:
                opcode, parts = op, []
            parts.append(data)
            if fin and opcode is not None:
                return opcode, b"".join(parts)

    # ---- the protocol --------------------------------------------------------------------------------

    def _on_text(self, msg: dict[str, Any]) -> None:
        if msg.get("op") == "serverInfo":
            self.server_info = msg
        elif msg.get("op") == "advertise":
            for c in msg["channels"]:
                self.channels[c["topic"]] = Channel(
                    c["id"], c["topic"], c["encoding"], c["schemaName"], c.get("schemaEncoding")
                )

    async def wait_for_topics(self, topics: set[str]) -> dict[str, Channel]:
        """Read until every topic was advertised."""
        while not topics <= set(self.channels):
            opcode, payload = await self.receive()
            if opcode == TEXT:
                self._on_text(json.loads(payload))
        return self.channels

    async def subscribe(self, channel: Channel) -> int:
        sub = self._next_sub
        self._next_sub += 1
        request = {"op": "subscribe", "subscriptions": [{"id": sub, "channelId": channel.id}]}
        await self._send(TEXT, json.dumps(request).encode())
        return sub

    async def message(self, subscription: int) -> tuple[int, bytes]:
        """The next Message Data of a subscription: (timestamp ns, payload)."""
        while True:
            opcode, payload = await self.receive()
            if opcode == TEXT:
                self._on_text(json.loads(payload))
            elif opcode == BINARY and payload[0] == MESSAGE_DATA:
                sub, t = struct.unpack_from("<IQ", payload, 1)
                if sub == subscription:
                    return t, payload[13:]


def protobuf_fields(data: bytes) -> dict[int, list[Any]]:
    """Field number → values (int for varints, bytes for length-delimited, raw 8/4 bytes else)."""
    out: dict[int, list[Any]] = {}
    i = 0

    def varint() -> int:
        nonlocal i
        shift = value = 0
        while True:
            b = data[i]
            i += 1
            value |= (b & 0x7F) << shift
            if not b & 0x80:
                return value
            shift += 7

    while i < len(data):
        key = varint()
        number, wire = key >> 3, key & 7
        if wire == 0:
            value: Any = varint()
        elif wire == 1:
            value, i = data[i : i + 8], i + 8
        elif wire == 2:
            n = varint()
            value, i = data[i : i + n], i + n
        elif wire == 5:
            value, i = data[i : i + 4], i + 4
        else:
            raise ProtocolError(f"protobuf wire type {wire} not supported")
        out.setdefault(number, []).append(value)
    return out


def laser_scan(payload: bytes) -> dict[str, Any]:
    """A foxglove.LaserScan's angles, frame, ranges and intensities."""
    f = protobuf_fields(payload)

    def double(number: int) -> float:
        return float(struct.unpack("<d", f[number][0])[0]) if number in f else 0.0

    def doubles(number: int) -> np.ndarray[Any, np.dtype[np.float64]]:
        return np.frombuffer(b"".join(f.get(number, [])), dtype="<f8")

    return {
        "frame_id": b"".join(f.get(LASER_SCAN_FIELDS["frame_id"], [])).decode(),
        "start_angle": double(LASER_SCAN_FIELDS["start_angle"]),
        "end_angle": double(LASER_SCAN_FIELDS["end_angle"]),
        "ranges": doubles(LASER_SCAN_RANGES),
        "intensities": doubles(LASER_SCAN_INTENSITIES),
    }


async def _drain(host: str, port: int) -> None:
    """A viewer that subscribes to every channel and reads all it gets, until SIGTERM; then it says
    how much it got (for bench/bench_daemon.py)."""
    loop = asyncio.get_running_loop()
    stop = asyncio.Event()
    loop.add_signal_handler(signal.SIGTERM, stop.set)
    deadline = loop.time() + 60.0
    while True:
        try:
            client = await FoxgloveClient.connect(host, port)
            break
        except OSError:
            if loop.time() > deadline:
                raise
            await asyncio.sleep(0.2)
    counts = {"messages": 0, "bytes": 0}
    subscribed: set[int] = set()

    async def read() -> None:
        while True:
            opcode, payload = await client.receive()
            if opcode == TEXT:
                client._on_text(json.loads(payload))
                for ch in client.channels.values():
                    if ch.id not in subscribed:
                        subscribed.add(ch.id)
                        await client.subscribe(ch)
            elif opcode == BINARY:
                counts["messages"] += 1
                counts["bytes"] += len(payload)

    reader = asyncio.create_task(read())
    await asyncio.wait([reader, asyncio.create_task(stop.wait())], return_when=asyncio.FIRST_COMPLETED)
    reader.cancel()
    with contextlib.suppress(asyncio.CancelledError, ConnectionError, asyncio.IncompleteReadError):
        await reader
    print(
        f"viewer: {len(subscribed)} channels, {counts['messages']} messages, {counts['bytes'] / 1e6:.1f} MB",
        flush=True,
    )
    await client.close()


if __name__ == "__main__":
    import sys

    asyncio.run(_drain(sys.argv[1], int(sys.argv[2])))
