"""Serial faults at the byte level, over real ptys, between a client and the P3-DX emulator.

`PtyFaultProxy` serves its own pty behind a symlink (the "cable" the client opens) and forwards bytes
to and from the emulator's pty. On command it unplugs (closes its pty master and removes the path, as
pulling a USB adapter does: the client's port dies while the robot keeps running, open), replugs (a
new pty behind the same symlink), injects garbage, corrupts the checksums of the robot's packets, or
stops passing the robot's packets on (SIPs that stop) while the client's commands still reach the
robot.

`abandon_open_session()` plays an earlier client that opened the robot and went away without CLOSE
(optionally after switching it to another baud rate), leaving a half-open robot behind.

The proxy forwards the robot's packets whole (it frames them with the codec to find the checksums),
so it passes no line noise of its own and does not carry baud-rate changes upstream.
"""

from __future__ import annotations

import asyncio
import contextlib
import os
import tty
from pathlib import Path

from glassbot.drivers import arcos
from tests.fakes.raw_arcos import RawPtyClient, set_line_rate


class PtyFaultProxy:
    def __init__(self, upstream: str | os.PathLike[str], link_path: str | os.PathLike[str]) -> None:
        self.upstream_path = Path(upstream)
        self.link_path = Path(link_path)
        self._up = -1
        self._master = -1
        self._slave = -1
        self._down_framer = arcos.Framer()
        self.plugged = False
        self.pass_downstream = True
        self.corrupt_remaining = 0
        self.corrupted = 0
        self.dropped_down = 0
        self.bytes_up = 0

    async def __aenter__(self) -> PtyFaultProxy:
        self.start()
        return self

    async def __aexit__(self, *exc: object) -> None:
        self.close()

    def start(self) -> None:
        self._up = os.open(self.upstream_path, os.O_RDWR | os.O_NOCTTY | os.O_NONBLOCK)
        tty.setraw(self._up)
        set_line_rate(self._up, 9600)
        asyncio.get_running_loop().add_reader(self._up, self._from_robot)
        self.replug()

    def close(self) -> None:
        self.unplug()
        if self._up >= 0:
            asyncio.get_running_loop().remove_reader(self._up)
            with contextlib.suppress(OSError):
                os.close(self._up)
            self._up = -1
        with contextlib.suppress(OSError):
            self.link_path.unlink()

    # ------------------------------------------------------------------ faults

    def unplug(self) -> None:
        """Pull the cable: close the client's pty master (its reads fail) and remove the path, as a
        pulled USB adapter's device node goes; the robot stays as it was."""
        if not self.plugged:
            return
        # A link left to the freed pty would lead to the next pty the kernel hands out (the lowest
        # free number): another process's emulator, which a client retrying the path would then share.
        with contextlib.suppress(OSError):
            self.link_path.unlink()
        asyncio.get_running_loop().remove_reader(self._master)
        for fd in (self._master, self._slave):
            with contextlib.suppress(OSError):
                os.close(fd)
        self._master = self._slave = -1
        self.plugged = False

    def replug(self) -> None:
        """Plug a cable in again: a fresh pty behind the same path."""
        self.unplug()
        self._master, self._slave = os.openpty()
        tty.setraw(self._slave)
        set_line_rate(self._slave, 9600)
        os.set_blocking(self._master, False)
        device = os.ttyname(self._slave)
        tmp = self.link_path.with_name(f".{self.link_path.name}.tmp")
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()
        tmp.symlink_to(device)
        tmp.replace(self.link_path)
        self._down_framer = arcos.Framer()
        asyncio.get_running_loop().add_reader(self._master, self._from_client)
        self.plugged = True

    def inject(self, data: bytes) -> None:
        """Bytes to the client as if from the robot (noise on the line)."""
        if self.plugged:
            self._to_client(data)

    def corrupt_next(self, n: int) -> None:
        """Flip a checksum bit in each of the robot's next `n` packets."""
        self.corrupt_remaining += n

    def stop_downstream(self) -> None:
        """The robot's packets stop reaching the client (it keeps running, and hears the client)."""
        self.pass_downstream = False

    def resume_downstream(self) -> None:
        self.pass_downstream = True

    # ------------------------------------------------------------------ forwarding

    def _from_client(self) -> None:
        try:
            data = os.read(self._master, 4096)
        except OSError:  # BlockingIOError included
            return
        if data and self._up >= 0:
            self.bytes_up += len(data)
            os.write(self._up, data)

    def _from_robot(self) -> None:
        try:
            data = os.read(self._up, 4096)
        except (BlockingIOError, OSError):
            return
        for packet in self._down_framer.feed(data):
            if not (self.plugged and self.pass_downstream):
                self.dropped_down += 1
                continue
            out = packet
            if self.corrupt_remaining > 0:
                self.corrupt_remaining -= 1
                self.corrupted += 1
                out = packet[:-1] + bytes((packet[-1] ^ 0x01,))
            self._to_client(out)

    def _to_client(self, data: bytes) -> None:
        with contextlib.suppress(BlockingIOError, OSError):
            os.write(self._master, data)


async def abandon_open_session(path: str | os.PathLike[str], *, switch_to_baud: int | None = None) -> None:
    """An earlier client: sync, OPEN, ENABLE (and HOSTBAUD), then go away without CLOSE."""
    client = RawPtyClient(path)
    client.open()
    try:
        await client.open_session(enable=True)
        client.send(arcos.Command.VEL, 100)
        if switch_to_baud is not None:
            client.send(arcos.Command.HOSTBAUD, arcos.BAUD_TO_CODE[switch_to_baud])
            await asyncio.sleep(0.01)
            client.set_baud(switch_to_baud)
            client.drain()
            await client.sip()  # the robot now talks at the new rate
    finally:
        client.close()
