"""The end-to-end demo: the simulator, the daemon and one mission past the glass, in one command.

The simulator runs in a thread of its own and serves both devices exactly as `glassbot sim` does;
the daemon runs here against them over TCP and a pty, and the mission is started through the
control socket, as `glassbot goto` would. The daemon cannot tell it from the robot.
"""

from __future__ import annotations

import asyncio
import contextlib
import math
import tempfile
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import msgspec
import numpy as np

from glassbot import log
from glassbot.config import Config
from glassbot.control_client import ControlClient
from glassbot.daemon import Daemon
from glassbot.sim.robot import OdometryNoise
from glassbot.sim.runner import Simulation, SimulationThread, daemon_config
from glassbot.sim.world import World
from glassbot.types import wrap_angle

_log = log.get_logger(__name__)

TERMINAL = ("succeeded", "failed", "aborted")


@dataclass(frozen=True, slots=True)
class DemoResult:
    result: str
    reason: str | None
    detail: str | None
    world: str
    goal_world: tuple[float, float]
    duration_s: float
    path_length_m: float
    replans: int
    collisions: int
    # The daemon's final pose estimate against the simulator's true pose, in the map frame.
    pose_error_m: float | None
    heading_error_deg: float | None
    map_files: list[str]
    picture: str | None
    recording: list[str]

    def summary(self) -> dict[str, Any]:
        return msgspec.to_builtins(self)  # type: ignore[no-any-return]


async def run_mission(
    daemon: Daemon,
    goal: tuple[float, float],
    timeout_s: float,
    on_status: Callable[[dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """Start a mission through the control socket and follow it to its end; returns the last status."""
    async with asyncio.timeout(timeout_s):
        await daemon.lidar.up.wait()
        await daemon.base.up.wait()
        async with ControlClient(daemon.control.path) as client:
            started = await client.call("mission.start", x=goal[0], y=goal[1])
        return await follow_mission(daemon, started["id"], on_status)


async def follow_mission(
    daemon: Daemon, mission_id: str, on_status: Callable[[dict[str, Any]], None] | None = None
) -> dict[str, Any]:
    """The status events of mission `mission_id` until it ends; returns the last."""
    async with ControlClient(daemon.control.path) as client:
        async for event in client.events():
            status: dict[str, Any] = event["params"]
            if on_status is not None:
                on_status(status)
            mission = status.get("mission") or {}
            if mission.get("id") == mission_id and mission.get("state") in TERMINAL:
                return status
    raise AssertionError("unreachable")  # pragma: no cover (the event stream does not end)


async def demo(
    cfg: Config,
    world: World,
    goal_name: str | None,
    out_dir: Path,
    *,
    rate: float = 1.0,
    seed: int = 0,
    odometry: OdometryNoise | None = None,
    timeout_s: float = 300.0,
    on_status: Callable[[dict[str, Any]], None] | None = None,
) -> DemoResult:
    goal_pose = world.goals[goal_name] if goal_name else next(iter(world.goals.values()))
    await asyncio.to_thread(out_dir.mkdir, parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix="glassbot-demo-") as tmp:
        run_dir = Path(tmp)
        sim = Simulation(
            world,
            rate=rate,
            seed=seed,
            mount=cfg.lidar.mount,
            robot=cfg.robot,
            base_pty=run_dir / "p3dx",
            odometry_noise=odometry,
        )
        async with SimulationThread(sim) as eps:
            dcfg = daemon_config(cfg, eps, out_dir, mission_timeout_s=timeout_s)
            daemon = Daemon(dcfg, socket_path=run_dir / "control.sock", state_dir=out_dir)
            goal = sim.world_to_odometry(goal_pose.x, goal_pose.y)
            runner = asyncio.create_task(daemon.run())
            follow = asyncio.create_task(run_mission(daemon, goal, timeout_s + 30.0, on_status))
            try:
                # A daemon that cannot start (a live-view port in use) ends the demo with its error.
                await asyncio.wait({runner, follow}, return_when=asyncio.FIRST_COMPLETED)
                if not follow.done():
                    follow.cancel()
                    runner.result()
                status = await follow
                error = await settled_pose_error(daemon, sim)
            finally:
                daemon.stopping.set()
                # A daemon that does not stop in time is reported; one that failed (its map not
                # saved, say) raises here, not silently.
                try:
                    await asyncio.wait_for(runner, 15.0)
                except TimeoutError:
                    _log.error("the daemon did not stop within 15 s")
            mission = status["mission"]
            picture = await asyncio.to_thread(draw, out_dir / "demo.png", sim, daemon, mission)
            return DemoResult(
                result=mission["state"],
                reason=mission.get("reason"),
                detail=mission.get("detail"),
                world=world.name,
                goal_world=(goal_pose.x, goal_pose.y),
                duration_s=round(mission["elapsed_s"], 2),
                path_length_m=round(sim.trail.length(), 2),
                replans=int(mission["replans"]),
                collisions=sim.collisions,
                pose_error_m=None if error is None else round(error[0], 4),
                heading_error_deg=None if error is None else round(error[1], 3),
                map_files=[str(out_dir / f"map.{ext}") for ext in ("yaml", "pgm", "npz")],
                picture=None if picture is None else str(picture),
                recording=daemon.viz.files,
            )


async def settled_pose_error(
    daemon: Daemon, sim: Simulation, within_s: float = 5.0
) -> tuple[float, float] | None:
    """`pose_error` once the robot stands and the daemon has seen it standing (a few scans later): a
    moving robot's estimate is as old as its last SIP, up to 100 ms of motion."""
    robot = sim.robot
    with contextlib.suppress(TimeoutError):
        async with asyncio.timeout(within_s):
            while robot.v != 0.0 or robot.omega != 0.0:  # noqa: ASYNC110 (the simulator's thread)
                await asyncio.sleep(0.02)
            seen = daemon.scans + 3
            while daemon.scans < seen:  # noqa: ASYNC110
                await asyncio.sleep(0.02)
    return pose_error(daemon, sim)


def pose_error(daemon: Daemon, sim: Simulation) -> tuple[float, float] | None:
    """(metres, degrees) from the daemon's pose estimate to the simulator's true pose, in the map frame
    (the odometry frame of the first connection: the world's start pose is its origin)."""
    estimate = daemon.pose()
    if estimate is None:
        return None
    sim.robot.advance_to(sim.clock.now())
    true = sim.world.start.inverse().compose(sim.robot.true_pose)
    return estimate.distance_to(true), abs(math.degrees(wrap_angle(estimate.theta - true.theta)))


def draw(path: Path, sim: Simulation, daemon: Daemon, mission: dict[str, Any]) -> Path | None:
    """The world, the path driven and the map the daemon built, in one picture (None without matplotlib)."""
    from glassbot.sim.drives import Trajectory  # noqa: PLC0415
    from glassbot.sim.render import RenderError, map_cells, render  # noqa: PLC0415

    poses = sim.trail.poses or [sim.world.start]
    trail = Trajectory(
        np.arange(len(poses), dtype=np.float64),
        np.array([p.x for p in poses]),
        np.array([p.y for p in poses]),
        np.array([p.theta for p in poses]),
    )
    title = (
        f"{sim.world.name}: {mission['state']} in {mission['elapsed_s']:.0f} s, "
        f"{sim.trail.length():.1f} m, {mission['replans']} replans, {sim.collisions} collisions"
    )
    try:
        return render(
            path,
            sim.world,
            trajectory=trail,
            cells=map_cells(daemon.classes, daemon.grid, sim.world.start),
            title=title,
        )
    except RenderError as err:
        _log.warning("no picture", error=str(err))
        return None
