"""The pose estimator on constructed scans: it follows the map, never leaps further than odometry can
err, finds the robot again after it moved unseen, gives up rather than hold the robot for ever, and
finds it in a saved map without a pose."""

from __future__ import annotations

import math
from pathlib import Path

import msgspec
import numpy as np
import pytest

from glassbot.config import LocalizationConfig, MapperConfig, Mount
from glassbot.localization import PoseEstimator, State
from glassbot.mapper import GridSpec, TransparentMapper
from glassbot.mapper.geometry import sensor_pose
from glassbot.mapper.mapset import load_map, save_map
from glassbot.mapper.restore import restore_mapper
from glassbot.types import Pose2D
from tests.mapper_scans import BEAMS, Segment, cast, scan
from tests.test_localization_matcher import ROOM

CFG = LocalizationConfig()
MOUNT = Mount()
SPEC = GridSpec.around(3.0, 2.0, 8.0, 6.0, 0.15)


SCAN_S = 0.04  # 25 Hz, as the emulated LMS100 runs


def seen_from(pose: Pose2D, segs: list[Segment] = ROOM, seed: int = 1, stamp: float = 0.0):  # type: ignore[no-untyped-def]
    """The scan the laser of a robot at `pose` returns."""
    return scan(cast(sensor_pose(pose, MOUNT), segs, np.random.default_rng(seed)), stamp)


def drive(config: LocalizationConfig = CFG) -> tuple[PoseEstimator, TransparentMapper, Pose2D]:
    """A drive through the room with exact odometry, mapped as the daemon does; the last pose."""
    mapper = TransparentMapper(SPEC, MapperConfig())
    est = PoseEstimator(SPEC, config, MOUNT, 0.5, 20.0)
    classes = mapper.classify()
    pose = Pose2D(0.8, 0.6, 0.3)
    for k in range(120):
        robot = est.locate(seen_from(pose, seed=k, stamp=k * SCAN_S), pose).pose
        sensor = sensor_pose(robot, MOUNT)
        mapper.update(seen_from(pose, seed=k), sensor, k > 0)
        mapper.classify(out=classes)
        est.update_map(seen_from(pose, seed=k), sensor, mapper, classes)
        pose = pose.compose(Pose2D(0.03, 0.0, 0.01))
    return est, mapper, pose


@pytest.fixture
def mapped() -> tuple[PoseEstimator, TransparentMapper, Pose2D]:
    return drive()


def test_with_exact_odometry_the_estimate_stays_on_it(
    mapped: tuple[PoseEstimator, TransparentMapper, Pose2D],
) -> None:
    est, _, last = mapped
    assert est.stats["matches"] > 80 and est.state == State.TRACKING
    c = est.correction
    assert math.hypot(c.x, c.y) < 0.02 and abs(math.degrees(c.theta)) < 0.5
    assert est.correction.compose(last).distance_to(last) < 0.02
    msgspec.json.encode(est.status())  # plain numbers: the control socket sends it as it is


def test_a_standing_robot_does_not_leap_further_than_its_odometry_can_err(
    mapped: tuple[PoseEstimator, TransparentMapper, Pose2D],
) -> None:
    est, _, last = mapped
    # The robot stands; its scans fit the map best 0.1 m on (another optimum of a changing map, or a
    # push). A standing P3-DX's encoders do not drift: the pose holds, until such scans have agreed
    # for `disagree_s`, when the robot is taken as moved unseen and searched for.
    off = last.compose(Pose2D(0.1, 0.0, 0.0))
    t0 = 10.0
    poses, k = [], 0
    while est.state == State.TRACKING and k < 100:
        located = est.locate(seen_from(off, seed=k, stamp=t0 + k * SCAN_S), last)
        poses.append(located.pose)
        k += 1
    assert est.state == State.RELOCALIZING and not located.trusted  # held while it searches
    assert (k - 1) * SCAN_S >= CFG.disagree_s and est.stats["beyond_reach"] == k
    assert max(p.distance_to(last) for p in poses) < 0.02  # no leap meanwhile
    found = est.locate(seen_from(off, seed=k, stamp=t0 + k * SCAN_S), last)
    assert found.trusted and est.matched and found.pose.distance_to(off) < 0.03


def test_after_driving_unmatched_the_correction_may_be_as_large_as_odometry_erred(
    mapped: tuple[PoseEstimator, TransparentMapper, Pose2D],
) -> None:
    est, _, last = mapped
    # Odometry drives 0.5 m on and back with nothing in sight (no echo: no match), and ends 0.08 m
    # short: more than a standing robot's reach, less than what 1 m of driving can err.
    odom = last
    for k in range(50):
        odom = odom.compose(Pose2D(0.02 if k < 25 else -0.02, 0.0, 0.0))
        est.locate(scan(np.zeros(BEAMS), 10.0 + k * SCAN_S), odom)
    true = last.compose(Pose2D(0.08, 0.0, 0.0))
    found = est.locate(seen_from(true, stamp=10.0 + 50 * SCAN_S), odom)
    assert found.trusted and est.matched and found.pose.distance_to(true) < 0.03
    assert est.stats["beyond_reach"] == 0


