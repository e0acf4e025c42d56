"""The retry policy of missions without a plan, on a clock the test plays (times passed in)."""

from __future__ import annotations

import numpy as np

from glassbot.mapper import GridSpec
from glassbot.planner import GoalBlocked, OutsideGrid, StartBlocked, Unreachable
from glassbot.replanning import ObstacleAge, Outcome, PlanRetry, RefusedWay, goal_clearance, is_final

UNREACHABLE = Unreachable("no way round", start=(0.0, 0.0), goal=(3.0, 0.0))
BOXED_IN = StartBlocked("boxed in", xy=(0.0, 0.0), cell=(5, 5))
IN_A_WALL = GoalBlocked("in a wall", xy=(3.0, 0.0), cell=(5, 25), in_inflation=False, blockers=((5, 25),))
OFF_THE_MAP = OutsideGrid("off the map", xy=(99.0, 0.0), cell=(5, 700))


def test_a_passing_failure_waits_until_the_limit_then_fails_with_the_last_error() -> None:
    retry = PlanRetry(limit_s=15.0)
    assert retry.failed(BOXED_IN, 100.0, final=False) is Outcome.WAITING
    assert retry.waiting_since == 100.0
    assert retry.failed(UNREACHABLE, 107.0, final=False) is Outcome.WAITING
    assert retry.waited(110.0) == 10.0
    assert retry.failed(UNREACHABLE, 114.9, final=False) is Outcome.WAITING
    assert retry.failed(UNREACHABLE, 115.0, final=False) is Outcome.FAILED
    assert retry.last_error is UNREACHABLE


def test_a_plan_ends_the_wait_and_a_later_failure_waits_afresh() -> None:
    retry = PlanRetry(limit_s=15.0)
    retry.failed(UNREACHABLE, 100.0, final=False)
    assert retry.planned(112.0) == 12.0
    assert retry.waiting_since is None and retry.last_error is None
    assert retry.planned(113.0) == 0.0
    # The next failure gets its own 15 s, not what was left of the first.
    assert retry.failed(UNREACHABLE, 120.0, final=False) is Outcome.WAITING
    assert retry.failed(UNREACHABLE, 134.0, final=False) is Outcome.WAITING
    assert retry.failed(UNREACHABLE, 135.0, final=False) is Outcome.FAILED


def test_a_final_failure_fails_at_once_and_no_limit_means_no_wait() -> None:
    assert PlanRetry(limit_s=15.0).failed(OFF_THE_MAP, 100.0, final=True) is Outcome.FAILED
    assert PlanRetry(limit_s=0.0).failed(UNREACHABLE, 100.0, final=False) is Outcome.FAILED


def test_only_the_map_edge_and_established_obstacles_at_a_new_goal_are_final() -> None:
    assert is_final(OFF_THE_MAP, goal_established=False)
    assert is_final(IN_A_WALL, goal_established=True)
    assert not is_final(IN_A_WALL, goal_established=False)
    # Once the mission runs, what blocks its goal has been mapped since it was accepted: waited for.
    assert not is_final(IN_A_WALL, goal_established=True, running=True)
    assert is_final(OFF_THE_MAP, goal_established=False, running=True)
    assert not is_final(UNREACHABLE, goal_established=True)
    assert not is_final(BOXED_IN, goal_established=True)


def test_obstacle_age_counts_from_the_first_scan_a_cell_is_blocked_and_restarts_when_it_clears() -> None:
    age = ObstacleAge((4, 4))
    blocked = np.zeros((4, 4), dtype=np.bool_)
    blocked[1, 1] = True
    age.update(blocked, 10.0)
    blocked[2, 2] = True
    age.update(blocked, 10.5)
    age.update(blocked, 11.0)
    assert age.blocked_for((1, 1), 11.0) == 1.0
    assert age.blocked_for((2, 2), 11.0) == 0.5
    assert age.blocked_for((0, 0), 11.0) == 0.0
    assert age.established(((1, 1),), 11.0, 1.0)
    assert not age.established(((2, 2), (0, 0)), 11.0, 1.0)
    assert not age.established((), 11.0, 0.0)
    blocked[1, 1] = False  # a phantom that went away
    age.update(blocked, 11.5)
    blocked[1, 1] = True
    age.update(blocked, 12.0)
    assert age.blocked_for((1, 1), 12.0) == 0.0
    assert not age.established(((1, 1),), 12.0, 1.0)


