"""The glass-aware mapper on constructed scenes: panes found from their mirror images, ghosts gone.

Scans come from the simulated LMS100 (glassbot/sim/laser.py: Fresnel optics, first echo, RSSI from
the returned power, noise and fading) over small worlds built here; the mapper sees only ranges and
RSSI, the tests compare with the geometry they built.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import pytest

from glassbot.config import GlassConfig, MapperConfig, Mount, RobotConfig
from glassbot.mapper import mirror
from glassbot.mapper.directions import direction_bit
from glassbot.mapper.geometry import sensor_pose
from glassbot.mapper.glass_aware import GlassAwareMapper
from glassbot.mapper.grid import CellClass, GridSpec
from glassbot.mapper.motion import MotionGate
from glassbot.mapper.transparent import TransparentMapper
from glassbot.sim.laser import LMS100_ANGLE_INCREMENT, LMS100_ANGLE_MIN, LaserModel, LaserParams
from glassbot.sim.world import World
from glassbot.types import LaserScan, Pose2D
from tests.mapper_scans import BEAMS, Segment, cast, room, scan

MOUNT = Mount()


def world(segments: list[dict[str, Any]], size: tuple[float, float] = (8.0, 6.0)) -> World:
    w, h = size
    return World.from_mapping(
        {
            "version": 1,
            "name": "test",
            "walls": [{"points": [[0.0, 0.0], [w, 0.0], [w, h], [0.0, h]], "closed": True}],
            "segments": segments,
            "start": {"x": 0.5, "y": 0.5, "theta_deg": 0},
        }
    )


def pane(a: tuple[float, float], b: tuple[float, float]) -> dict[str, Any]:
    return {"from": list(a), "to": list(b), "material": "glass", "thickness": 0.008}


def drive(
    w: World,
    start: tuple[float, float],
    end: tuple[float, float],
    *,
    seed: int = 0,
    steps: int = 160,
    mapper: type = GlassAwareMapper,
    spec: GridSpec | None = None,
    each_second: Callable[[Any], None] | None = None,
) -> Any:
    """Map a straight drive from `start` to `end` (heading along it) in `steps` scans at 25 Hz, on `spec`
    (12 m × 12 m around the start), calling `each_second` with the mapper after every 25 scans."""
    return drive_legs(
        w, [start, end], seed=seed, steps=steps, mapper=mapper, spec=spec, each_second=each_second
    )


def drive_legs(
    w: World,
    points: list[tuple[float, float]],
    *,
    seed: int = 0,
    steps: int = 160,
    mapper: type = GlassAwareMapper,
    spec: GridSpec | None = None,
    each_second: Callable[[Any], None] | None = None,
) -> Any:
    """`drive` through `points`: a straight leg between each two, `steps` scans each, turning on the spot
    (unmapped) between them."""
    spec = spec or GridSpec.around(points[0][0], points[0][1], 12.0, 12.0, 0.15)
    m = mapper(spec, MapperConfig())
    laser = LaserModel(np.random.default_rng(seed))
    gate = MotionGate(0.01, 0.01, False)
    i = 0
    for start, end in itertools.pairwise(points):
        heading = math.atan2(end[1] - start[1], end[0] - start[0])
        for k in range(steps):
            f = k / (steps - 1)
            robot = Pose2D(start[0] + f * (end[0] - start[0]), start[1] + f * (end[1] - start[1]), heading)
            result = laser.scan(w, sensor_pose(robot, MOUNT))
            scan = LaserScan(result.ranges, LMS100_ANGLE_MIN, LMS100_ANGLE_INCREMENT, i / 25.0, result.rssi)
            m.update(scan, sensor_pose(robot, MOUNT), gate(robot))
            if each_second is not None and i % 25 == 24:
                each_second(m)
            i += 1
    return m


def line_of(seg: tuple[tuple[float, float], tuple[float, float]]) -> tuple[float, float]:
    """(angle of the segment in [0, 180) degrees, its length)."""
    (x0, y0), (x1, y1) = seg
    return math.degrees(math.atan2(y1 - y0, x1 - x0)) % 180.0, math.hypot(x1 - x0, y1 - y0)


def distance_to_line(p: tuple[float, float], a: tuple[float, float], b: tuple[float, float]) -> float:
    ax, ay = a
    bx, by = b
    return abs((bx - ax) * (ay - p[1]) - (ax - p[0]) * (by - ay)) / math.hypot(bx - ax, by - ay)


def found(m: GlassAwareMapper, a: tuple[float, float], b: tuple[float, float], tol: float = 0.08) -> float:
    """How much of the true pane a-b (m) the found panes cover, counting those within `tol` of it."""
    length = math.hypot(b[0] - a[0], b[1] - a[1])
    ux, uy = (b[0] - a[0]) / length, (b[1] - a[1]) / length
    covered = np.zeros(100, dtype=bool)
    for p, q in m.panes():
        if distance_to_line(p, a, b) > tol or distance_to_line(q, a, b) > tol:
            continue
        s0 = ((p[0] - a[0]) * ux + (p[1] - a[1]) * uy) / length
        s1 = ((q[0] - a[0]) * ux + (q[1] - a[1]) * uy) / length
        lo, hi = sorted((s0, s1))
        covered[max(0, int(lo * 100)) : max(0, min(100, math.ceil(hi * 100)))] = True
    return float(covered.mean())


def obstacles_near(m: Any, x: float, y: float, r: float = 0.3) -> int:
    cls = m.classify()
    spec = m.spec
    rows, cols = np.indices(spec.shape)
    cx = spec.origin_x + (cols + 0.5) * spec.resolution
    cy = spec.origin_y + (rows + 0.5) * spec.resolution
    near = (cx - x) ** 2 + (cy - y) ** 2 <= r * r
    return int(np.count_nonzero((cls == CellClass.OBSTACLE) & near))


@pytest.mark.parametrize("seed", [0, 1])
def test_a_pane_at_45_degrees_is_found_along_its_own_line(seed: int) -> None:
    # A frameless pane across the corner of a room, the robot driving past it: the walls behind the
    # robot mirror in it, and nothing ever echoes from the pane itself beyond D_min.
    w = world([pane((2.0, 1.0), (5.5, 4.5))])
    m = drive(w, (1.0, 3.0), (3.5, 5.2), steps=180, seed=seed)
    # The drive passes the middle of the pane; its far ends are seen at grazing angles only.
    assert found(m, (2.0, 1.0), (5.5, 4.5)) >= 0.7
    on_it = [s for s in m.panes() if distance_to_line(s[0], (2.0, 1.0), (5.5, 4.5)) < 0.08]
    assert on_it and all(abs(line_of(s)[0] - 45.0) < 2.0 for s in on_it)
    # The pane blocks: its cells are obstacles for the planner.
    for x in (3.0, 4.0):
        assert obstacles_near(m, x, x - 1.0, 0.15) >= 1
    # Where the pane echoed (near normal incidence, beside the drive) its cells are established like a
    # wall's; beyond, along its far ends, it is inferred from mirror images alone, and revisable: a
    # goal there is waited for, not refused (glassbot/replanning.py).
    inferred, echoed = m.inferred_panes, m.pane_cells & (m.hits > 0)
    assert inferred.any() and echoed.any()
    assert not (inferred & ~m.pane_cells).any() and not (inferred & echoed).any()


def test_no_pane_stays_where_the_robots_body_is() -> None:
    # The 45° pane above; once it is found, say the robot stands on it near its far end, where the
    # pane is inferred from mirror images alone (as a pane confirmed across a corridor, from mirror
    # images of the offices behind its glass wall, held the robot where it stood): the pane is cut
    # there, over the body's width, and kept where it echoed.
    w = world([pane((2.0, 1.0), (5.5, 4.5))])
    body = (5.2, 4.35)

    def stand_on_it(m: GlassAwareMapper) -> None:
        if found(m, (2.0, 1.0), (5.5, 4.5)) > 0.0:
            m.clear_body(*body, 0.14)

    untouched = drive(w, (1.0, 3.0), (3.5, 5.2), steps=180)
    assert untouched.inferred_panes[untouched.spec.world_to_cell(*body)]
    m = drive(w, (1.0, 3.0), (3.5, 5.2), steps=180, each_second=stand_on_it)
    assert obstacles_near(m, *body, 0.12) == 0
    assert found(m, (2.0, 1.0), (5.5, 4.5)) >= 0.6
    for x in (3.0, 4.5):
        assert obstacles_near(m, x, x - 1.0, 0.15) >= 1


def test_a_pane_with_nothing_to_mirror_is_not_invented() -> None:
    # An open hall: nothing on the robot's side within the laser's reach returns a mirror image,
    # so the method cannot find the pane (docs/glass.md: what it cannot do) — and must not invent one.
    w = world([pane((20.0, 17.0), (20.0, 23.0))], size=(40.0, 40.0))
    m = drive(w, (16.0, 18.0), (16.0, 22.0), steps=120)
    assert m.panes() == []


@pytest.mark.parametrize("kind", ["glass_aware", "paper"])
def test_the_config_chooses_the_mapper(kind: str) -> None:
    from glassbot.mapper import make_mapper

    m = make_mapper(GridSpec.around(0, 0, 6, 6, 0.15), MapperConfig(kind=kind))  # type: ignore[arg-type]
    assert isinstance(m, GlassAwareMapper if kind == "glass_aware" else TransparentMapper)


def test_on_the_papers_room_the_glass_aware_map_finds_the_panes_and_drops_the_ghosts() -> None:
    # Section 6.2's method 2 in env1 (glassbot eval): the raw map shows the mirror image of the south
    # wall behind the glass and hardly any of the panes; the glass-aware map has the panes, and
    # fewer phantoms and a lower Eq. 2 against the truth than the raw map.
    from glassbot.evaluation.evaluate import EvalSettings, evaluate_world

    for seed in (0, 1):
        r = evaluate_world(World.load("env1"), EvalSettings(seed=seed, method=2), alignment=False)
        assert r.raw.pane_recall < 0.5
        assert r.glass_aware.pane_recall >= 0.9
        assert r.glass_aware.phantoms <= 0.5 * r.raw.phantoms
        assert r.glass_aware.error_rate_truth < r.raw.error_rate_truth


def test_a_pane_bounded_by_a_post_ends_where_the_post_begins() -> None:
    # Evidence for a pane along y = 3 from x = 1.0 to 2.85, a post's echoes in the cell at x 3.0-3.15
    # (one bin on from the evidence), a doorway beyond. The pane reaches the post, and no farther:
    # drawn across the post's bin it would take 15 cm of the doorway (the post's cell is an obstacle
    # of its own).
    spec = GridSpec(0.15, 40, 40, 0.0, 0.0)
    m = GlassAwareMapper(spec, MapperConfig())
    row, post = spec.world_to_cell(3.05, 3.0)
    m.hits[row, post] = 50
    line = m._new_line(math.pi / 2.0, 3.0)
    for x in np.arange(1.0, 2.85, 0.05):  # along-coordinate a = -x on this line
        b = math.floor((-x - line.a_min) / spec.resolution)
        line.counts[mirror.V_MATCH, b] += 10.0
    (a0, a1), *rest = m._segments(line)
    assert not rest
    xs = sorted(x for x, _ in line.endpoints(a0, a1))
    # Widened beyond its evidence (2.85) to the post's bin, which it stops short of: the bins of the
    # line are a cell long, not aligned with the grid; the post's cell begins at x = 3.0.
    assert 2.85 < xs[1] <= 3.0
    assert xs[0] <= 1.05


@pytest.mark.parametrize("seed", [0, 1])
def test_a_pane_ends_at_its_door_jamb_not_in_the_doorway(seed: int) -> None:
    # A glass screen along x = 4 with a door 0.80 m clear (y 2.65-3.45) between two 5 cm jambs, the
    # whole room turned 45° to the grid as glass_room is. The robot drives along the screen at 0.30 m,
    # then back towards the door, seeing the south jamb's face from the doorway: that bin of the
    # line holds a pane by the jamb's echoes alone, and the pane drawn to the bin's far end reached
    # 0.14 m into the doorway (to y 2.79), where the stopping box refused the door. It ends where
    # the jamb's echoes do: at the jamb, short of the door's middle by what the map can tell.
    turn = math.radians(45.0)

    def at(x: float, y: float) -> tuple[float, float]:
        return x * math.cos(turn) - y * math.sin(turn), x * math.sin(turn) + y * math.cos(turn)

    def jamb(y: float) -> dict[str, Any]:
        return {"center": list(at(4.0, y)), "size": [0.05, 0.05]}

    start = at(3.7, 0.6)
    w = World.from_mapping(
        {
            "version": 1,
            "name": "door",
            "walls": [{"points": [list(at(*p)) for p in ((0, 0), (10, 0), (10, 6), (0, 6))], "closed": True}],
            "segments": [pane(at(4.0, 0.8), at(4.0, 2.6)), pane(at(4.0, 3.5), at(4.0, 5.2))],
            "posts": [jamb(2.625), jamb(3.475)],
            "start": {"x": start[0], "y": start[1], "theta_deg": 135},
        }
    )
    m = drive_legs(w, [start, at(3.7, 4.8), at(3.2, 4.6), at(3.45, 3.35)], seed=seed, steps=100)
    back = -turn  # into the room's own frame, where the screen is x = 4

    def own(p: tuple[float, float]) -> tuple[float, float]:
        return p[0] * math.cos(back) - p[1] * math.sin(back), p[0] * math.sin(back) + p[1] * math.cos(back)

    south = [(own(p), own(q)) for p, q in m.panes()]
    south = [
        max(p[1], q[1])
        for p, q in south
        if abs(p[0] - 4.0) < 0.1 and abs(q[0] - 4.0) < 0.1 and min(p[1], q[1]) < 2.0
    ]
    assert len(south) == 1
    assert 2.60 <= south[0] <= 2.65 + 0.10  # the jamb's face is at 2.65


def test_a_stretch_whose_ghosts_are_often_as_strong_as_their_sources_is_no_pane() -> None:
    # Evidence for a pane along y = 3, x 1-3: per bin 40 matches and `strong` echoes where the images
    # belong but as strong as their sources. A mirror's images are R² weaker, rarely within the margin;
    # a wall that mirrors another in a symmetric room gives a strong one to about two matches. A line
    # becomes a pane at 4 matches to a strong one, and a found pane stays one down to 2.
    def segments(strong: float, confirmed: bool) -> list[tuple[float, float]]:
        m = GlassAwareMapper(GridSpec(0.15, 40, 40, 0.0, 0.0), MapperConfig())
        line = m._new_line(math.pi / 2.0, 3.0)
        line.confirmed = confirmed
        for x in np.arange(1.05, 3.0, 0.15):  # along-coordinate a = -x on this line
            b = math.floor((-x - line.a_min) / m.spec.resolution)
            line.counts[mirror.V_MATCH, b] = 40.0
            line.counts[mirror.V_STRONG, b] = strong
        return m._segments(line)

    assert segments(5.0, confirmed=False)
    assert not segments(13.0, confirmed=False)
    assert segments(13.0, confirmed=True)
    assert not segments(25.0, confirmed=True)


def screen_with_door(
    opening: tuple[float, float], echoes: bool, config: MapperConfig | None = None
) -> GlassAwareMapper:
    """A confirmed pane on y = 3.05 from x = 1.0 to 4.0 (its glass echoing near normal, with `echoes`),
    its line judged open over `opening` (x from, to) and unjudged beyond, to the map's edge at x 9."""
    spec = GridSpec(0.15, 60, 40, 0.0, 0.0)
    m = GlassAwareMapper(spec, config or MapperConfig())
    line = m._new_line(math.pi / 2.0, 3.05)  # the middle of a row of cells
    line.state = np.zeros(line.counts.shape[1], np.int8)

    def bin_of(x: float) -> int:  # along-coordinate a = -x on this line
        return math.floor((-x - line.a_min) / spec.resolution)

    for x in np.arange(1.05, 4.0, 0.15):
        line.state[bin_of(x)] = 1
        if echoes:
            m.hits[spec.world_to_cell(x, 3.07)] = 20
    for x in np.arange(opening[0] + 0.05, opening[1], 0.15):
        line.state[bin_of(x)] = -1
    line.confirmed, line.segments = True, [(-4.0, -1.0)]
    m.lines.append(line)
    return m


