"""One world, one clock, two devices: the simulated robot behind an LMS100 and a P3-DX emulator.

`Simulation` is what `glassbot sim` serves and what the demo and the end-to-end tests drive: the
daemon reaches it over a real TCP socket (the laser) and a real pty or TCP port (the base), exactly
as it reaches the hardware. `SimulationThread` runs one in a background thread with its own event
loop, so a test or the demo can run the daemon in the foreground loop beside it.
"""

from __future__ import annotations

import asyncio
import contextlib
import itertools
import os
import tempfile
import threading
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType

import msgspec
import numpy as np

from glassbot import log
from glassbot.config import Config, Mount, RobotConfig
from glassbot.sim.clock import SimClock
from glassbot.sim.laser import LaserModel, LaserParams, WorldScanSource
from glassbot.sim.lms100_emulator import Lms100Emulator
from glassbot.sim.p3dx_emulator import DEFAULT_SERIAL, P3dxEmulator
from glassbot.sim.robot import OdometryNoise, SimRobot
from glassbot.sim.world import World
from glassbot.types import Pose2D

_log = log.get_logger(__name__)


@dataclass(frozen=True, slots=True)
class Endpoints:
    """Where the emulated devices listen."""

    lidar_host: str
    lidar_port: int
    base_url: str  # a pty path or tcp://host:port, as `base.port` in the config takes it


@dataclass(slots=True)
class Trail:
    """The robot's true path, sampled at each scan (for pictures and the demo's summary)."""

    poses: list[Pose2D] = field(default_factory=list)

    def add(self, pose: Pose2D) -> None:
        if not self.poses or self.poses[-1].distance_to(pose) > 0.01:
            self.poses.append(pose)

    def length(self) -> float:
        return sum(a.distance_to(b) for a, b in itertools.pairwise(self.poses))


class Simulation:
    def __init__(
        self,
        world: World,
        *,
        rate: float = 1.0,
        seed: int = 0,
        mount: Mount | None = None,
        lidar_host: str = "127.0.0.1",
        lidar_port: int = 0,
        base_pty: str | Path | None = None,
        base_port: int | None = None,
        laser: LaserParams | None = None,
        odometry_noise: OdometryNoise | None = None,
        lidar_boot_delay: float = 0.0,
        lidar_settle_delay: float = 0.2,
        base_serial: str = DEFAULT_SERIAL,
        robot: RobotConfig | None = None,
    ) -> None:
        if base_pty is None and base_port is None:
            base_port = 0
        self.world = world
        self.clock = SimClock(rate)
        self.mount = mount if mount is not None else Mount()
        footprint = robot if robot is not None else RobotConfig()  # what touches walls: `robot:`
        self.robot = SimRobot(
            world.start,
            seed=seed,
            noise=odometry_noise,
            collides=lambda pose: world.footprint_collides(pose, footprint),
        )
        self.trail = Trail()
        self.scan_source = WorldScanSource(
            world, LaserModel(np.random.default_rng(seed), laser), self._pose_now, self.mount
        )
        self.lidar = Lms100Emulator(
            self.scan_source,
            self.clock,
            lidar_host,
            lidar_port,
            boot_delay=lidar_boot_delay,
            settle_delay=lidar_settle_delay,
        )
        self.base = P3dxEmulator(
            self.robot, self.clock, pty_path=base_pty, tcp_port=base_port, serial_number=base_serial
        )
        self._base_pty = base_pty

    def _pose_now(self) -> Pose2D:
        # The base emulator steps the robot on its own tick; catch up to the sweep's time first
        # (through its firmware, whose watchdog may stop the robot on the way).
        self.base.firmware.advance_to(self.clock.now())
        pose = self.robot.true_pose
        self.trail.add(pose)
        return pose

    @property
    def endpoints(self) -> Endpoints:
        if self._base_pty is not None:
            base_url = str(self._base_pty)
        else:
            host, port = self.base.tcp_address
            base_url = f"tcp://{host}:{port}"
        return Endpoints(self.lidar.host, self.lidar.port, base_url)

    @property
    def collisions(self) -> int:
        return self.robot.collisions

    def world_to_odometry(self, x: float, y: float) -> tuple[float, float]:
        """A world point in the odometry frame that the daemon maps in (the robot's start is its origin)."""
        p = self.world.start.inverse().compose(Pose2D(x, y))
        return p.x, p.y

    async def start(self) -> None:
        # Compile the ray tracer and the collision test now (seconds on a cold numba cache), not inside
        # the first sweep or step, where they would stall a device and look like a dead link.
        await asyncio.to_thread(compile_kernels, self.world)
        await asyncio.to_thread(self.robot.collides or (lambda pose: False), self.world.start)
        await self.lidar.start()
        try:
            await self.base.start()
        except BaseException:
            await self.lidar.close()
            raise
        _log.info(
            "simulation running", world=self.world.name, rate=self.clock.rate, **vars_of(self.endpoints)
        )

    async def close(self) -> None:
        with contextlib.suppress(Exception):
            await self.base.close()
        with contextlib.suppress(Exception):
            await self.lidar.close()

    async def __aenter__(self) -> Simulation:
        await self.start()
        return self

    async def __aexit__(
        self, et: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None
    ) -> None:
        await self.close()


