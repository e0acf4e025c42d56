"""A scripted drive through a world, scanned by the simulated LMS100, and fed to a mapper.

No device in the loop: the drive's true poses are sampled at the laser's scan rate, one sweep is cast
from each (sensor pose = robot pose ⊕ the lidar mount of the config), and the resulting `LaserScan`s
are kept, so that several mappers (raw, algorithm, each reading of the pseudo-code) can be fed the
very same scans. The mappers place the scans at the robot's true pose by default: exact odometry, the
mapper's best case, not the paper's robot's. With an `OdometryNoise` they place them where noisy
odometry says the robot was (the sweep itself is still cast from the true pose); `localized` replaces
those by the daemon's estimate, odometry corrected by matching each scan against the map so far.
"""

from __future__ import annotations

import dataclasses
import math
import random
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Protocol, TypeVar

import numpy as np

from glassbot.config import Config, DaemonConfig, MapperConfig, Mount
from glassbot.localization import PoseEstimator
from glassbot.mapper.factory import make_mapper
from glassbot.mapper.geometry import sensor_pose
from glassbot.mapper.grid import GridSpec
from glassbot.mapper.motion import MotionGate
from glassbot.mapper.near import NearRangeObstacles
from glassbot.mapping_pipeline import close_range_layer
from glassbot.sim.drives import Trajectory
from glassbot.sim.laser import LMS100_ANGLE_INCREMENT, LMS100_ANGLE_MIN, LaserModel, LaserParams
from glassbot.sim.robot import OdometryNoise, odometry_step
from glassbot.sim.world import World
from glassbot.types import LaserScan, Pose2D, wrap_angle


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
    robot: tuple[Pose2D, ...]  # the robot's pose of each scan as odometry reports it (true if exact)
    sensor: tuple[Pose2D, ...]  # where the mappers put the laser: robot ⊕ mount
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
    odometry: OdometryNoise | None = None,
) -> Recording:
    """Scan `world` along its drive `drive` (or along `trajectory`, e.g. another world's same drive).

    The laser is seeded by `seed` alone, so the same seed gives the same device (the same per-run
    bias) in every world: the glass room and its opaque twin are measured by one laser. `odometry`
    (seeded by `seed` too) makes the recorded poses odometry's instead of the true ones.
    """
    traj = trajectory if trajectory is not None else world.trajectory(drive, rate_hz)
    model = LaserModel(np.random.default_rng(seed), laser)
    believed = odometry_track(traj, odometry, seed) if odometry is not None and not odometry.zero else None
    robots: list[Pose2D] = []
    sensors: list[Pose2D] = []
    scans: list[LaserScan] = []
    phantoms = echoes = 0
    for i in range(len(traj)):
        robot = traj.pose(i)
        result = model.scan(world, sensor_pose(robot, mount))
        phantoms += int(np.count_nonzero(result.echo == 4))  # Echo.PHANTOM
        echoes += int(np.count_nonzero(result.ranges > 0))
        if believed is not None:
            robot = believed[i]
        robots.append(robot)
        sensors.append(sensor_pose(robot, mount))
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


@dataclass(frozen=True, slots=True)
class PoseError:
    """How far the poses the maps were built from are from the true ones, over a drive's scans."""

    mean_m: float
    max_m: float
    final_m: float
    heading_mean_deg: float
    heading_max_deg: float
    heading_final_deg: float

    @classmethod
    def of(cls, recording: Recording) -> PoseError:
        """The recording's robot poses (odometry's, or the matcher's) against its true trajectory."""
        true = list(recording.trajectory.poses())
        dist = np.array([p.distance_to(t) for p, t in zip(recording.robot, true, strict=True)])
        turn = np.degrees(
            [abs(wrap_angle(p.theta - t.theta)) for p, t in zip(recording.robot, true, strict=True)]
        )
        return cls(
            float(dist.mean()), float(dist.max()), float(dist[-1]),
            float(turn.mean()), float(turn.max()), float(turn[-1]),
        )  # fmt: skip

    def as_dict(self) -> dict[str, float]:
        return dataclasses.asdict(self)


def odometry_track(traj: Trajectory, noise: OdometryNoise, seed: int) -> list[Pose2D]:
    """Where odometry with error `noise` puts the robot at each pose of `traj`: the true motion from
    pose to pose, as the wheels measured it, integrated from the true start."""
    rng = random.Random(seed)
    pose = traj.pose(0)
    out = [pose]
    for i in range(1, len(traj)):
        step = traj.pose(i - 1).inverse().compose(traj.pose(i))  # in the robot's frame
        d = math.copysign(math.hypot(step.x, step.y), step.x)
        pose = odometry_step(pose, d, step.theta, noise, rng)
        out.append(pose)
    return out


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


def build_close_range(recording: Recording, spec: GridSpec, config: Config) -> NearRangeObstacles:
    """The daemon's close-range layer (echoes under D_min and in the stopping box's reach) over every
    scan of `recording`, placed from the sensor's pose as `build_map` places them."""
    near = close_range_layer(config, spec)
    for _, sensor, scan in recording:
        near.update(scan, sensor)
    return near


def localized(recording: Recording, spec: GridSpec, config: Config) -> Recording:
    """`recording` with the poses the daemon would estimate from its odometry: each scan matched
    against the map built so far (the daemon's mapper, `mapper.kind`, on `spec`), that map built from
    the corrected poses, as in `Daemon.step`."""
    mcfg = config.mapper
    mapper = make_mapper(spec, mcfg)
    estimator = PoseEstimator(spec, config.localization, config.lidar.mount, mcfg.d_min_m, mcfg.d_max_m)
    gate = MotionGate(
        config.daemon.motion_threshold_m, config.daemon.motion_threshold_rad, mcfg.moved_counts_rotation
    )
    classes = mapper.classify()
    robots: list[Pose2D] = []
    sensors: list[Pose2D] = []
    for odom, _, scan in recording:
        robot = estimator.locate(scan, odom).pose
        sensor = sensor_pose(robot, config.lidar.mount)
        mapper.update(scan, sensor, gate(odom))
        mapper.classify(out=classes)
        estimator.update_map(scan, sensor, mapper, classes)
        robots.append(robot)
        sensors.append(sensor)
    return dataclasses.replace(recording, robot=tuple(robots), sensor=tuple(sensors))