def test_a_glass_screen_may_go_on_past_a_door_in_it() -> None:
    # A screen's line beyond a door (1 m that beams crossed) that nothing has judged: the screen may go
    # on there unseen, for 2 m (glass.continuation_m). Only at a door: not where the screen ends in
    # open floor (3 m crossed), nor for a line whose pane never echoed (a room's symmetry line).
    def marked_x(m: GlassAwareMapper) -> list[float]:
        rows, cols = np.nonzero(m.continuations())
        assert (rows == m.spec.world_to_cell(0.0, 3.05)[0]).all()
        return sorted(m.spec.origin_x + (c + 0.5) * m.spec.resolution for c in cols)

    xs = marked_x(screen_with_door((4.0, 5.0), echoes=True))
    assert 4.9 < xs[0] < 5.2 and 6.8 < xs[-1] < 7.1
    assert marked_x(screen_with_door((4.0, 5.0), echoes=False)) == []
    off = MapperConfig(glass=GlassConfig(continuation_m=0.0))
    assert marked_x(screen_with_door((4.0, 5.0), echoes=True, config=off)) == []
    # A door judged across only in part, a found pane beyond it: the unjudged rest is the door.
    m = screen_with_door((4.0, 4.5), echoes=True)
    line = m.lines[0]
    beyond = (-6.0, -5.0)  # x 5 to 6, along-coordinate a = -x
    b0, b1 = (math.floor((a - line.a_min) / m.spec.resolution) for a in beyond)
    line.state[b0 + 1 : b1] = 1
    line.segments.append((beyond[0] + 0.15, beyond[1]))
    assert marked_x(m) == []
    assert marked_x(screen_with_door((4.0, 7.0), echoes=True)) == []


