"""MCAP files read record by record, in the order they were written (not by log time).

The order is the daemon's: a scan's bytes come before the record that says the map took it. A file
cut short (the writer was killed, the disk filled) is read up to its last complete chunk; the cut is
reported, not raised. Several files (a rotated recording) read as one stream.
"""

from __future__ import annotations

import json
import struct
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mcap.exceptions import McapError
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader

from glassbot import config
from glassbot.config import Config
from glassbot.viz import topics


@dataclass(frozen=True, slots=True)
class Record:
    """One message, with what is needed to decode it."""

    topic: str
    message_encoding: str
    schema: Schema | None
    data: bytes
    log_time: int

    @property
    def schema_name(self) -> str:
        return self.schema.name if self.schema is not None else ""

    def json(self) -> Any:
        return json.loads(self.data)


@dataclass(frozen=True, slots=True)
class Meta:
    name: str
    values: dict[str, str]


@dataclass(frozen=True, slots=True)
class Cut:
    """The file ends inside a record: everything before it was read."""

    path: Path
    error: str


class RecordingError(config.ConfigError):
    """A file that is not an MCAP recording at all (a usage error, exit 2)."""


def recording_files(paths: Sequence[str | Path]) -> list[Path]:
    """The files named, a directory standing for its *.mcap files in name order (= time order)."""
    files: list[Path] = []
    for p in map(Path, paths):
        if p.is_dir():
            found = sorted(p.glob("*.mcap"))
            if not found:
                raise RecordingError(f"{p}: no .mcap files in this directory")
            files += found
        elif not p.exists():
            raise RecordingError(f"{p}: no such file")
        else:
            files.append(p)
    return files


def read(paths: Sequence[Path]) -> Iterator[Record | Meta | Cut]:
    for path in paths:
        with path.open("rb") as f:
            if f.read(8) != b"\x89MCAP0\r\n":
                raise RecordingError(f"{path}: not an MCAP file")
            f.seek(0)
            schemas: dict[int, Schema] = {}
            channels: dict[int, Channel] = {}
            try:
                for rec in StreamReader(f, validate_crcs=True).records:
                    if isinstance(rec, Message):
                        ch = channels.get(rec.channel_id)
                        if ch is not None:
                            schema = schemas.get(ch.schema_id)
                            yield Record(ch.topic, ch.message_encoding, schema, rec.data, rec.log_time)
                    elif isinstance(rec, Schema):
                        schemas[rec.id] = rec
                    elif isinstance(rec, Channel):
                        channels[rec.id] = rec
                    elif isinstance(rec, Metadata):
                        yield Meta(rec.name, dict(rec.metadata))
            # A record cut short surfaces as one of these, depending on where the cut fell.
            except (McapError, ValueError, EOFError, RuntimeError, struct.error) as err:
                yield Cut(path, f"{type(err).__name__}: {err}")


def recorded_config(paths: Sequence[Path]) -> Config | None:
    """The config a glassbot recording was made with (its first metadata record), None for others."""
    for item in read(paths[:1]):
        if isinstance(item, Meta) and item.name == topics.METADATA_NAME and "config" in item.values:
            return config.from_mapping(json.loads(item.values["config"]), f"{paths[0]} (recorded config)")
        if isinstance(item, Record):
            break
    return None