def test_after_unseen_motion_the_wide_search_finds_the_robot_again(
    mapped: tuple[PoseEstimator, TransparentMapper, Pose2D],
) -> None:
    est, _, last = mapped
    # Odometry says the robot is at `last`; it rolled 0.6 m on and turned 15° while nobody watched.
    true = last.compose(Pose2D(0.6, -0.2, math.radians(15.0)))
    tracked = est.locate(seen_from(true), last)
    assert tracked.trusted and tracked.pose.distance_to(true) > 0.5  # tracking alone does not jump so far
    est.relocalize("the base reconnected")
    found = est.locate(seen_from(true), last)
    assert found.trusted and est.matched and est.state == State.TRACKING
    assert found.pose.distance_to(true) < 0.03
    assert abs(math.degrees(found.pose.theta - true.theta)) < 1.0


def test_a_relocalisation_that_never_matches_gives_up_after_its_scans(
    mapped: tuple[PoseEstimator, TransparentMapper, Pose2D],
) -> None:
    est, _, last = mapped
    elsewhere = [Segment(-20, -20, 20, -20), Segment(-20, 20, 20, 20)]  # nothing like the room
    est.relocalize("the laser reconnected")
    verdicts = [est.locate(seen_from(last, elsewhere), last).trusted for _ in range(CFG.relocalize_scans)]
    assert verdicts == [False] * (CFG.relocalize_scans - 1) + [True]  # held, then odometry carries on
    assert est.state == State.TRACKING and est.stats["gave_up"] == 1


def test_a_saved_map_without_a_pose_is_searched_whole(
    mapped: tuple[PoseEstimator, TransparentMapper, Pose2D], tmp_path: Path
) -> None:
    est, mapper, _ = mapped
    save_map(tmp_path / "room", SPEC, mapper.classify(), {**mapper.layers(), **est.layers()}, False)
    saved = load_map(tmp_path / "room")
    assert saved.pose is None
    fresh_mapper = TransparentMapper(saved.grid, MapperConfig())
    assert restore_mapper(fresh_mapper, saved.layers) == []
    np.testing.assert_array_equal(fresh_mapper.classify(), saved.classes)
    fresh = PoseEstimator(saved.grid, CFG, MOUNT, 0.5, 20.0)
    fresh.restore(saved.layers, fresh_mapper, saved.classes)
    np.testing.assert_array_equal(fresh.map.target, est.map.target)
    fresh.search_globally(saved.classes, "no pose")
    true = Pose2D(4.2, 1.2, math.radians(-120.0))
    found = fresh.locate(seen_from(true), Pose2D())  # odometry knows nothing of the map
    assert found.trusted and fresh.state == State.TRACKING
    assert found.pose.distance_to(true) < 0.03
    assert abs(math.degrees(found.pose.theta - true.theta)) < 1.0


def test_a_symmetric_room_is_not_guessed_in() -> None:
    box = [Segment(0, 0, 6, 0), Segment(6, 0, 6, 4), Segment(6, 4, 0, 4), Segment(0, 4, 0, 0)]
    mapper = TransparentMapper(SPEC, MapperConfig())
    est = PoseEstimator(SPEC, CFG, MOUNT, 0.5, 20.0)
    classes = mapper.classify()
    half_turn = Pose2D(6.0, 4.0, math.pi)  # the box turned half round about its centre is the box
    pose = Pose2D(1.5, 2.0, 0.0)
    for k in range(60):
        for p in (pose, half_turn.compose(pose)):  # mapped alike from both sides
            s, sensor = seen_from(p, box, seed=k), sensor_pose(p, MOUNT)
            mapper.update(s, sensor, k > 0)
            mapper.classify(out=classes)
            est.update_map(s, sensor, mapper, classes)
        pose = pose.compose(Pose2D(0.02, 0.0, 0.0))
    est.search_globally(classes, "no pose")
    # From the turned pose the room looks the same: no answer, and the robot waits.
    assert est.locate(seen_from(Pose2D(2.0, 2.0, 0.0), box), Pose2D()).trusted is False
    assert est.state == State.GLOBAL


def test_a_pose_set_by_the_operator_is_refined_against_the_map(
    mapped: tuple[PoseEstimator, TransparentMapper, Pose2D],
) -> None:
    est, _, _ = mapped
    true = Pose2D(2.2, 2.6, math.radians(200.0))
    odom = Pose2D(7.0, -3.0, 1.0)  # whatever the odometry frame is now
    est.set_pose(Pose2D(2.4, 2.5, math.radians(190.0)), odom, "by hand")  # roughly
    found = est.locate(seen_from(true), odom)
    assert found.trusted and found.pose.distance_to(true) < 0.03


def test_switched_off_it_is_odometry() -> None:
    est, _, last = drive(msgspec.structs.replace(CFG, enabled=False))
    assert est.correction == Pose2D() and est.stats["matches"] == 0
    assert est.locate(seen_from(last), last).pose == last
