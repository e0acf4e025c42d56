"""Where in a loaded map is the robot? A search of the map's free space, when no pose is given.

Every free cell on a two-cell lattice that is not next to an obstacle, at every heading in steps of
`HEADING_STEP`, is scored on the coarse field widened by `POOL_CELLS` (so that the lattice and the
heading steps cannot miss the pose), from a sparse subset of the beams. The best `CANDIDATES` are
then matched as after an outage (a local search and the refinement), and the best match wins — unless
another, elsewhere (`DISTINCT_M`, `DISTINCT_RAD`), explains the scan almost as well: a symmetric room
is not guessed in.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from glassbot.config import LocalizationConfig
from glassbot.localization import matcher
from glassbot.localization.field import MatchMap
from glassbot.localization.matcher import Glass, Match, ScanPoints, Window
from glassbot.pose_buffer import moved
from glassbot.types import Pose2D, wrap_angle

HEADING_STEP = math.radians(2.0)
POOL_CELLS = 2
CANDIDATES = 16
BEAMS = 90  # of the scan's end points, evenly spread
DISTINCT_M = 0.5
DISTINCT_RAD = math.radians(20.0)
AMBIGUITY = 0.03  # a rival within this share of the scan's echoes of the best makes the search fail


def pooled(field: npt.NDArray[np.float32], shape: tuple[int, int], radius: int) -> npt.NDArray[np.float32]:
    """The maximum of `field` over a (2r+1)² window around each cell."""
    grid = field.reshape(shape)
    out = grid.copy()
    for axis in (0, 1):
        src = out.copy()
        for k in range(1, radius + 1):
            lo = [slice(None)] * 2
            hi = [slice(None)] * 2
            lo[axis], hi[axis] = slice(k, None), slice(None, -k)
            np.maximum(out[tuple(lo)], src[tuple(hi)], out=out[tuple(lo)])
            np.maximum(out[tuple(hi)], src[tuple(lo)], out=out[tuple(hi)])
    return out.reshape(-1)


def distinct_peaks(
    scores: npt.NDArray[np.float64],
    xs: npt.NDArray[np.float64],
    ys: npt.NDArray[np.float64],
    ths: npt.NDArray[np.float64],
) -> list[Pose2D]:
    """The best-scoring poses, each `DISTINCT_M` or `DISTINCT_RAD` from every better one (at most
    `CANDIDATES`): a rival peak must be among them for the ambiguity test to see it."""
    taken: list[Pose2D] = []
    order = np.argsort(scores.reshape(-1))[::-1]
    for i in order[: CANDIDATES * 200]:
        p, k = divmod(int(i), ths.shape[0])
        pose = Pose2D(float(xs[p]), float(ys[p]), wrap_angle(float(ths[k])))
        if all(_distinct(pose, t) for t in taken):
            taken.append(pose)
            if len(taken) == CANDIDATES:
                break
    return taken


def _distinct(a: Pose2D, b: Pose2D) -> bool:
    return moved(a, b, DISTINCT_M, DISTINCT_RAD)


def global_search(
    mm: MatchMap, pts: ScanPoints, free: npt.NDArray[np.bool_], glass: Glass, cfg: LocalizationConfig
) -> Match | None:
    """The best unambiguous match over the free cells, or None."""
    spec = mm.spec
    rows, cols = np.divmod(np.flatnonzero(free & (mm.coarse == 0.0)), spec.width)
    lattice = (rows % 2 == 0) & (cols % 2 == 0)
    rows, cols = rows[lattice], cols[lattice]
    if rows.size == 0 or pts.n == 0:
        return None
    cx, cy = spec.cell_centres(rows, cols)
    xs, ys = np.ascontiguousarray(cx, dtype=np.float64), np.ascontiguousarray(cy, dtype=np.float64)
    ths = np.arange(0.0, 2.0 * math.pi, HEADING_STEP)
    pick = np.linspace(0, pts.n - 1, min(BEAMS, pts.n)).astype(np.int64)
    px, py = np.ascontiguousarray(pts.px[pick]), np.ascontiguousarray(pts.py[pick])
    scores = np.empty((xs.shape[0], ths.shape[0]))
    matcher.score_poses(
        px, py, px.shape[0], xs, ys, ths, pooled(mm.coarse, spec.shape, POOL_CELLS), spec.origin_x,
        spec.origin_y, spec.resolution, spec.width, spec.height, scores,
    )  # fmt: skip
    window = Window(POOL_CELLS * spec.resolution, HEADING_STEP)
    matches: list[Match] = []
    for start in distinct_peaks(scores, xs, ys, ths):
        matches.append(matcher.match(mm, pts, start, window, glass=glass, config=cfg))
    matches.sort(key=lambda m: m.score, reverse=True)
    best = matches[0]
    for other in matches[1:]:
        if _distinct(other.pose, best.pose) and other.score >= best.score - AMBIGUITY:
            return None
    return best