def test_each_cell_keeps_where_in_it_its_direct_echoes_fell() -> None:
    # The south wall (y = 0) lies 0.05 m into its cells (y -0.05 to 0.10 on this grid): its echoes
    # fill the second of four rows of sub-squares (0.0375-0.075), and noise perhaps the ones beside
    # it, never the last (6 cm and more from the wall). The planner reads these (planner/surfaces.py).
    w = world([])
    m = drive(w, (1.0, 1.0), (4.0, 1.0), steps=80)
    spec = m.spec
    row, _ = spec.world_to_cell(2.0, 0.0)
    assert spec.origin_y + row * spec.resolution == pytest.approx(-0.05)
    cols = [spec.world_to_cell(x, 0.0)[1] for x in np.arange(1.0, 4.0, 0.15)]
    masks = m.hit_mask[row, cols].astype(np.int64)
    assert (m.hits[row, cols] > 0).all() and (masks > 0).all()
    rows_of = [[(mask >> (4 * r)) & 0xF != 0 for r in range(4)] for mask in masks]
    assert all(r[1] for r in rows_of) and not any(r[3] for r in rows_of)


def test_echoes_brighter_than_every_diffuse_surface_are_specular_and_without_rssi_all_are() -> None:
    # A room whose walls echo at one RSSI (normalised to 1 m), and a stretch of its east wall a decade
    # brighter (polished metal, or glass near normal incidence): that stretch may go on unseen beyond
    # where it echoed, and the planner keeps its cells whole (MapPipeline.surfaces). A device without
    # RSSI leaves nothing to tell by: every cell is kept whole.
    spec = GridSpec.around(2.0, 1.75, 6.0, 6.0, 0.15)
    counts = MapperConfig().glass.rssi_counts_per_decade
    rng = np.random.default_rng(0)
    lit = GlassAwareMapper(spec, MapperConfig())
    dark = GlassAwareMapper(spec, MapperConfig())
    bright: list[tuple[int, int]] = []
    for k in range(60):
        pose = Pose2D(1.0 + 0.03 * k, 1.7, 0.0)
        ranges = cast(pose, room(), rng)
        angles = LMS100_ANGLE_MIN + LMS100_ANGLE_INCREMENT * np.arange(BEAMS)
        ys = pose.y + ranges * np.sin(angles)
        xs = pose.x + ranges * np.cos(angles)
        metal = (xs > 3.9) & (ys > 1.2) & (ys < 2.2)
        # The RSSI of a diffuse wall at each range, as the device reports it (falling 2 decades a decade).
        rssi = 200.0 - 2.0 * counts * np.log10(np.maximum(ranges, 0.1)) + np.where(metal, counts, 0.0)
        lit.update(LaserScan(ranges, LMS100_ANGLE_MIN, LMS100_ANGLE_INCREMENT, k / 25.0, rssi), pose, True)
        dark.update(LaserScan(ranges, LMS100_ANGLE_MIN, LMS100_ANGLE_INCREMENT, k / 25.0), pose, True)
        bright += [spec.world_to_cell(x, y) for x, y in zip(xs[metal], ys[metal], strict=True)]
    specular = lit.specular()
    assert bright and all(specular[cell] for cell in bright)
    walls = np.argwhere((lit.hits > 0) & ~specular)
    assert len(walls) > 3 * len(set(bright))  # the rest of the room's walls
    assert dark.specular().all()


