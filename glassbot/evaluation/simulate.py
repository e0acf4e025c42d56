"""A scripted drive through a world, scanned by the simulated LMS100, and fed to a mapper.

No device in the loop: the drive's true poses are sampled at the laser's scan rate, one sweep is cast
from each (sensor pose = robot pose ⊕ the lidar mount of the config), and the resulting `LaserScan`s
are kept, so that several mappers (raw, algorithm, each reading of the pseudo-code) can be fed the
very same scans. The robot's pose is its true pose: the simulated odometry is exact here, which is
the mapper's best case, not the paper's robot's.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Protocol, TypeVar

import numpy as np

from glassbot.config import DaemonConfig, MapperConfig, Mount
from glassbot.mapper.geometry import sensor_pose
from glassbot.mapper.grid import GridSpec
from glassbot.mapper.motion import MotionGate
from glassbot.sim.drives import Trajectory
from glassbot.sim.laser import LMS100_ANGLE_INCREMENT, LMS100_ANGLE_MIN, LaserModel, LaserParams
from glassbot.sim.world import World
from glassbot.types import LaserScan, Pose2D


class Mapper(Protocol):
    """What `RawMapper` and `TransparentMapper` have in common."""

    def update(self, scan: LaserScan, sensor_pose: Pose2D, moved: bool) -> None: ...


M = TypeVar("M", bound=Mapper)


@dataclass(frozen=True, slots=True)
class Recording:
    """The scans of one drive, with the poses they were taken from."""

    world: str
    drive: str
    trajectory: Trajectory
    robot: tuple[Pose2D, ...]  # true robot pose of each scan (what exact odometry reports)
    sensor: tuple[Pose2D, ...]  # the laser's pose: robot ⊕ mount
    scans: tuple[LaserScan, ...]
    phantom_echoes: int  # reported echoes that came from a reflected path (the laser model knows)
    echoes: int  # reported echoes in all

    def __len__(self) -> int:
        return len(self.scans)

    def __iter__(self) -> Iterator[tuple[Pose2D, Pose2D, LaserScan]]:
        return iter(zip(self.robot, self.sensor, self.scans, strict=True))


def record_drive(
    world: World,
    drive: str,
    *,
    seed: int,
    laser: LaserParams,
    mount: Mount,
    rate_hz: float,
    trajectory: Trajectory | None = None,
) -> Recording:
    """Scan `world` along its drive `drive` (or along `trajectory`, e.g. another world's same drive).

    The laser is seeded by `seed` alone, so the same seed gives the same device (the same per-run
    bias) in every world: the glass room and its opaque twin are measured by one laser.
    """
    traj = trajectory if trajectory is not None else world.trajectory(drive, rate_hz)
    model = LaserModel(np.random.default_rng(seed), laser)
    robots: list[Pose2D] = []
    sensors: list[Pose2D] = []
    scans: list[LaserScan] = []
    phantoms = echoes = 0
    for i in range(len(traj)):
        robot = traj.pose(i)
        sensor = sensor_pose(robot, mount)
        result = model.scan(world, sensor)
        phantoms += int(np.count_nonzero(result.echo == 4))  # Echo.PHANTOM
        echoes += int(np.count_nonzero(result.ranges > 0))
        robots.append(robot)
        sensors.append(sensor)
        scans.append(
            LaserScan(
                ranges=result.ranges,
                angle_min=LMS100_ANGLE_MIN,
                angle_increment=LMS100_ANGLE_INCREMENT,
                stamp=float(traj.t[i]),
                intensities=result.rssi,
                scan_counter=i,
                telegram_counter=i,
                scan_period=1.0 / rate_hz,
            )
        )
    return Recording(world.name, drive, traj, tuple(robots), tuple(sensors), tuple(scans), phantoms, echoes)


def build_map(
    recording: Recording,
    factory: Callable[[GridSpec, MapperConfig], M],
    spec: GridSpec,
    mapper: MapperConfig,
    daemon: DaemonConfig,
) -> M:
    """Feed every scan to a new mapper as the daemon does: `moved` (Alg. 1 l.8) from the motion gate
    with the daemon's thresholds, on the robot's pose; the scan placed from the sensor's pose."""
    m = factory(spec, mapper)
    gate = MotionGate(daemon.motion_threshold_m, daemon.motion_threshold_rad, mapper.moved_counts_rotation)
    for robot, sensor, scan in recording:
        m.update(scan, sensor, gate(robot))
    return m
