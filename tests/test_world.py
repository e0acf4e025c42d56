"""World files: loading, the errors a user gets for a bad file, collisions, the ground-truth raster,
the glass-made-opaque baseline, and the scripted drives."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from glassbot.config import RobotConfig
from glassbot.mapper.grid import GridSpec
from glassbot.sim.world import World, WorldError
from glassbot.types import Pose2D

ROOM = """\
version: 1
name: box
walls:
  - name: room
    points: [[0, 0], [4, 0], [4, 3], [0, 3]]
    closed: true
start: {x: 1.0, y: 0.5, theta_deg: 90}
"""

ROBOT = "the robot (0.455 x 0.381 m, heading 90°)"  # the P3-DX's footprint, ROOM's start heading
START_AT = f"w.yaml: $.start: {ROBOT} at"
PANE = "segments:\n  - {name: pane, from: [1.0, 1.5], to: [3.0, 1.5], material: glass, thickness: 0.005}\n"


def write(tmp_path: Path, text: str, name: str = "w.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


def test_a_file_loads_with_its_geometry_start_goals_and_drives(tmp_path: Path) -> None:
    text = (
        ROOM
        + PANE
        + "posts:\n  - {center: [2, 2.5], size: [0.4, 0.2], angle_deg: 90}\n"
        + "goals:\n  there: {x: 3, y: 2.5, theta_deg: 180}\n"
        + "drives:\n  m1: {kind: along, wall: [[1, 1.5], [3, 1.5]], side: right, distance: 0.4}\n"
    )
    w = World.load(write(tmp_path, text))
    assert w.name == "box"
    assert w.start == Pose2D(1.0, 0.5, math.pi / 2)
    assert w.goals["there"] == Pose2D(3.0, 2.5, math.pi)
    # 4 walls + 1 pane + 4 post edges; only the pane is glass, with its thickness.
    assert len(w.segments) == 9
    assert w.segments.glass.tolist().count(True) == 1
    pane = w.segments.names.index("pane")
    assert w.segments.thickness[pane] == pytest.approx(0.005)
    assert w.bounds() == (0.0, 0.0, 4.0, 3.0)
    assert list(w.drives) == ["m1"]


@pytest.mark.parametrize(
    ("text", "message"),
    [
        ("walls: []\nstart: {x: 1, y: 1}\n", "w.yaml: $: object missing required field version"),
        (ROOM.replace("version: 1", "version: 2"), "w.yaml: $.version: invalid enum value 2"),
        (
            ROOM + "segments:\n  - {from: [1, 1], to: [2, 1], material: glass}\n",
            "w.yaml: $.segments[0]: glass needs a thickness",
        ),
        (
            ROOM + "segments:\n  - {from: [1, 1], to: [2, 1], thickness: 0.01}\n",
            "w.yaml: $.segments[0]: thickness is for glass only",
        ),
        (
            ROOM + "segments:\n  - {from: [1, 1], to: [2, 1], colour: red}\n",
            "w.yaml: $.segments[0]: object contains unknown field colour",
        ),
        (
            ROOM + "segments:\n  - {from: [1, 1], to: [1, 1]}\n",
            "w.yaml: $.segments[0]: segment has zero length",
        ),
        (
            ROOM + "segments:\n  - {from: [1, 1], to: [2, 1], material: glas, thickness: 0.005}\n",
            "w.yaml: $.segments[0].material: invalid enum value 'glas'",
        ),
        (
            ROOM + "segments:\n  - {from: [1, 1], to: [2, 1], material: glass, thickness: 5}\n",
            "w.yaml: $.segments[0].thickness: expected float <= 0.05",
        ),
        (ROOM + "drives:\n  m:\n    kind: zigzag\n", "w.yaml: $.drives.m.kind: invalid value 'zigzag'"),
        (ROOM + "goals:\n  g: {x: one, y: 1}\n", "w.yaml: $.goals.g.x: expected float, got str"),
        (
            ROOM
            + "drives:\n  m: {kind: approach, start: [1, 2], wall: [[0.5, 1.5], [3, 1.5]], side: right}\n",
            "w.yaml: $.drives.m: start (1.0, 2.0) must lie on the right side of the wall",
        ),
        (
            ROOM + "glass_walls:\n  - {from: [0, 1], to: [0.1, 1], panes: 5}\n",
            "w.yaml: $.glass_walls[0]: 4 posts of 0.05 m do not fit in 0.100 m",
        ),
        (
            ROOM + "polygons:\n  - points: [[0, 0], [1, 1], [2, 2]]\n",
            "w.yaml: $.polygons[0]: polygon has no area",
        ),
        ("version: 1\nstart: {x: 1, y: 1}\n", "w.yaml: $: a world needs some geometry"),
        (
            ROOM.replace("[4, 0], [4, 3]", "[4, 0], [.nan, 3]"),
            "w.yaml: $.walls[0].points[2][0]: expected a finite number, got nan",
        ),
        (
            ROOM.replace("theta_deg: 90", "theta_deg: .inf"),
            "w.yaml: $.start.theta_deg: expected a finite number, got inf",
        ),
        (
            ROOM + "goals:\n  g: {x: -.inf, y: 1}\n",
            "w.yaml: $.goals.g.x: expected a finite number, got -inf",
        ),
        (
            ROOM.replace("[[0, 0], [4, 0], [4, 3], [0, 3]]", "[[0, 0], [4, 3], [4, 0], [0, 3]]"),
            "w.yaml: $.walls[0]: the wall crosses itself: edges 0 and 2 cross at (2.000, 1.500)",
        ),
        (
            ROOM.replace("closed: true\n", "closed: true\n  - {points: [[2, 2], [3.5, 2], [2.5, 2]]}\n"),
            "w.yaml: $.walls[1]: the wall crosses itself: edges 0 and 1 cross at (2.500, 2.000)",
        ),
        (
            ROOM + "polygons:\n  - points: [[2, 2], [3, 2.5], [3, 2], [2, 2.8]]\n",
            "w.yaml: $.polygons[0]: the polygon crosses itself: edges 0 and 2 cross at (2.615, 2.308)",
        ),
        (
            ROOM.replace("{x: 1.0, y: 0.5,", "{x: 1.0, y: 0.1,"),
            f"{START_AT} (1, 0.1) overlaps room[0], 0.100 m",
        ),
        (
            ROOM + PANE.replace("1.5]", "0.7]"),
            f"{START_AT} (1, 0.5) overlaps pane, 0.197 m from its centre",
        ),
        (
            ROOM + "posts:\n  - {name: pillar, center: [1, 0.5], size: [0.8, 0.8]}\n",
            f"{START_AT} (1, 0.5) is inside pillar",
        ),
        (
            ROOM.replace("{x: 1.0, y: 0.5,", "{x: 5.0, y: 0.5,"),
            f"{START_AT} (5, 0.5) is outside the room (room)",
        ),
        (
            # The room is the largest closed wall, not the first: a closed box inside it is furniture.
            ROOM.replace("walls:\n", "walls:\n  - {points: [[5, 5], [6, 5], [6, 6]], closed: true}\n")
            .replace("[4, 3], [0, 3]", "[9, 3], [9, 9], [0, 9]")
            .replace("{x: 1.0, y: 0.5,", "{x: 9.5, y: 0.5,"),
            f"{START_AT} (9.5, 0.5) is outside the room (room)",
        ),
        ("version: 1\nwalls: [\n", "w.yaml: not valid YAML (line 3, column 1)"),
        ("", "w.yaml: $: expected a mapping with a version key, got an empty file"),
    ],
)
def test_a_bad_file_is_refused_with_the_file_the_path_and_the_reason(
    tmp_path: Path, text: str, message: str
) -> None:
    path = write(tmp_path, text)
    with pytest.raises(WorldError) as info:
        World.load(path)
    assert str(info.value).startswith(str(path.parent / message))


def test_walls_that_touch_are_not_crossing(tmp_path: Path) -> None:
    # A partition ending on the room's wall (a T), a wall whose corner touches another's edge, a glass
    # wall's panes and posts end to end, and a wall along a pane's line that meets it at a point.
    text = (
        ROOM.replace("closed: true\n", "closed: true\n  - {points: [[2, 3], [2, 2], [3, 2.5], [2, 2.2]]}\n")
        + "segments:\n  - {from: [3, 0], to: [3, 1]}\n  - {from: [3, 1], to: [3.5, 1]}\n"
        + "glass_walls:\n  - {from: [0, 1.5], to: [1.5, 1.5], panes: 3}\n"
    )
    w = World.load(write(tmp_path, text))
    assert len(w.spec.walls) == 2


def test_a_missing_file_and_an_unknown_builtin_are_named(tmp_path: Path) -> None:
    with pytest.raises(WorldError, match="no such file"):
        World.load(tmp_path / "nope.yaml")
    with pytest.raises(WorldError, match=r"no built-in world 'env9'; there are: .*env1"):
        World.builtin("env9")


def test_builtin_worlds_load_by_name_or_through_load() -> None:
    assert World.load("env1").spec == World.builtin("env1").spec


def test_glass_is_an_obstacle_for_collisions(tmp_path: Path) -> None:
    w = World.load(write(tmp_path, ROOM + PANE))
    # The pane is at y = 1.5 (2.5 mm half-thickness); a round robot of 0.26 m.
    assert w.collides(Pose2D(2.0, 1.5 - 0.25, 0.0), 0.26)
    assert w.collides(Pose2D(2.0, 1.5 + 0.2, 0.0), 0.26)
    assert not w.collides(Pose2D(2.0, 1.5 - 0.30, 0.0), 0.26)
    # The same place against the wall at y = 0 and nothing at all.
    assert w.collides(Pose2D(2.0, 0.2, 0.0), 0.26)
    assert not w.collides(Pose2D(0.5, 2.5, 0.0), 0.26)


def test_the_robots_footprint_collides_by_its_heading(tmp_path: Path) -> None:
    """The P3-DX's rectangle (`robot:`): 0.19 m to each side, 0.21 m ahead, 0.245 m behind its axle."""
    w = World.load(write(tmp_path, ROOM + PANE))
    p3dx = RobotConfig()
    beside = 1.5 - 0.0025 - 0.20  # the pane's near face 0.20 m from the robot's centre
    assert not w.footprint_collides(Pose2D(2.0, beside, 0.0), p3dx)  # along the pane: 1 cm to spare
    assert w.footprint_collides(Pose2D(2.0, beside, math.pi / 2), p3dx)  # facing it: the nose is in
    assert not w.footprint_collides(Pose2D(2.0, 1.5 - 0.0025 - 0.215, math.pi / 2), p3dx)
    assert w.footprint_collides(Pose2D(2.0, 1.5 - 0.0025 - 0.24, -math.pi / 2), p3dx)  # backing into it
    assert w.footprint_collides(Pose2D(2.0, beside, math.pi / 4), p3dx)  # a corner, turning
    assert not w.footprint_collides(Pose2D(2.0, beside, 0.0), RobotConfig(width_m=0.38))
    assert w.footprint_collides(Pose2D(2.0, beside, 0.0), RobotConfig(width_m=0.41))


