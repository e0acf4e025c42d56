"""Data recorded with another stack: a ROS 2 bag (MCAP, CDR) written here as ROS would write it, with
sensor_msgs/LaserScan, nav_msgs/Odometry and /tf_static, mapped by `glassbot replay`."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import pytest

from glassbot import cli
from glassbot.config import Mount
from glassbot.evaluation.simulate import record_drive
from glassbot.sim.laser import LaserParams
from glassbot.sim.world import World

ros2_writer = pytest.importorskip("mcap_ros2.writer")

pytestmark = pytest.mark.timeout(180)

SEP = "=" * 80 + "\n"
TIME = "MSG: builtin_interfaces/Time\nint32 sec\nuint32 nanosec\n"
HEADER = "MSG: std_msgs/Header\nbuiltin_interfaces/Time stamp\nstring frame_id\n"
VECTOR3 = "MSG: geometry_msgs/Vector3\nfloat64 x\nfloat64 y\nfloat64 z\n"
QUATERNION = "MSG: geometry_msgs/Quaternion\nfloat64 x\nfloat64 y\nfloat64 z\nfloat64 w\n"
LASER_SCAN = (
    "std_msgs/Header header\nfloat32 angle_min\nfloat32 angle_max\nfloat32 angle_increment\n"
    "float32 time_increment\nfloat32 scan_time\nfloat32 range_min\nfloat32 range_max\n"
    "float32[] ranges\nfloat32[] intensities\n" + SEP + HEADER + SEP + TIME
)
ODOMETRY = SEP.join(
    [
        "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\n"
        "geometry_msgs/TwistWithCovariance twist\n",
        HEADER,
        TIME,
        "MSG: geometry_msgs/PoseWithCovariance\ngeometry_msgs/Pose pose\nfloat64[36] covariance\n",
        "MSG: geometry_msgs/Pose\ngeometry_msgs/Point position\ngeometry_msgs/Quaternion orientation\n",
        "MSG: geometry_msgs/Point\nfloat64 x\nfloat64 y\nfloat64 z\n",
        QUATERNION,
        "MSG: geometry_msgs/TwistWithCovariance\ngeometry_msgs/Twist twist\nfloat64[36] covariance\n",
        "MSG: geometry_msgs/Twist\ngeometry_msgs/Vector3 linear\ngeometry_msgs/Vector3 angular\n",
        VECTOR3,
    ]
)
TF_MESSAGE = SEP.join(
    [
        "geometry_msgs/TransformStamped[] transforms\n",
        "MSG: geometry_msgs/TransformStamped\nstd_msgs/Header header\nstring child_frame_id\n"
        "geometry_msgs/Transform transform\n",
        HEADER,
        TIME,
        "MSG: geometry_msgs/Transform\ngeometry_msgs/Vector3 translation\n"
        "geometry_msgs/Quaternion rotation\n",
        VECTOR3,
        QUATERNION,
    ]
)
# The laser sits well ahead of the base here: a replay that ignored /tf_static would put every wall
# three cells off.
LASER_AHEAD_M = 0.45


def header(t: float, frame: str) -> dict[str, Any]:
    sec = math.floor(t)
    return {"stamp": {"sec": sec, "nanosec": round((t - sec) * 1e9)}, "frame_id": frame}


def quaternion(theta: float) -> dict[str, float]:
    return {"x": 0.0, "y": 0.0, "z": math.sin(theta / 2), "w": math.cos(theta / 2)}


def write_bag(path: Path, world: World) -> int:
    """The paper's first drive in env1, as a ROS robot would have logged it; returns the scan count."""
    rec = record_drive(
        world, "method1", seed=0, laser=LaserParams(), mount=Mount(x=LASER_AHEAD_M), rate_hz=25.0
    )
    t0 = 1_700_000_000.0  # ROS stamps are wall-clock time
    with path.open("wb") as f:
        w = ros2_writer.Writer(f)
        scan_schema = w.register_msgdef("sensor_msgs/msg/LaserScan", LASER_SCAN)
        odom_schema = w.register_msgdef("nav_msgs/msg/Odometry", ODOMETRY)
        tf_schema = w.register_msgdef("tf2_msgs/msg/TFMessage", TF_MESSAGE)
        mount = {
            "header": header(t0, "base_link"),
            "child_frame_id": "laser",
            "transform": {
                "translation": {"x": LASER_AHEAD_M, "y": 0.0, "z": 0.2},
                "rotation": quaternion(0.0),
            },
        }
        w.write_message("/tf_static", tf_schema, {"transforms": [mount]}, log_time=int(t0 * 1e9))
        start_inverse = world.start.inverse()
        for i, (robot, _, scan) in enumerate(rec):
            t = t0 + scan.stamp
            ns = int(t * 1e9)
            if i % 2 == 0:  # odometry at half the scan rate: the replay interpolates between readings
                p = start_inverse.compose(robot)  # the odom frame starts where the robot starts
                odom = {
                    "header": header(t, "odom"),
                    "child_frame_id": "base_link",
                    "pose": {
                        "pose": {
                            "position": {"x": p.x, "y": p.y, "z": 0.0},
                            "orientation": quaternion(p.theta),
                        },
                        "covariance": [0.0] * 36,
                    },
                    "twist": {
                        "twist": {
                            "linear": {"x": 0.0, "y": 0.0, "z": 0.0},
                            "angular": {"x": 0.0, "y": 0.0, "z": 0.0},
                        },
                        "covariance": [0.0] * 36,
                    },
                }
                w.write_message("/odom", odom_schema, odom, log_time=ns)
            ranges = [float(r) if r > 0 else math.inf for r in scan.ranges]
            msg = {
                "header": header(t, "laser"),
                "angle_min": scan.angle_min,
                "angle_max": scan.angle_max,
                "angle_increment": scan.angle_increment,
                "time_increment": 0.0,
                "scan_time": 0.04,
                "range_min": 0.05,
                "range_max": 20.0,
                "ranges": ranges,
                "intensities": [float(v) for v in scan.intensities] if scan.intensities is not None else [],
            }
            w.write_message("/scan", scan_schema, msg, log_time=ns + 1)
        w.finish()
    return len(rec)


def test_a_ros2_bag_is_mapped_by_glassbot(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    world = World.load("env1")
    bag = tmp_path / "robot.mcap"
    scans = write_bag(bag, world)
    out = tmp_path / "map"
    assert cli.main(["replay", str(bag), "--out", str(out), "--json"]) == 0
    result = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert result["source"] == "ros2"
    assert result["scans_decoded"] == result["scans_mapped"] == scans
    assert (out / "map.yaml").exists() and (out / "map.npz").exists()
    # Mapped where the world is: the walls and the pane of env1 (the odom frame is the start pose).
    assert cli.main(["eval", "--recording", str(bag), "--world", "env1", "--json"]) == 0
    score = json.loads(capsys.readouterr().out)
    assert score["f1"] > 0.6, score
    assert score["glass_recall"] > 0.3, score
