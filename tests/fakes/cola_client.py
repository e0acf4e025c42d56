"""A bare CoLa client over a real TCP socket: send one telegram, read what comes back. For tests that
speak to the emulator byte for byte, the way any other SOPAS host would. Every wait is bounded.
"""

from __future__ import annotations

import asyncio
import contextlib
from typing import Literal

from glassbot.drivers import cola_a, cola_b


class RawCola:
    def __init__(
        self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter, dialect: Literal["A", "B"]
    ) -> None:
        self._reader = reader
        self._writer = writer
        self.dialect = dialect
        self._framer: cola_a.Framer | cola_b.Framer = cola_a.Framer() if dialect == "A" else cola_b.Framer()
        self.replies: list[bytes] = []
        self.scans: list[bytes] = []
        self.eof = False

    @classmethod
    async def open(cls, port: int, dialect: Literal["A", "B"] = "A", host: str = "127.0.0.1") -> RawCola:
        async with asyncio.timeout(2.0):
            reader, writer = await asyncio.open_connection(host, port)
        return cls(reader, writer, dialect)

    async def close(self) -> None:
        self._writer.close()
        with contextlib.suppress(OSError, TimeoutError):
            async with asyncio.timeout(1.0):
                await self._writer.wait_closed()

    def send(self, payload: bytes, framed: bool = True) -> None:
        if not framed:
            self._writer.write(payload)
        elif self.dialect == "A":
            self._writer.write(cola_a.frame(payload))
        else:
            self._writer.write(cola_b.frame(payload))

    async def read_raw(self, within: float = 2.0) -> bytes:
        """The next bytes as they come, unframed."""
        async with asyncio.timeout(within):
            return await self._reader.read(65536)

    async def _read_more(self, within: float) -> None:
        async with asyncio.timeout(within):
            data = await self._reader.read(65536)
        if not data:
            self.eof = True
            raise ConnectionError("the emulator closed the connection")
        for payload in self._framer.feed(data):
            (self.scans if payload.startswith(b"sSN ") else self.replies).append(payload)

    async def reply(self, within: float = 2.0) -> bytes:
        while not self.replies:
            await self._read_more(within)
        return self.replies.pop(0)

    async def ask(self, payload: bytes, within: float = 2.0) -> bytes:
        """Send a request, return the next telegram that is not a streamed scan."""
        self.send(payload)
        return await self.reply(within)

    async def scan(self, within: float = 2.0) -> bytes:
        while not self.scans:
            await self._read_more(within)
        return self.scans.pop(0)

    async def login(self) -> None:
        assert await self.ask(b"sMN SetAccessMode 03 F4724744") == b"sAN SetAccessMode 1"