# A Unix socket's path must fit sun_path (108 bytes with its NUL on Linux).
MAX_SOCKET_PATH = 107


def control_socket_in(run_dir: Path) -> Path:
    """`run_dir`/control.sock, or, where that path is too long for a Unix socket, a per-user one in
    $XDG_RUNTIME_DIR (else the temp dir) named after `run_dir`."""
    path = run_dir / "control.sock"
    if len(os.fsencode(path)) <= MAX_SOCKET_PATH:
        return path
    where = Path(os.environ.get("XDG_RUNTIME_DIR") or tempfile.gettempdir())
    return where / f"glassbot-{os.getuid()}-{zlib.crc32(os.fsencode(run_dir)):08x}.sock"


def daemon_config(
    base: Config, eps: Endpoints, run_dir: Path, mission_timeout_s: float | None = None
) -> Config:
    """`base` pointed at the simulator's devices, with the control socket and the saved map in
    `run_dir` (a directory the user can write, unlike /run/glassbot)."""
    r = msgspec.structs.replace
    daemon = r(base.daemon, socket_path=str(control_socket_in(run_dir)), state_dir=str(run_dir))
    if mission_timeout_s is not None:
        daemon = r(daemon, mission_timeout_s=mission_timeout_s)
    return r(
        base,
        lidar=r(base.lidar, host=eps.lidar_host, port=eps.lidar_port),
        base=r(base.base, port=eps.base_url),
        daemon=daemon,
    )


def vars_of(endpoints: Endpoints) -> dict[str, object]:
    return {"lidar": f"{endpoints.lidar_host}:{endpoints.lidar_port}", "base": endpoints.base_url}


class SimulationThread:
    """A `Simulation` in a thread of its own: ``with SimulationThread(sim) as eps: …``.

    From a coroutine use ``async with``: starting and joining the thread then happen off the loop.
    """

    def __init__(self, sim: Simulation, start_timeout: float = 10.0) -> None:
        self.sim = sim
        self._start_timeout = start_timeout
        self._loop: asyncio.AbstractEventLoop | None = None
        self._thread: threading.Thread | None = None
        self._ready = threading.Event()
        self._stop: asyncio.Event | None = None
        self._error: BaseException | None = None

    def __enter__(self) -> Endpoints:
        self._thread = threading.Thread(target=self._main, name="glassbot-sim", daemon=True)
        self._thread.start()
        if not self._ready.wait(self._start_timeout):
            raise TimeoutError(f"the simulation did not start within {self._start_timeout} s")
        if self._error is not None:
            raise RuntimeError(f"the simulation failed to start: {self._error}") from self._error
        return self.sim.endpoints

    def __exit__(
        self, et: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.stop()

    async def __aenter__(self) -> Endpoints:
        return await asyncio.to_thread(self.__enter__)

    async def __aexit__(
        self, et: type[BaseException] | None, e: BaseException | None, tb: TracebackType | None
    ) -> None:
        await asyncio.to_thread(self.stop)

    def stop(self) -> None:
        if self._loop is not None and self._stop is not None and self._loop.is_running():
            self._loop.call_soon_threadsafe(self._stop.set)
        if self._thread is not None:
            self._thread.join(10.0)

    def _main(self) -> None:
        async def run() -> None:
            self._loop = asyncio.get_running_loop()
            self._stop = asyncio.Event()
            try:
                await self.sim.start()
            except BaseException as err:
                self._error = err
                self._ready.set()
                return
            self._ready.set()
            try:
                await self._stop.wait()
            finally:
                await self.sim.close()

        asyncio.run(run())


def compile_kernels(world: World | None = None) -> None:
    """Compile (or load from numba's cache) the simulator's kernels: the laser's ray tracer and the
    collision tests. A compile holds the GIL for up to a second: every thread's loop stalls, so
    callers do this before any loop that must keep time (the tests once, at the start)."""
    w = world if world is not None else World.load("env1")
    LaserModel(np.random.default_rng(0)).scan(w, w.start)
    w.footprint_collides(w.start, RobotConfig())
    w.collides(w.start, 0.25)