def test_a_sub_square_whose_echoes_are_mostly_as_faint_as_ghosts_holds_no_surface() -> None:
    # A cell two metres from the robot holds a surface's echoes in one corner and, in the opposite
    # one, echoes 2.1 decades fainter than the room's walls (normalised to 1 m): a wall's mirror image
    # that no found pane explains, as across glass_room's door next to its jamb (docs/glass.md, "The
    # door refused, 2026-12-25"). Speckle lifts one in five of them over the suspect gate (1.8
    # decades). The cell's sub-squares are the surface's alone; without RSSI, nothing tells them apart.
    spec = GridSpec.around(2.0, 1.75, 6.0, 6.0, 0.15)
    counts = MapperConfig().glass.rssi_counts_per_decade
    row, col = spec.world_to_cell(3.0, 0.7)
    x0, y0 = spec.origin_x + col * spec.resolution, spec.origin_y + row * spec.resolution
    sub = spec.resolution / mirror.SUB
    surface = (x0 + 0.5 * sub, y0 + 0.5 * sub)  # the lower left sub-square (bit 0)
    image = (x0 + 3.5 * sub, y0 + 3.5 * sub)  # the upper right one (bit 15)
    rng = np.random.default_rng(0)
    angles = LMS100_ANGLE_MIN + LMS100_ANGLE_INCREMENT * np.arange(BEAMS)
    lit = GlassAwareMapper(spec, MapperConfig())
    dark = GlassAwareMapper(spec, MapperConfig())
    for k in range(100):
        pose = Pose2D(1.0 + 0.01 * k, 1.7, 0.0)
        ranges = cast(pose, room(), rng)
        drop = np.zeros(BEAMS)  # decades under a diffuse surface at its range
        for (px, py), faint in ((surface, 0.0), (image, 2.1 if k % 5 else 1.2)):
            i = int(np.argmin(np.abs(np.angle(np.exp(1j * (angles - math.atan2(py - pose.y, px - pose.x)))))))
            ranges[i] = math.hypot(px - pose.x, py - pose.y)
            drop[i] = faint
        rssi = 200.0 - 2.0 * counts * np.log10(np.maximum(ranges, 0.1)) - counts * drop
        lit.update(LaserScan(ranges, LMS100_ANGLE_MIN, LMS100_ANGLE_INCREMENT, k / 25.0, rssi), pose, True)
        dark.update(LaserScan(ranges, LMS100_ANGLE_MIN, LMS100_ANGLE_INCREMENT, k / 25.0), pose, True)
        lit.classify()
        dark.classify()
    assert lit.hits[row, col] >= 150  # both corners' echoes are direct hits of the cell
    assert lit.hit_mask[row, col] == dark.hit_mask[row, col] == 1 | 1 << 15  # where echoes fell
    assert lit.surface_mask()[row, col] == 1  # where the surface is: its corner alone
    assert dark.surface_mask()[row, col] == 1 | 1 << 15


