"""The scan-to-map matcher on constructed scans: it finds a known offset, it says when a corridor leaves
the pose open along its length, and mirror images and glass do not pull it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from glassbot.config import LocalizationConfig, MapperConfig
from glassbot.localization import Glass, MatchMap, ScanPoints, Window, match
from glassbot.localization.field import coarse_kernel, rebuild_field
from glassbot.localization.targets import update_targets
from glassbot.mapper import CellClass, GridSpec, TransparentMapper
from glassbot.types import Pose2D
from tests.mapper_scans import Segment, cast, scan

CFG = LocalizationConfig()
TRACK = Window(CFG.search_m, math.radians(CFG.search_deg), 2.0, 2.0)


def mapped(segs: list[Segment], spec: GridSpec, start: Pose2D, step: Pose2D, scans: int) -> MatchMap:
    """A drive through `segs` mapped by the paper's mapper from true poses, and its match map."""
    m = TransparentMapper(spec, MapperConfig())
    mm = MatchMap(spec, CFG.gate_m)
    rng = np.random.default_rng(0)
    pose = start
    for k in range(scans):
        s = scan(cast(pose, segs, rng))
        m.update(s, pose, k > 0)
        pts = ScanPoints(s, 0.5, 20.0, 1)
        mm.add_points(pts.px, pts.py, pts.n, pose)
        update_targets(mm, m, m.classify())
        pose = pose.compose(step)
    return mm


def matched(mm: MatchMap, segs: list[Segment], true: Pose2D, prior: Pose2D, glass: Glass | None = None):  # type: ignore[no-untyped-def]
    pts = ScanPoints(scan(cast(true, segs, np.random.default_rng(7))), 0.5, 20.0, CFG.beam_stride)
    return match(mm, pts, prior, TRACK, glass=glass or Glass.none(), config=CFG)


ROOM = [
    Segment(0, 0, 6, 0),
    Segment(6, 0, 6, 4),
    Segment(6, 4, 0, 4),
    Segment(0, 4, 0, 0),
    Segment(2, 1, 2.5, 1.3),  # a cupboard, a desk, a pillar: walls at all angles
    Segment(4, 3, 4.6, 2.6),
    Segment(1, 3, 1.3, 3.4),
]


@pytest.fixture(scope="module")
def room_map() -> MatchMap:
    spec = GridSpec.around(3.0, 2.0, 8.0, 6.0, 0.15)
    return mapped(ROOM, spec, Pose2D(0.8, 0.6, 0.3), Pose2D(0.03, 0.0, 0.01), 120)


@pytest.mark.parametrize(
    "offset", [(0.10, -0.05, 2.0), (-0.12, 0.10, -3.0), (0.04, 0.13, 3.5), (0.0, 0.0, 0.0)]
)
def test_a_known_offset_is_recovered_within_2_cm_and_half_a_degree(
    room_map: MatchMap, offset: tuple[float, float, float]
) -> None:
    true = Pose2D(3.0, 2.0, 0.4)
    dx, dy, dth = offset
    prior = Pose2D(true.x + dx, true.y + dy, true.theta + math.radians(dth))
    m = matched(room_map, ROOM, true, prior)
    assert m.pose.distance_to(true) <= 0.02
    assert abs(math.degrees(m.pose.theta - true.theta)) <= 0.5
    assert m.degenerate == ()
    assert m.score > 0.9 and m.beams > 400
    assert m.constrained() == m.pose  # nothing to leave to the prior


def test_a_featureless_corridor_reports_its_length_as_degenerate_instead_of_a_wrong_fix() -> None:
    corridor = [Segment(-30, -1.0, 30, -1.0), Segment(-30, 1.2, 30, 1.2)]  # 60 m: no end in range
    spec = GridSpec.around(0.0, 0.0, 64.0, 8.0, 0.15)
    mm = mapped(corridor, spec, Pose2D(-3.0, 0.1, 0.0), Pose2D(0.04, 0.0, 0.0), 150)
    true = Pose2D(0.5, 0.1, 0.02)
    prior = Pose2D(true.x - 0.12, true.y + 0.06, true.theta - math.radians(2.0))
    m = matched(mm, corridor, true, prior)
    assert len(m.degenerate) == 1
    along = m.degenerate[0]
    assert abs(along[0]) > 0.99  # the corridor's axis
    fix = m.constrained()
    assert fix.x == pytest.approx(prior.x, abs=1e-3)  # left as odometry had it
    assert abs(fix.y - true.y) <= 0.02  # across the corridor, and in heading, the scan decides
    assert abs(math.degrees(fix.theta - true.theta)) <= 0.5