def test_a_robot_inside_a_solid_collides_even_far_from_its_edges(tmp_path: Path) -> None:
    w = World.load(write(tmp_path, ROOM + "polygons:\n  - points: [[1, 1], [3, 1], [3, 2.6], [1, 2.6]]\n"))
    assert w.collides(Pose2D(2.0, 1.8, 0.0), 0.1)  # 0.8 m from every edge, but inside
    assert not w.collides(Pose2D(0.5, 0.5, 0.0), 0.1)


def test_the_raster_marks_glass_as_obstacle_and_as_glass(tmp_path: Path) -> None:
    w = World.load(write(tmp_path, ROOM + PANE + "posts:\n  - {center: [0.5, 2.5], size: [0.3, 0.3]}\n"))
    grid = GridSpec(0.1, 40, 30)
    r = w.rasterize(grid)
    assert r.occupied.shape == r.glass.shape == (30, 40)
    row = grid.world_to_cell(2.0, 1.5)[0]
    # The pane from x = 1 to 3 at y = 1.5: cells 10..30 of that row (x = 3.0 is cell 30's edge).
    assert r.glass[row].nonzero()[0].tolist() == list(range(10, 31))
    assert np.all(r.occupied[r.glass])
    assert r.glass.sum() == 21
    # The walls are obstacles but not glass; so is the post, filled.
    assert r.occupied[0].all() and not r.glass[0].any()
    assert r.occupied[grid.world_to_cell(0.5, 2.5)]
    assert not r.occupied[grid.world_to_cell(2.0, 0.8)]