def test_the_ghosts_of_a_wall_met_at_a_slant_are_ghosts_where_its_cells_begin_before_it() -> None:
    # A known pane along y = 2, a wall along y = 0 lying 5 cm into its cells (y -0.05 to 0.10), the
    # robot driving along y = 1. Beams rising at 30-78° meet the pane 12-60° off its normal and come
    # back as the wall's mirror image near y = 4. A reflected ray that falls at 30-40° enters the
    # wall's cells up to 0.2 m before it meets the wall, further than the match tolerance: measured
    # to where the cell begins, its ghost was a direct echo, and such echoes left a row of obstacles
    # where nothing is (glass_room: across its door). Measured to the wall's echoes, every one is a
    # ghost.
    spec = GridSpec(0.15, 70, 40, -0.5, -0.05)
    m = GlassAwareMapper(spec, MapperConfig())
    line = m._new_line(math.pi / 2.0, 2.0)
    line.confirmed, line.segments = True, [(-9.0, 0.5)]  # x from -0.5 to 9 (a = -x on this line)
    m.lines = [line]
    m._rebuild_panes()
    segments = [Segment(-0.5, 0.0, 9.5, 0.0), Segment(-0.5, 2.0, 9.5, 2.0, glass=True)]
    rng = np.random.default_rng(3)
    for k in range(100):
        pose = Pose2D(0.5 + 0.03 * k, 1.0, 0.0)
        m.update(scan(cast(pose, segments, rng), k / 25.0), pose, False)
    rows, _ = np.indices(spec.shape)
    ghost_row = (spec.origin_y + (rows + 0.5) * spec.resolution > 3.6) & (
        spec.origin_y + (rows + 0.5) * spec.resolution < 4.4
    )
    assert m._ghosts.reshape(spec.shape)[ghost_row].sum() > 2000
    assert m.hits[ghost_row].sum() <= 0.02 * m._ghosts.reshape(spec.shape)[ghost_row].sum()
    assert not (m.classify()[ghost_row] == CellClass.OBSTACLE).any()


