"""MCAP files of every channel of a foxglove Context, rotated by size, readable after a kill.

The writer (foxglove-sdk's) writes chunked MCAP: a chunk is complete in the file once it is closed,
and a chunk still open when the process dies is lost. So chunks are small and closed and flushed
every `flush_interval_s`: a daemon killed with SIGKILL leaves a file that reads up to at most that
long before the kill (`glassbot replay` stops at the cut, and says so). LZ4, not zstd: a chunk is
compressed on the daemon's loop, and LZ4 takes a fraction of the time.

`target` is a directory (each file named by its UTC start time) or a file ending in `.mcap` (its
rotations are `NAME.1.mcap`, `NAME.2.mcap`, ...).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import foxglove
from foxglove.mcap import MCAPCompression, MCAPWriteOptions, MCAPWriter

from glassbot import log
from glassbot.viz import topics

_log = log.get_logger(__name__)

CHUNK_BYTES = 256 * 1024


class Recorder:
    def __init__(
        self,
        target: Path,
        ctx: foxglove.Context,
        *,
        max_bytes: int,
        flush_interval_s: float,
        metadata: dict[str, str],
    ) -> None:
        self.target = target
        self._ctx = ctx
        self.max_bytes = max_bytes
        self.flush_interval_s = flush_interval_s
        self._metadata = metadata
        self._writer: MCAPWriter | None = None
        self._flushed_at = -math.inf
        self.files: list[Path] = []

    @property
    def path(self) -> Path | None:
        return self.files[-1] if self._writer is not None else None

    def open(self) -> None:
        """The first file (raises OSError when it cannot be created)."""
        self._open_next()

    def _next_path(self) -> Path:
        t = self.target
        if t.suffix == ".mcap":
            t.parent.mkdir(parents=True, exist_ok=True)
            return t if not self.files else t.with_name(f"{t.stem}.{len(self.files)}.mcap")
        t.mkdir(parents=True, exist_ok=True)
        name = time.strftime("glassbot-%Y%m%dT%H%M%SZ", time.gmtime())
        path, n = t / f"{name}.mcap", 1
        while path.exists() or path in self.files:
            path, n = t / f"{name}-{n}.mcap", n + 1
        return path

    def _open_next(self) -> None:
        path = self._next_path()
        options = MCAPWriteOptions(
            compression=MCAPCompression.Lz4, chunk_size=CHUNK_BYTES, profile=topics.PROFILE
        )
        try:
            writer = foxglove.open_mcap(path, allow_overwrite=True, context=self._ctx, writer_options=options)
        except Exception as err:  # the SDK raises its own error types for I/O failures
            raise OSError(f"cannot write {path}: {err}") from None
        part = {"part": str(len(self.files)), "previous": self.files[-1].name if self.files else ""}
        writer.write_metadata(topics.METADATA_NAME, {**self._metadata, **part})
        old, self._writer = self._writer, writer
        self.files.append(path)
        if old is not None:
            old.close()  # after the new one took over: no message falls between the two files
        self._flushed_at = -math.inf
        _log.info("recording", file=str(path))

    def tick(self, now: float) -> None:
        """Close the open chunk every flush interval; start the next file past the size limit."""
        writer = self._writer
        if writer is None or now - self._flushed_at < self.flush_interval_s:
            return
        try:
            writer.flush()
            self._flushed_at = now
            if self.files[-1].stat().st_size >= self.max_bytes:
                self._open_next()
        except Exception as err:  # a full disk must not stop the robot: the recording stops
            _log.error("recording stopped", error=str(err), file=str(self.files[-1]))
            self.close()

    def close(self) -> None:
        writer, self._writer = self._writer, None
        if writer is None:
            return
        try:
            writer.close()
        except Exception as err:
            _log.error("could not finish the recording", error=str(err), file=str(self.files[-1]))
        else:
            _log.info("recording closed", files=[str(p) for p in self.files])