def test_a_pane_inferred_from_mirror_images_alone_never_becomes_established() -> None:
    age = ObstacleAge((4, 4))
    blocked = np.zeros((4, 4), dtype=np.bool_)
    blocked[1, 1:3] = True  # a wall cell (1, 1) and a pane cell (1, 2) no echo came from
    inferred = np.zeros_like(blocked)
    inferred[1, 2] = True
    for t in (10.0, 12.0, 40.0):
        age.update(blocked, t, revisable=inferred)
    assert age.established(((1, 1),), 40.0, 1.0)
    assert not age.established(((1, 2),), 40.0, 1.0)
    inferred[1, 2] = False  # an echo came from it after all
    age.update(blocked, 41.0, revisable=inferred)
    assert age.established(((1, 2),), 42.0, 1.0)


def test_a_way_is_refused_only_after_the_box_held_the_robot_for_the_whole_time() -> None:
    way = RefusedWay(10, after_s=3.0)
    box = np.array([2, 3, 4], dtype=np.int64)
    assert not way.held(100.0, box)
    way.released()  # the robot turned or drove in between: the hold starts again
    assert not way.held(101.0, box) and not way.held(103.9, box)
    assert not way.cells.any()
    assert way.held(104.0, box)
    assert np.flatnonzero(way.cells).tolist() == [2, 3, 4] and way.refusals == 1
    # Held over the same cells again: nothing new to refuse.
    assert not way.held(104.1, box) and not way.held(107.2, box)
    assert way.refusals == 1
    # Each refusal takes a whole hold: the next one counts from 107.2 s on.
    more = np.array([4, 5], dtype=np.int64)
    assert not way.held(110.1, more) and way.held(110.3, more)
    assert np.flatnonzero(way.cells).tolist() == [2, 3, 4, 5] and way.refusals == 2


def test_the_goals_clearance_is_refused_only_when_the_box_holds_nothing_else_new() -> None:
    grid = GridSpec(0.15, 10, 10, 0.0, 0.0)
    spare = goal_clearance(grid, (0.80, 0.80), radius_m=0.30)  # goal cell (5, 5): its 8 neighbours too
    rows, cols = np.divmod(np.flatnonzero(spare), 10)
    assert {(int(r), int(c)) for r, c in zip(rows, cols, strict=True)} == {
        (5 + dr, 5 + dc) for dr in (-2, -1, 0, 1, 2) for dc in (-2, -1, 0, 1, 2) if dr * dr + dc * dc <= 4
    }
    way = RefusedWay(100, after_s=1.0, spare=spare)
    box = np.array([52, 53, 54, 55], dtype=np.int64)  # row 5, cols 2-5: col 2 is outside the clearance
    assert not way.held(0.0, box) and way.held(1.0, box)
    assert np.flatnonzero(way.cells).tolist() == [52]  # the goal can still be reached from another side
    # Held again with nothing but the clearance left to refuse: the way to the goal is refused.
    assert way.held(2.0, box)
    assert np.flatnonzero(way.cells).tolist() == [52, 53, 54, 55] and way.refusals == 2


def test_a_refused_way_that_leaves_no_other_is_tried_again_a_bounded_number_of_times() -> None:
    way = RefusedWay(10, after_s=1.0)
    assert way.retry() is None  # nothing refused: nothing to try again
    box = np.array([2, 3], dtype=np.int64)
    assert not way.held(0.0, box) and way.held(1.0, box)
    # The planner finds no way round cells 2-3 but one through them: forgotten, the way is tried again.
    forgotten = way.retry()
    assert forgotten is not None and np.flatnonzero(forgotten).tolist() == [2, 3]
    assert not way.cells.any() and way.retries == 1
    # No way through them either: they were not what stood in it, and they stay refused.
    way.restore(forgotten)
    assert np.flatnonzero(way.cells).tolist() == [2, 3] and way.retries == 0
    # Each retry starts a whole hold afresh; after RETRIES of them the refusal stands for good.
    for _ in range(RefusedWay.RETRIES):
        assert way.retry() is not None
        assert not way.held(10.0, box) and way.held(11.0, box)
    assert way.retry() is None
    assert np.flatnonzero(way.cells).tolist() == [2, 3]
