"""`glassbot replay`: a recording (glassbot's MCAP, or a ROS 2 bag) mapped again, offline.

glassbot's recordings go through the daemon's codecs, pose buffer and mapper (`engine.Replay`); with
the recording's own config (the default) the map comes out as the daemon saved it. Needs the `viz`
extra (the `mcap` readers).
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from glassbot.config import Config
from glassbot.mapsnapshot import MapSnapshot
from glassbot.replay.engine import Replay, ReplayStats
from glassbot.replay.recording import RecordingError, read, recorded_config, recording_files

__all__ = ["RecordingError", "Replay", "ReplayStats", "recorded_config", "recording_files", "replay", "save"]


def replay(files: Sequence[Path], cfg: Config) -> Replay:
    r = Replay(cfg)
    for item in read(files):
        r.feed(item)
    r.finish()
    return r


def save(r: Replay, out_dir: Path, *, render: bool = False, title: str = "") -> list[Path]:
    """The map files (as the daemon saves its snapshot) and, with `render`, map.png."""
    out_dir.mkdir(parents=True, exist_ok=True)
    classes, layers = r.pipeline.snapshot()
    written = MapSnapshot(r.pipeline.grid, classes, layers, r.cfg.planner.candidates_blocked).write(
        out_dir / "map"
    )
    if render:
        from glassbot.replay.picture import render_map  # noqa: PLC0415 (matplotlib)

        written.append(render_map(out_dir / "map.png", classes, r.pipeline.grid, r.trail, title))
    return written