def test_a_lines_bins_seen_through_a_pane_are_unjudged_and_the_rest_kept() -> None:
    """A line y = 2 judged from (0, 0), and a pane found since on x = 1 (y 0..3): the line's bins
    beyond x = 1 were judged on what came through the glass (`GlassAwareMapper._forget_behind`)."""
    res, a_min, n = 0.5, -4.0, 16
    x = -(a_min + (np.arange(n) + 0.5) * res)  # the bins' centres, along (-1, 0) on n = (0, 1), ρ = 2
    judged = np.arange(n) != 2  # one bin not judged yet: it keeps its evidence
    state = judged.astype(np.int8)
    counts = np.ones((mirror.N_VERDICTS, n), np.float32)
    line = (0.0, 1.0, 2.0, a_min, res, 0.0, 0.0)  # n, ρ, a_min, bin size; the view
    pane = (1.0, 0.0, 1.0)  # x = 1, along (0, 1)
    hidden = mirror.unjudge_seen_through(state, counts, *line, *pane, np.array([[0.0, 3.0]]))
    unjudged = (x > 1.0) & judged
    assert hidden == unjudged.sum() == 5
    assert (state == np.where(unjudged, 0, judged)).all()
    assert (counts == np.where(unjudged, 0.0, 1.0)).all()
    # A pane that ends below where those sight lines cross x = 1 hides nothing.
    state[:] = 1
    assert mirror.unjudge_seen_through(state, counts, *line, *pane, np.array([[-3.0, 0.0]])) == 0
    assert (state == 1).all()


class OneBeam:
    """One beam from the origin crossing the line y = 1 at 60°, the reflected ray there meeting a
    mapped surface 0.6 m on (cell `source`), judged by `mirror.verify_line` on a 6 m × 6 m grid."""

    def __init__(self) -> None:
        self.spec = spec = GridSpec(0.15, 40, 40, -3.0, -3.0)
        self.size = size = spec.width * spec.height
        self.d = np.array([math.cos(math.radians(60.0))]), np.array([math.sin(math.radians(60.0))])
        self.t = 1.0 / self.d[1][0]  # to the line
        self.hx = self.t * self.d[0][0]
        qx, qy = self.hx + 0.6 * self.d[0][0], 1.0 - 0.6 * self.d[1][0]  # along the reflected ray
        row, col = spec.world_to_cell(qx, qy)
        self.source = row * spec.width + col
        self.hits = np.zeros(size, np.int32)
        self.hits[self.source] = 10
        self.pos_x, self.pos_y = np.zeros(size, np.float32), np.zeros(size, np.float32)
        self.pos_x[self.source], self.pos_y[self.source] = 10 * qx, 10 * qy

    def verdicts(
        self,
        echo_past_m: float,
        *,
        doubted: np.ndarray | None = None,
        glass: np.ndarray | None = None,
        dirs: np.ndarray | None = None,
        glass_lines: Sequence[Sequence[float]] = (),
        glass_state: int = 0,
    ) -> np.ndarray:
        """The counts per verdict, the echo `echo_past_m` beyond the line."""
        spec, size, g = self.spec, self.size, MapperConfig().glass
        none = np.zeros(size, np.bool_)
        counts = np.zeros((mirror.N_VERDICTS, 40), np.float32)
        states = np.full((len(glass_lines), 80), glass_state, np.int8)
        mirror.verify_line(
            0.0, 0.0, *self.d, np.array([self.t + echo_past_m]), np.array([np.nan]), 0.0, 1.0, 1.0, -3.0,
            self.hits, 1, self.hits, self.pos_x, self.pos_y, np.zeros(size, np.float32),
            np.zeros(size, np.int32), False, 0.0, spec.origin_x, spec.origin_y, spec.resolution,
            spec.width, spec.height, g.min_pane_distance_m, g.end_gap_m, g.match_tolerance_m, 20.0, 8.0,
            np.array([np.inf]), np.array([-1], np.int32), np.array(glass_lines, np.float64).reshape(-1, 5),
            states, np.zeros(1, np.bool_), np.zeros(1, np.bool_), 0, False, np.array([-1], np.int32),
            counts, none if doubted is None else doubted, np.zeros(6), none if glass is None else glass,
            np.zeros(size, np.uint64) if dirs is None else dirs,
        )  # fmt: skip
        return counts


