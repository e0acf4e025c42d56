"""What the daemon calls, and the stand-in that does nothing when the live view and recording are off."""

from __future__ import annotations

from typing import TYPE_CHECKING, Protocol

import msgspec

from glassbot.config import Config, ConfigError
from glassbot.types import LaserScan, Odometry, Pose2D, RawTap

if TYPE_CHECKING:
    from glassbot.daemon import Daemon
    from glassbot.mapping_pipeline import MapStep

INSTALL_HINT = "pip install 'glassbot[viz]' (or: pip install foxglove-sdk mcap)"


class VizError(ConfigError):
    """The live view or the recording was asked for and cannot run (missing package, port, disk)."""


class Viz(Protocol):
    """The daemon's hooks. None of them may block the loop for long or raise."""

    def start(self) -> None:
        """Listen and open the recording (raises VizError when it cannot)."""

    def close(self) -> None:
        """Stop listening; finish the recording's file."""

    def tap(self, device: str) -> RawTap | None:
        """A tap for a new driver instance of `device` ("lidar" or "base"): one device session."""

    def mapped(self, step: MapStep) -> None:
        """The map took this scan."""

    def scan(self, scan: LaserScan) -> None:
        """A scan went through a step (after its command was sent)."""

    def odometry(self, odo: Odometry, pose: Pose2D, odom_to_map: Pose2D, correction: Pose2D) -> None:
        """The daemon took an odometry reading: `pose` is it chained across base sessions by
        `odom_to_map` (what a replay chains again), `correction` the scan matcher's map ← that chain;
        the robot in the map frame is `correction ∘ pose`."""

    async def run(self, daemon: Daemon) -> None:
        """The slow channels (map, panes, path, status) and the recording's flushes, until cancelled."""

    @property
    def files(self) -> list[str]:
        """The recording's files so far."""


class NullViz:
    def start(self) -> None:
        pass

    def close(self) -> None:
        pass

    def tap(self, device: str) -> RawTap | None:
        return None

    def mapped(self, step: MapStep) -> None:
        pass

    def scan(self, scan: LaserScan) -> None:
        pass

    def odometry(self, odo: Odometry, pose: Pose2D, odom_to_map: Pose2D, correction: Pose2D) -> None:
        pass

    async def run(self, daemon: Daemon) -> None:
        return

    @property
    def files(self) -> list[str]:
        return []


def with_viz(cfg: Config, foxglove_port: int | None, record: str | None) -> Config:
    """`cfg` with the live view on at `foxglove_port` and the recording at `record` (None: as it was)."""
    r = msgspec.structs.replace
    v = cfg.viz
    if foxglove_port is not None:
        v = r(v, foxglove=r(v.foxglove, enabled=True, port=foxglove_port))
    if record is not None:
        v = r(v, record=r(v.record, path=record))
    return r(cfg, viz=v)


def open_viz(cfg: Config) -> Viz:
    """The hooks `cfg.viz` asks for: a do-nothing stand-in when the live view and recording are off."""
    if not cfg.viz.foxglove.enabled and cfg.viz.record.path is None:
        return NullViz()
    try:
        from glassbot.viz.live import FoxgloveViz  # noqa: PLC0415 (optional dependency)
    except ImportError as err:
        wanted = "viz.foxglove.enabled" if cfg.viz.foxglove.enabled else "viz.record.path"
        raise VizError(f"{wanted} needs the package {err.name or 'foxglove'}: {INSTALL_HINT}") from None
    return FoxgloveViz(cfg)