# Glass: a pane at y = 2 between the robot and a wall at y = 3.5 behind it. The scan sees the wall
# through the pane, and a mirror image 0.2 m in front of it (the "ghost" segment) over the middle.
PANE = Segment(0.5, 2.0, 5.5, 2.0, glass=True)
BEHIND = Segment(0.0, 3.5, 6.0, 3.5)
GHOST = Segment(1.0, 3.3, 5.0, 3.3)
WALLS = [Segment(0, 0, 6, 0), Segment(6, 0, 6, 3.5), Segment(0, 3.5, 0, 0), Segment(1.5, 0.5, 1.5, 1.0)]


def glass_layers(spec: GridSpec, ghost_cells: bool, pane_segment: bool) -> Glass:
    n = spec.width * spec.height
    panes = np.zeros(n, np.bool_)
    ghosts = np.zeros(n, np.int32)
    hits = np.zeros(n, np.int32)
    xs = np.linspace(GHOST.x0, GHOST.x1, 200)
    rows, cols = spec.world_to_cells(xs, np.full_like(xs, GHOST.y0))
    if ghost_cells:
        ghosts[rows * spec.width + cols] = 10  # the mapper saw only mirror images there
    segments = np.array([[PANE.x0, PANE.y0, PANE.x1, PANE.y1]]) if pane_segment else np.zeros((0, 4))
    return Glass(panes, ghosts, hits, segments)


@pytest.mark.parametrize(("ghost_cells", "pane_segment"), [(True, False), (False, True)])
def test_mirror_images_through_known_glass_do_not_pull_the_match(
    ghost_cells: bool, pane_segment: bool
) -> None:
    spec = GridSpec.around(3.0, 1.75, 8.0, 6.0, 0.15)
    mm = mapped([*WALLS, BEHIND], spec, Pose2D(1.0, 1.0, 0.2), Pose2D(0.03, 0.0, 0.0), 100)
    true = Pose2D(3.0, 1.2, math.radians(80.0))  # facing the pane
    prior = Pose2D(true.x + 0.02, true.y - 0.02, true.theta + math.radians(0.3))  # a scan's drift
    seen = [*WALLS, BEHIND, GHOST]  # what this scan returns: the ghost in front of the far wall
    fooled = matched(mm, seen, true, prior)
    assert fooled.pose.distance_to(true) > 0.08  # the ghosts pull the match toward the far wall
    glass = glass_layers(spec, ghost_cells, pane_segment)
    right = matched(mm, seen, true, prior, glass)
    assert right.pose.distance_to(true) <= 0.02
    # Fewer walls are left to match (the far one only through the pane): the heading is looser.
    assert abs(math.degrees(right.pose.theta - true.theta)) <= 1.0
    assert right.beams < fooled.beams


def test_pane_cells_and_ghost_dominated_cells_are_no_targets() -> None:
    spec = GridSpec(0.15, 10, 10)
    classes = np.full(spec.shape, CellClass.FREE, np.int8)
    classes[2, 2:8] = CellClass.OBSTACLE
    panes = np.zeros(spec.shape, np.bool_)
    ghosts = np.zeros(spec.shape, np.int32)
    hits = np.zeros(spec.shape, np.int32)
    panes[2, 2] = True
    ghosts[2, 3], hits[2, 3] = 5, 2  # more mirror images than direct echoes
    ghosts[2, 4], hits[2, 4] = 2, 2  # as many: trusted
    mm = MatchMap(spec, CFG.gate_m)
    mm.update(classes, panes, ghosts, hits)
    assert mm.target.reshape(spec.shape)[2].tolist() == [False] * 4 + [True] * 4 + [False] * 2
    mm.update(classes)  # the paper's mapper: its OBSTACLE class alone
    assert mm.target.reshape(spec.shape)[2, 2:8].all()
    assert mm.cells == 6


def test_the_coarse_field_kept_by_stamping_equals_one_built_afresh() -> None:
    spec = GridSpec(0.15, 40, 30)
    mm = MatchMap(spec, CFG.gate_m)
    rng = np.random.default_rng(3)
    for _ in range(20):
        classes = np.where(rng.random(spec.shape) < 0.05, CellClass.OBSTACLE, CellClass.FREE).astype(np.int8)
        mm.update(classes)
        fresh = np.zeros_like(mm.coarse)
        rebuild_field(mm.target, spec.width, spec.height, coarse_kernel(mm.radius), mm.radius, fresh)
        np.testing.assert_array_equal(mm.coarse, fresh)
        assert mm.cells == int(np.count_nonzero(classes == CellClass.OBSTACLE))