def test_with_glass_opaque_keeps_the_room_and_makes_every_pane_opaque() -> None:
    env1 = World.builtin("env1")
    base = env1.with_glass_opaque()
    assert env1.segments.glass.sum() == 3
    assert not base.segments.glass.any()
    assert len(base.segments) == len(env1.segments)
    grid = GridSpec(0.15, 28, 25, -0.15, -0.15)
    a, b = env1.rasterize(grid), base.rasterize(grid)
    assert np.array_equal(a.occupied, b.occupied)
    assert not b.glass.any()
    assert base.start == env1.start
    assert base.goals == env1.goals
    assert base.drives == env1.drives


def test_method_1_drives_parallel_to_the_wall_at_the_given_distance() -> None:
    w = World.builtin("env1")
    tr = w.trajectory("method1", rate_hz=25.0)
    spec = w.drives["method1"]
    assert np.allclose(tr.y, 1.5 - 0.30)
    assert np.allclose(tr.theta, 0.0)
    assert tr.x[0] == pytest.approx(0.45)
    assert tr.x[-1] == pytest.approx(2.80 + 0.30)
    # 25 Hz samples at 0.2 m/s: 8 mm apart, the whole way.
    assert np.allclose(np.diff(tr.t)[:-1], 0.04)
    assert np.allclose(np.diff(tr.x)[:-1], spec.speed / 25.0)
    assert tr.duration == pytest.approx((2.80 + 0.30 - 0.45) / spec.speed)


