"""A TCP proxy that injects faults at the byte level. It knows no protocol, so any TCP client/server
pair (the LMS100 over CoLa-A, the P3-DX over tcp://) can be tested through it.

    async with TcpProxy("127.0.0.1", server_port) as proxy:   # the client connects to proxy.port
        proxy.split = 1            # forward in writes of at most 1 byte (both directions)
        proxy.stall()              # stop forwarding server → client; bytes wait, TCP pushes back
        proxy.resume()
        proxy.inject(b"\\x00junk")  # bytes to the client now, between forwarded chunks
        proxy.cut_after(100)       # forward 100 more bytes server → client, then drop the connections
        proxy.disconnect()         # drop every connection now
        await proxy.reboot(0.5, on_down=server.power_cycle)  # drop all, refuse connects for 0.5 s

"down" is server → client, "up" client → server. Dropped connections are aborted (RST), as a
pulled cable or a crashed peer looks to the other side once the kernel notices.
"""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import Callable
from dataclasses import dataclass, field


@dataclass(eq=False)
class _Link:
    client: asyncio.StreamWriter
    server: asyncio.StreamWriter
    tasks: list[asyncio.Task[None]] = field(default_factory=list)

    def abort(self) -> None:
        self.client.transport.abort()
        self.server.transport.abort()


class TcpProxy:
    def __init__(
        self, upstream_host: str, upstream_port: int, host: str = "127.0.0.1", port: int = 0
    ) -> None:
        self.upstream = (upstream_host, upstream_port)
        self.host = host
        self._port = port
        self._server: asyncio.Server | None = None
        self._links: set[_Link] = set()
        self._handlers: set[asyncio.Task[None]] = set()
        self._flowing = asyncio.Event()
        self._flowing.set()
        self._cut_after: int | None = None
        self.split: int | None = None  # max bytes per forwarded write; None = as read
        self.bytes_down = 0
        self.bytes_up = 0
        self.connections = 0

    @property
    def port(self) -> int:
        return self._port

    async def start(self) -> None:
        self._server = await asyncio.start_server(self._on_client, self.host, self._port)
        self._port = self._server.sockets[0].getsockname()[1]

    async def close(self) -> None:
        await self._stop_listening()
        self.disconnect()
        self._flowing.set()
        if self._handlers:
            with contextlib.suppress(TimeoutError):
                async with asyncio.timeout(2.0):
                    await asyncio.gather(*self._handlers, return_exceptions=True)

    async def __aenter__(self) -> TcpProxy:
        await self.start()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()

    # Faults ------------------------------------------------------------------------------------

    def stall(self) -> None:
        """Stop forwarding server → client until `resume()`."""
        self._flowing.clear()

    def resume(self) -> None:
        self._flowing.set()

    def inject(self, data: bytes) -> None:
        """Send `data` to every client now."""
        for link in list(self._links):
            link.client.write(data)

    def cut_after(self, n: int) -> None:
        """Forward `n` more bytes server → client, then drop every connection (mid-message)."""
        self._cut_after = n

    def disconnect(self) -> None:
        for link in list(self._links):
            link.abort()
        self._links.clear()

    async def reboot(self, down_for: float, on_down: Callable[[], object] | None = None) -> None:
        """Drop every connection and refuse new ones for `down_for` seconds, then listen again."""
        await self._stop_listening()
        self.disconnect()
        if on_down is not None:
            on_down()
        await asyncio.sleep(down_for)
        self._server = await asyncio.start_server(self._on_client, self.host, self._port)

    # Plumbing ----------------------------------------------------------------------------------

    async def _stop_listening(self) -> None:
        server, self._server = self._server, None
        if server is not None:
            server.close()
            with contextlib.suppress(TimeoutError):
                async with asyncio.timeout(1.0):
                    await server.wait_closed()

    async def _on_client(self, creader: asyncio.StreamReader, cwriter: asyncio.StreamWriter) -> None:
        task = asyncio.current_task()
        assert task is not None
        self._handlers.add(task)
        try:
            try:
                async with asyncio.timeout(2.0):
                    sreader, swriter = await asyncio.open_connection(*self.upstream)
            except (OSError, TimeoutError):
                cwriter.transport.abort()
                return
            self.connections += 1
            link = _Link(cwriter, swriter)
            self._links.add(link)
            down = asyncio.create_task(self._pump(sreader, cwriter, link, down=True))
            up = asyncio.create_task(self._pump(creader, swriter, link, down=False))
            link.tasks = [down, up]
            await asyncio.wait(link.tasks, return_when=asyncio.FIRST_COMPLETED)
            link.abort()
            self._links.discard(link)
            for t in link.tasks:
                t.cancel()
            await asyncio.gather(*link.tasks, return_exceptions=True)
        finally:
            self._handlers.discard(task)

    async def _pump(
        self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter, link: _Link, down: bool
    ) -> None:
        with contextlib.suppress(ConnectionError, OSError):
            while True:
                if down:
                    await self._flowing.wait()
                data = await reader.read(65536)
                if not data:
                    return
                if down:
                    await self._flowing.wait()
                    if self._cut_after is not None:
                        if len(data) >= self._cut_after:
                            data, self._cut_after = data[: self._cut_after], None
                            await self._forward(writer, data, down)
                            self.disconnect()
                            return
                        self._cut_after -= len(data)
                await self._forward(writer, data, down)

    async def _forward(self, writer: asyncio.StreamWriter, data: bytes, down: bool) -> None:
        if down:
            self.bytes_down += len(data)
        else:
            self.bytes_up += len(data)
        step = self.split
        if not step:
            writer.write(data)
            await writer.drain()
            return
        for i in range(0, len(data), step):
            writer.write(data[i : i + step])
            await writer.drain()
            await asyncio.sleep(0)  # let the peer's reader run between the pieces