def test_a_source_the_mapper_doubts_or_glass_seen_askew_predicts_no_miss() -> None:
    """A beam crosses the line y = 1 at 60° and echoes 1.5 m past it; the reflected ray meets a mapped
    surface 0.6 m from the line, whose ghost would have come first: a miss, unless the mapper doubts
    that surface (its echoes as weak as a mirror image's), or it is glass (a found pane's own echoes)
    that echoed only to directions far from the reflected ray's: glass passes such a ray on. A doubted
    surface's image, R² weaker than a ghost, is no match either where the echo does lie on it."""
    beam = OneBeam()
    c = beam.source

    def misses(**sources: np.ndarray) -> float:
        return float(beam.verdicts(1.5, **sources)[mirror.V_MISS].sum())

    assert misses() == 1.0
    doubted = np.zeros(beam.size, np.bool_)
    doubted[c] = True
    assert misses(doubted=doubted) == 0.0
    assert beam.verdicts(0.6)[mirror.V_MATCH].sum() == 1.0
    assert beam.verdicts(0.6, doubted=doubted).sum() == 0.0
    dirs = np.zeros(beam.size, np.uint64)
    dirs[c] = direction_bit(0.0, 1.0)  # seen square on from below: the reflected ray runs at 30° to that
    assert misses(glass=doubted, dirs=dirs) == 0.0
    dirs[c] |= direction_bit(beam.d[0][0], -beam.d[1][0])  # seen along the reflected ray too: it would show
    assert misses(glass=doubted, dirs=dirs) == 1.0


def test_an_image_whose_echo_and_source_lie_behind_other_glass_is_no_evidence() -> None:
    """A beam crosses the line y = 1 at 60°; its reflected ray meets a mapped surface 0.6 m on, and the
    echo comes back exactly where that surface's image would be: a match. Unless the beam and the
    reflected ray both go on through another found glass wall: then the echo is as well a surface
    seen through that glass. Not where that wall is not (its bins there not part of it), nor where
    only the beam goes through it."""
    beam = OneBeam()

    def matches(glass_lines: list[list[float]], state: int = 1) -> float:
        counts = beam.verdicts(0.6, glass_lines=glass_lines, glass_state=state)
        return float(counts[mirror.V_MATCH].sum())

    a_min = -6.0  # the walls' bins, from
    assert matches([]) == 1.0
    through_both = [1.0, 0.0, beam.hx + 0.1, 7.0, a_min]  # x = hx + 0.1: the echo and the surface beyond
    assert matches([through_both]) == 0.0
    assert matches([through_both], state=-1) == 1.0  # not part of the wall there: no glass to see through
    through_the_beam = [0.0, 1.0, 1.3, 7.0, a_min]  # y = 1.3: the echo beyond it, the surface before it
    assert matches([through_the_beam]) == 1.0
    assert matches([[*through_both[:3], 0.0, a_min]]) == 1.0  # the line under test itself (ident 0)


def test_down_a_corridor_along_glass_offices_no_pane_is_found_across_the_robots_lane() -> None:
    # The built-in corridor: ten panes to the offices on the north, their partitions 2.41 m apart, the
    # end wall beyond. Seen through the glass, one office's walls mirror another's across lines
    # through the corridor; panes found there stood in the robot's way (a mission failed, "the free
    # cells next to the start are cut off from the goal").
    w = World.load("corridor")
    start, end = (0.8, 0.9), (11.2, 0.9)
    half = RobotConfig().inscribed_radius_m + 0.15  # the robot's half-width and a cell

    def in_lane(p: tuple[float, float], q: tuple[float, float]) -> bool:
        f = np.linspace(0.0, 1.0, 200)
        x, y = p[0] + f * (q[0] - p[0]), p[1] + f * (q[1] - p[1])
        return bool(((x >= start[0]) & (x <= end[0]) & (abs(y - start[1]) < half)).any())

    for seed in (0, 1, 2):
        across: list[tuple[float, float]] = []

        def look(m: GlassAwareMapper) -> None:
            across.extend(p for p, q in m.panes() if in_lane(p, q))  # noqa: B023 (called at once)

        m = drive(w, start, end, seed=seed, steps=868, spec=GridSpec.around(6.0, 2.5, 16.0, 9.0, 0.15),
                  each_second=look)  # fmt: skip
        assert across == [], (seed, across)
        assert found(m, (0.0, 2.0), (11.0, 2.0)) >= 0.9  # the glass wall itself is found


def eval_drive_maps(
    name: str, *, seed: int, method: int, laser: LaserParams | None = None, raw: bool = False
) -> tuple[World, GridSpec, GlassAwareMapper, Any]:
    """A built-in world's eval drive mapped as the eval maps it: the glass-aware map, and the raw
    one when asked (else None)."""
    from glassbot.evaluation.evaluate import EvalSettings, eval_grid, simulate_world
    from glassbot.evaluation.simulate import build_map
    from glassbot.mapper import RawMapper

    w = World.load(name)
    settings = EvalSettings(seed=seed, method=method, laser=laser or LaserParams())
    spec = eval_grid(w, settings.config.mapper.resolution_m)
    runs = simulate_world(w, settings)
    cfg = settings.config
    aware = build_map(runs.glass, GlassAwareMapper, spec, cfg.mapper, cfg.daemon)
    return w, spec, aware, build_map(runs.glass, RawMapper, spec, cfg.mapper, cfg.daemon) if raw else None