def test_method_2_approaches_at_45_degrees_then_turns_and_follows_the_wall() -> None:
    w = World.builtin("env1")
    tr = w.trajectory("method2", rate_hz=25.0)
    start = (0.55, 0.45)
    assert (tr.x[0], tr.y[0]) == pytest.approx(start)
    assert tr.theta[0] == pytest.approx(math.radians(45))
    # The approach: straight at 45° until 30 cm from the glass (y = 1.2) ...
    approach = tr.theta > math.radians(44.99)
    assert np.allclose(tr.y[approach] - start[1], tr.x[approach] - start[0])
    # ... a turn in place at the corner (x = 0.55 + 0.75) ...
    turning = (tr.theta > 1e-9) & (tr.theta < math.radians(44.99))
    assert turning.any()
    assert np.allclose(tr.x[turning], 1.30) and np.allclose(tr.y[turning], 1.20)
    # ... then along the glass at 30 cm to the end.
    along = tr.theta < 1e-9
    assert np.allclose(tr.y[along], 1.20)
    assert tr.x[-1] == pytest.approx(3.10)
    assert not any(w.footprint_collides(p, RobotConfig()) for p in tr.poses())


def test_waypoint_drives_visit_every_point(tmp_path: Path) -> None:
    text = (
        ROOM
        + "drives:\n  loop: {kind: waypoints, points: [[1, 1], [3, 1], [3, 2]], speed: 0.5, omega: 1.0}\n"
    )
    tr = World.load(write(tmp_path, text)).trajectory("loop", rate_hz=10.0)
    xy = np.column_stack([tr.x, tr.y])
    for p in ([1, 1], [3, 1], [3, 2]):
        assert np.min(np.hypot(*(xy - p).T)) < 1e-9
    assert tr.theta[-1] == pytest.approx(math.pi / 2)
    # 2 m + 1 m at 0.5 m/s, and a quarter turn at 1 rad/s.
    assert tr.duration == pytest.approx(3.0 / 0.5 + (math.pi / 2) / 1.0)
    with pytest.raises(WorldError, match="no drive 'nope'"):
        World.load(write(tmp_path, text)).trajectory("nope")


GOOD_FOR_EVERY_COMMAND = (
    ROOM
    + PANE
    + "goals:\n  there: {x: 3, y: 2.5, theta_deg: 180}\n"
    + "drives:\n  method1: {kind: along, wall: [[1, 1.5], [3, 1.5]], side: right, distance: 0.4}\n"
)


@pytest.mark.parametrize(
    ("command", "change", "message"),
    [
        (
            ["sim", "--render", "{out}/w.png"],
            ("theta_deg: 90", "theta_deg: .inf"),
            "$.start.theta_deg: expected a finite number, got inf",
        ),
        (
            ["eval", "--no-alignment"],
            ("{x: 1.0, y: 0.5,", "{x: 0.15, y: 0.5,"),
            f"$.start: {ROBOT} at (0.15, 0.5) overlaps room[3]",
        ),
        (
            ["demo", "--timeout", "1", "--out", "{out}"],
            ("{x: 1.0, y: 0.5,", "{x: 4.5, y: 0.5,"),
            f"$.start: {ROBOT} at (4.5, 0.5) is outside the room (room)",
        ),
    ],
)
def test_sim_eval_and_demo_refuse_a_bad_world_once_with_exit_2(
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
    command: list[str],
    change: tuple[str, str],
    message: str,
) -> None:
    from glassbot.cli import main

    World.load(write(tmp_path, GOOD_FOR_EVERY_COMMAND, "good.yaml"))  # the change alone is the defect
    path = write(tmp_path, GOOD_FOR_EVERY_COMMAND.replace(*change))
    argv = [arg.format(out=tmp_path) for arg in command]
    assert main([argv[0], "--world", str(path), *argv[1:]]) == 2
    err = capsys.readouterr().err
    assert f"error: {path}: {message}" in err
    assert err.count("error:") == 1