def test_a_rooms_corner_mirrors_its_walls_into_each_other_but_is_no_pane() -> None:
    # The built-in glass room, method 2 (towards the glass at 45°, then along it): across a corner's
    # bisector one wall is the exact mirror image of the other, so every beam there matches, and
    # under full speckle two in three of the far wall's echoes (seen at grazing incidence) come 0.7
    # decades under their "sources" on the near one. Panes were found on those bisectors, across the
    # lanes round the glass room. A mirror's images are weaker than that nearly always: no pane off
    # the glass.
    from glassbot.planner.costs import _segment_distance

    w = World.load("glass_room")
    glass = [(a, b) for a, b, is_glass in zip(
        zip(w.segments.ax, w.segments.ay, strict=True), zip(w.segments.bx, w.segments.by, strict=True),
        w.segments.glass, strict=True) if is_glass]  # fmt: skip

    def on_glass(p: tuple[float, float]) -> bool:
        return any(_segment_distance(*p, *a, *b) < 0.2 for a, b in glass)

    for seed in (0, 1):
        panes = eval_drive_maps("glass_room", seed=seed, method=2)[2].panes()
        off = [(p, q) for p, q in panes if not all(map(on_glass, (p, q, np.add(p, q) / 2.0)))]
        assert off == [], (seed, off)
        assert sum(math.dist(p, q) for p, q in panes) >= 1.8  # the west wall: 2.1 m of glass by its door


def test_a_line_placed_off_its_pane_moves_onto_the_panes_own_echoes() -> None:
    # Votes from coincidental pairs (two parallel screens, walls opposite each other) can place a line
    # a dozen centimetres off the glass; the pane's near-normal echoes still support it there. Here a
    # line 12 cm beyond a pane at y = 3 is under test while the robot drives past the pane square on
    # to it: it moves onto the glass, once.
    w = world([pane((1.0, 3.0), (7.0, 3.0))])

    class Misplaced(GlassAwareMapper):
        def __init__(self, spec: GridSpec, config: MapperConfig) -> None:
            super().__init__(spec, config)
            self.placed = self._new_line(math.pi / 2, 3.12)
            self.lines.append(self.placed)

    m = drive(w, (1.5, 1.8), (6.5, 1.8), steps=160, mapper=Misplaced)
    line = next(line for line in m.lines if line.ident == m.placed.ident)
    assert line.recentred
    assert abs(line.rho - 3.0) < 0.03
    assert m.stats["lines_recentred"] >= 1


def test_sparse_reflection_noise_stays_out_where_the_paper_lowers_it_but_walls_seen_through_glass_stay() -> (
    None
):
    # A strongest-echo receiver and dusty panes (the paper's sparse regime): a beam through the pane
    # reports the ghost only when its fading wins, so the ghost row behind env1's panes is hit in a
    # dozen scans and passed through in some two hundred. The paper's counters lower it; echoes
    # that repeat must not outvote them there. A wall seen through the glass room is lowered by the
    # paper too, but it stops every beam that reaches it: it stays.
    from glassbot.mapper import metrics

    sparse = LaserParams(echo="strongest", glass_backscatter=0.0005)
    w, spec, aware, raw = eval_drive_maps("env1", seed=0, method=1, laser=sparse, raw=True)
    truth = w.rasterize(spec).occupied
    obstacles = aware.classify() == CellClass.OBSTACLE
    assert metrics.phantoms(obstacles, truth) * 2 <= metrics.phantoms(raw.hits > 0, truth)

    w, spec, aware, _ = eval_drive_maps("glass_room", seed=0, method=1, laser=sparse)
    obstacles = aware.classify() == CellClass.OBSTACLE
    east = [spec.world_to_cell(9.95, y) for y in np.arange(0.2, 4.0, 0.15)]  # the outer east wall
    assert sum(bool(obstacles[r, c]) for r, c in east) >= 0.9 * len(east)
    assert all(aware.paper.sdc[r, c] <= 0 for r, c in east[:5])  # what the paper's counters say there


@pytest.mark.parametrize("seed", [2, 3])
def test_a_pane_seen_square_on_from_afar_stays_though_its_oblique_beams_pass_it(seed: int) -> None:
    # In the glass corridor (laser seeds 2 and 3) the robot passes the north glass 1.55 m off. The
    # pane's own near-normal echoes make its cells; the beams that meet it obliquely go through them,
    # more scans than echo there, and the paper's counters lower them. Those are the passes of
    # reflection noise too, but the pane's echo is bright: the map the daemon plans on keeps it.
    from glassbot.evaluation.evaluate import EvalSettings, evaluate_world

    r = evaluate_world(World.load("glass_corridor"), EvalSettings(seed=seed, method=1), alignment=False)
    assert r.planner_map.pane_recall >= 0.9
