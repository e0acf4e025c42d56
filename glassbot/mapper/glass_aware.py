"""The glass-aware mapper: the paper's WDC/SDC evidence, plus panes found from their mirror images.

Beyond the paper (docs/glass.md). Per scan:

1. the paper's `TransparentMapper` runs unchanged (cue 2: sparse reflection noise still finds glass);
2. echoes that the confirmed panes explain as mirror images are counted as ghosts, the others as
   direct hits (with the viewpoint and the RSSI, for later);
3. every few moving scans, the unexplained echoes vote for the panes that would make them mirror
   images (a Hough table over orientation and offset, RSSI-gated: cues 1 and 3);
4. the strongest hypotheses are verified beam by beam (`mirror.verify_line`): where along the line
   the predicted ghosts appear, the pane is; where beams pass beyond the predicted ghost, it is not.
   The pane's extent is that of its evidence, widened to a post or frame that bounds it;
5. when the set of panes changes, cells mapped before from echoes that the panes now explain are
   cleared (retroactive, cue 5).

Classes: OBSTACLE = a pane cell, a cell with `hit_obstacle_min` direct echoes, or the paper's SDC
obstacle not dominated by ghosts; CANDIDATE = one direct echo, or an SDC candidate not dominated by
ghosts; FREE where some beam passed; UNKNOWN elsewhere.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt

from glassbot import log
from glassbot.config import GlassConfig, MapperConfig
from glassbot.mapper import mirror
from glassbot.mapper.geometry import line_buffer, mark_passed, supercover
from glassbot.mapper.grid import CellClass, GridSpec
from glassbot.mapper.transparent import TransparentMapper
from glassbot.types import LaserScan, Pose2D

_log = log.get_logger(__name__)

Segment = tuple[tuple[float, float], tuple[float, float]]

# The reference RSSI of the map's surfaces: a high percentile (the bright, near-normal surfaces;
# ghosts can be many of the cells the robot sees most) over cells with this many echoes (at least
# this many such cells), refreshed every few scans (not classifications: a classify() more, by a live
# view or a map save, must not change the map a replay rebuilds); cells with fewer echoes than
# SUSPECT_MIN_ECHOES are not judged by their RSSI.
REFERENCE_MIN_ECHOES = 20
REFERENCE_MIN_CELLS = 10
REFERENCE_EVERY = 25
REFERENCE_PERCENTILE = 90.0
SUSPECT_MIN_ECHOES = 2
# A scan with this many matches on a line counts as a viewpoint that supports it.
MATCHES_PER_VIEW = 3
# A beam passes the cells before its own less this many (`geometry.mark_passed`).
PASS_SKIP = 1
# The recent exact votes (orientation, offset) a proposed line is placed by.
VOTE_RING = 40000
# A line whose own near-normal echoes (`mirror.OWN_ECHO_COS`; this many, fading as the verdicts do)
# lie on average this far off it along its normal is moved onto them (`_recentre`): over the range
# noise and bias (σ 1-2 cm, a bias up to 3 cm under D_min) and under `glass.match_tolerance_m`. Only
# when they lie along the line: spread less than RECENTRE_SPREAD_M about their mean, over a stretch
# of it (their places along it spread RECENTRE_EXTENT_M at least), with a slope against it under
# RECENTRE_SLOPE. A line a few degrees off a pane, or through a wall at a slant, meets that surface's
# echoes over a short stretch only, and further off it the further along.
RECENTRE_MIN_ECHOES = 20.0
RECENTRE_M = 0.05
RECENTRE_SPREAD_M = 0.05
RECENTRE_EXTENT_M = 0.3
RECENTRE_SLOPE = math.tan(math.radians(2.0))
# A door in a glass screen: a run of open bins this long at a pane's end (`continuations`), at a pane
# with direct echoes in this many of its bins (within GLASS_BAND_M of its line): a true screen's glass
# echoes near normal incidence, a false line of a room's symmetry has no echoes of its own.
OPENING_MIN_M = 0.3
OPENING_MAX_M = 2.0
OPENING_ECHO_BINS = 3
# A found pane's own echoes fall this far either side of it (range noise and a bias up to 3 cm): the
# cells whose echoes lie so near a pane are its glass (`_glass_sources`).
GLASS_BAND_M = 0.05
# The misses that a line's bins get where the laser or the robot's body went through them: no
# fading evidence of a pane outweighs having been there.
BEEN_THERE_MISSES = 1000.0


@dataclass(slots=True)
class PaneLine:
    """A pane hypothesis: the line n·p = ρ, with the beams' verdicts per one-cell bin along it."""

    phi: float
    rho: float
    a_min: float
    counts: npt.NDArray[np.float32]  # [verdict, bin], mirror.V_*, fading (GlassConfig.evidence_decay)
    born: int  # the management round it was proposed in
    ident: int
    # Per bin: 1 a pane, -1 open (beams pass beyond its predicted ghosts), 0 not yet judged. A bin is
    # judged again only when its (fading) evidence suffices, so a pane stays when the robot leaves.
    state: npt.NDArray[np.int8] = field(default_factory=lambda: np.zeros(0, np.int8))
    confirmed: bool = False
    # The box of the laser positions whose scans supported the line: a pane shows its ghosts from
    # everywhere in front of it, a coincidence of one viewpoint does not survive a move.
    view_box: list[float] = field(default_factory=lambda: [math.inf, math.inf, -math.inf, -math.inf])
    segments: list[tuple[float, float]] = field(default_factory=list)  # along-coordinates a0..a1
    # The line's own echoes near its normal, their signed distances o along n and places a along it:
    # [Σo, Σo², their number, Σa, Σa², Σao], fading as `counts` do (mirror.verify_line).
    own_echo: npt.NDArray[np.float64] = field(default_factory=lambda: np.zeros(6))
    recentred: bool = False  # moved onto its own echoes once (GlassAwareMapper._recentre)

    def seen_from(self, x: float, y: float) -> None:
        b = self.view_box
        b[0], b[1], b[2], b[3] = min(b[0], x), min(b[1], y), max(b[2], x), max(b[3], y)

    @property
    def baseline(self) -> float:
        """How far apart the laser positions that supported the line are (m)."""
        b = self.view_box
        return 0.0 if b[2] < b[0] else math.hypot(b[2] - b[0], b[3] - b[1])

    @property
    def normal(self) -> tuple[float, float]:
        return math.cos(self.phi), math.sin(self.phi)

    def bins(self, a0: float, a1: float, res: float) -> tuple[int, int]:
        """The bins b0 .. b1 - 1 of the stretch a0..a1 of the line (bins `res` long)."""
        return round((a0 - self.a_min) / res), round((a1 - self.a_min) / res)

    def bin_at(self, a: float, res: float) -> int:
        """The bin that holds the along-coordinate `a` (it may lie off the line's bins)."""
        return math.floor((a - self.a_min) / res)

    def been_there(self, b0: int, b1: int) -> None:
        """The laser or the robot's body went through bins b0 .. b1 (clipped to the line's): misses
        that no fading evidence of a pane outweighs."""
        lo, hi = max(0, b0), min(self.counts.shape[1], b1 + 1)
        if lo < hi:
            self.counts[mirror.V_MISS, lo:hi] += BEEN_THERE_MISSES

    @property
    def judged(self) -> bool:
        """Whether its bins have states yet (`GlassAwareMapper._segments` sizes them)."""
        return bool(self.state.shape[0] == self.counts.shape[1])

    def bin_middle(self, b: int, res: float) -> float:
        """The along-coordinate of bin `b`'s middle."""
        return self.a_min + (b + 0.5) * res

    def endpoints(self, a0: float, a1: float) -> Segment:
        nx, ny = self.normal
        return (
            (self.rho * nx - a0 * ny, self.rho * ny + a0 * nx),
            (self.rho * nx - a1 * ny, self.rho * ny + a1 * nx),
        )


class GlassAwareMapper:
    """WDC/SDC plus mirror geometry and RSSI; same interface as `TransparentMapper`."""

    def __init__(self, spec: GridSpec, config: MapperConfig) -> None:
        self.spec = spec
        self.config = config
        self.glass: GlassConfig = config.glass
        self.paper = TransparentMapper(spec, config)
        size = spec.width * spec.height
        self._hits = np.zeros(size, dtype=np.int32)
        self._hit_mask = np.zeros(size, dtype=np.uint16)  # where in each cell direct echoes fell
        # ... and where mostly echoes as bright as a surface's did (mirror.add_echoes), with the score
        # per sub-square that tells
        self._bright_mask = np.zeros(size, dtype=np.uint16)
        self._sub_score = np.zeros(size * mirror.SUB * mirror.SUB, dtype=np.int16)
        self._hit_dirs = np.zeros(size, dtype=np.uint64)  # from which directions (mapper/directions.py)
        self._ghosts = np.zeros(size, dtype=np.int32)
        self._view_x = np.zeros(size, dtype=np.float32)
        self._view_y = np.zeros(size, dtype=np.float32)
        self._rsum = np.zeros(size, dtype=np.float32)
        self._rcount = np.zeros(size, dtype=np.int32)
        self._pane_cells = np.zeros(size, dtype=np.bool_)
        self._pane_index = np.zeros(0, dtype=np.intp)  # the pane cells, flat, as last drawn
        self._behind = np.zeros(size, dtype=np.bool_)  # real surfaces seen through a known pane
        self._line = line_buffer(spec)
        self._beam_line = line_buffer(spec, config.d_max_m)  # a beam's, past the grid's edge too
        g = self.glass
        self._phi = np.arange(g.orientations, dtype=np.float64) * (math.pi / g.orientations)
        self._cos_phi = np.cos(self._phi)
        self._sin_phi = np.sin(self._phi)
        corners = [
            (spec.origin_x, spec.origin_y),
            (spec.origin_x + spec.width * spec.resolution, spec.origin_y),
            (spec.origin_x, spec.origin_y + spec.height * spec.resolution),
            (spec.origin_x + spec.width * spec.resolution, spec.origin_y + spec.height * spec.resolution),
        ]
        self._reach = max(math.hypot(x, y) for x, y in corners)  # |ρ| and |a| never exceed it
        self._rho_res = 0.5 * spec.resolution
        n_rho = math.ceil(2.0 * self._reach / self._rho_res) + 1
        self._acc = np.zeros((g.orientations, n_rho), dtype=np.float32)
        self._ring = np.full((VOTE_RING, 2), np.nan)
        self._ring_at = 0
        self._pos_x = np.zeros(size, dtype=np.float32)  # sums of the direct echoes' positions
        self._pos_y = np.zeros(size, dtype=np.float32)
        self._nearest = np.full(size, np.inf, dtype=np.float32)  # the nearest range a cell was hit from
        self._scans = np.zeros(size, dtype=np.int32)  # scans that hit a cell directly
        self._passed = np.zeros(size, dtype=np.int32)  # scans whose beams went through a cell
        self._pass_scan = np.full(size, -1, dtype=np.int32)
        self._last_scan = np.full(size, -1, dtype=np.int32)
        self._scan_index = 0
        self.lines: list[PaneLine] = []
        self._next_ident = 0
        self._reference: float | None = None  # the typical normalised RSSI of a surface
        self._reference_scan = -REFERENCE_EVERY  # the scan index of the last refresh
        self._doubted: npt.NDArray[np.bool_] | None = None  # _doubted_sources, flat
        self._doubted_scan = -REFERENCE_EVERY
        self._band = np.zeros(0, dtype=np.intp)  # the cells beside the panes (_rebuild_panes), flat
        self._glass: npt.NDArray[np.bool_] | None = None  # _glass_sources, flat
        self._glass_scan = -REFERENCE_EVERY
        self._moved_scans = 0
        self._round = 0
        self._continued: tuple[int, npt.NDArray[np.bool_]] | None = None  # (round, continuations())
        self._walls: tuple[int, tuple[npt.NDArray[np.float64], npt.NDArray[np.int8]]] | None = None
        self._panes = np.zeros((0, 6), dtype=np.float64)
        self._segment_buffer = np.zeros((0, 2))  # mirror.line_segments' output
        self._last_sensor: tuple[float, float] | None = None
        self.stats = {
            "ghost_echoes": 0, "votes": 0, "cells_cleared": 0, "panes_rejected": 0, "lines_recentred": 0,
        }  # fmt: skip

    # --- layers -------------------------------------------------------------------------------
    @property
    def sdc(self) -> npt.NDArray[np.int64]:
        return self.paper.sdc

    @property
    def seen(self) -> npt.NDArray[np.bool_]:
        return self.paper.seen

    @property
    def hits(self) -> npt.NDArray[np.int32]:
        return self._hits.reshape(self.spec.shape)

    @property
    def hit_mask(self) -> npt.NDArray[np.uint16]:
        """Per cell, the sub-squares its direct echoes fell in (`mirror.sub_bit`)."""
        return self._hit_mask.reshape(self.spec.shape)

    def surface_mask(self) -> npt.NDArray[np.uint16]:
        """Per cell, where in it the surface that its echoes show lies (a new array): the sub-squares
        most of whose echoes were brighter than a suspected ghost's, where some were; else every one
        its echoes fell in. What the planner and the stopping box place the cell's obstacle by
        (`MapPipeline.surfaces`): a wall's mirror image in a door jamb's cell is not the jamb."""
        mask: npt.NDArray[np.uint16] = np.where(self._bright_mask != 0, self._bright_mask, self._hit_mask)
        return mask.reshape(self.spec.shape)

    @property
    def hit_dirs(self) -> npt.NDArray[np.uint64]:
        """Per cell, the sectors of the directions its direct echoes came from (`directions.py`)."""
        return self._hit_dirs.reshape(self.spec.shape)

    @property
    def ghosts(self) -> npt.NDArray[np.int32]:
        return self._ghosts.reshape(self.spec.shape)

    @property
    def pane_cells(self) -> npt.NDArray[np.bool_]:
        return self._pane_cells.reshape(self.spec.shape)

    @property
    def inferred_panes(self) -> npt.NDArray[np.bool_]:
        """Pane cells no echo came from: inferred from mirror images alone, which later views may
        withdraw (a new array)."""
        inferred: npt.NDArray[np.bool_] = self._pane_cells & (self._hits == 0)
        return inferred.reshape(self.spec.shape)

    def echo_statistics(self) -> dict[str, npt.NDArray[Any]]:
        """The direct echoes' statistics beside their counts, as [row, col] views: where in each cell
        they fell and whence, the sums of their viewpoints, positions and RSSI, the nearest range they
        came from and the scans that saw the cell. A saved map keeps them, so that a restart reads its
        cells as the mapper that saved them did: which are specular, where a mirror image's source lies."""
        shape = self.spec.shape
        return {
            "hit_mask": self._hit_mask.reshape(shape),
            "hit_bright_mask": self._bright_mask.reshape(shape),
            "hit_dirs": self._hit_dirs.reshape(shape),
            "hit_view_x": self._view_x.reshape(shape),
            "hit_view_y": self._view_y.reshape(shape),
            "hit_x_sum": self._pos_x.reshape(shape),
            "hit_y_sum": self._pos_y.reshape(shape),
            "hit_rssi_sum": self._rsum.reshape(shape),
            "hit_rssi_count": self._rcount.reshape(shape),
            "hit_nearest": self._nearest.reshape(shape),
            "hit_scans": self._scans.reshape(shape),
            "passed_scans": self._passed.reshape(shape),
        }

    def layers(self) -> dict[str, npt.NDArray[Any]]:
        out = self.paper.layers()
        out.update(
            hits=self.hits.copy(),
            ghosts=self.ghosts.copy(),
            panes=self.pane_cells.copy(),
            classes=self.classify(),
        )
        out.update((name, a.copy()) for name, a in self.echo_statistics().items())
        return out

    def panes(self) -> list[Segment]:
        """The confirmed panes, as segments in the map frame."""
        return [line.endpoints(a0, a1) for line in self.lines if line.confirmed for a0, a1 in line.segments]

    # --- the update ---------------------------------------------------------------------------
    def update(self, scan: LaserScan, sensor_pose: Pose2D, moved: bool) -> None:
        """One scan from `sensor_pose` (robot ⊕ mount); `moved` is Alg. 1 line 8 (MotionGate)."""
        self.paper.update(scan, sensor_pose, moved)
        self._scan_index += 1
        spec, g, cfg = self.spec, self.glass, self.config
        sx, sy = float(sensor_pose.x), float(sensor_pose.y)
        if not spec.contains(*spec.world_to_cell(sx, sy)):
            return
        raw = np.asarray(scan.ranges, dtype=np.float64)
        n = raw.shape[0]
        angles = sensor_pose.theta + scan.angle_min + np.arange(n) * scan.angle_increment
        dirx, diry = np.cos(angles), np.sin(angles)
        valid = (raw >= cfg.d_min_m) & (raw <= cfg.d_max_m)
        ranges = np.where(valid, raw, 0.0)
        too_near = (raw > 0.0) & (raw < cfg.d_min_m)
        use_rssi = g.rssi and scan.intensities is not None
        if scan.intensities is not None:
            intensity = np.asarray(scan.intensities, dtype=np.float64)
            ok = valid & (intensity > 0)
            rssi = np.full(n, np.nan)
            # Normalised to 1 m: the power of a surface falls with r², 2 decades per decade of range.
            rssi[ok] = intensity[ok] + 2.0 * g.rssi_counts_per_decade * np.log10(ranges[ok])
        else:
            rssi = np.full(n, np.nan)
        margin = g.rssi_margin_decades * g.rssi_counts_per_decade
        tol = g.match_tolerance_m
        common = (spec.origin_x, spec.origin_y, spec.resolution, spec.width, spec.height)

        ghost = np.zeros(n, dtype=np.bool_)
        pane_t = np.full(n, np.inf)
        pane_owner = np.full(n, -1, dtype=np.int32)
        # What can be mirrored: the direct hits, less the panes themselves (a pane shows in a mirror
        # only by its faint near-normal echo; its own cells as sources made phantom lines behind it).
        surface = self._hits
        if self._panes.shape[0]:
            surface = self._hits.copy()
            surface[self._pane_index] = 0
        if self._panes.shape[0] and g.mirror:
            self.stats["ghost_echoes"] += mirror.explain_beams(
                sx, sy, dirx, diry, ranges, rssi, self._panes, surface, g.surface_min_hits,
                self._hits, self._pos_x, self._pos_y, self._rsum, self._rcount, use_rssi, margin, *common,
                g.min_pane_distance_m, g.end_gap_m, tol, ghost, pane_t, pane_owner, self._hit_mask,
            )  # fmt: skip
        mirror.add_echoes(
            sx, sy, dirx, diry, ranges, rssi, ghost, pane_t, *common,
            self._hits, self._ghosts, self._view_x, self._view_y, self._rsum, self._rcount, self._behind,
            self._pos_x, self._pos_y, self._nearest, self._scan_index, self._last_scan, self._scans,
            self._hit_mask, self._hit_dirs, self._sub_score, self._bright_mask, self._faint_below(use_rssi),
            g.suspect_min_range_m,
        )  # fmt: skip
        # The scans whose beams went through each cell (a ghost's beam turned at its pane).
        unexplained = np.where(ghost, 0.0, ranges)
        mark_passed(
            sx, sy, dirx, diry, unexplained, *common, PASS_SKIP,
            self._scan_index, self._beam_line, self._pass_scan, self._passed,
        )  # fmt: skip
        if not g.mirror:
            return
        self._refute_crossed(sx, sy)
        if not moved:
            return
        self._moved_scans += 1
        claimed = np.full(n, -1, dtype=np.int32)
        doubted, glass = self._doubted_sources(), self._glass_sources()
        lines, states = self._glass_lines()
        for line in sorted(self.lines, key=lambda line: not line.confirmed):  # the confirmed claim first
            nx, ny = line.normal
            matched = mirror.verify_line(
                sx, sy, dirx, diry, ranges, rssi, nx, ny, line.rho, line.a_min, surface,
                g.surface_min_hits, self._hits, self._pos_x, self._pos_y, self._rsum, self._rcount,
                use_rssi, margin, *common,
                g.min_pane_distance_m, g.end_gap_m, tol, cfg.d_max_m, g.no_echo_reach_m,
                pane_t, pane_owner, lines, states, ghost, too_near, line.ident, line.confirmed, claimed,
                line.counts, doubted, line.own_echo, glass, self._hit_dirs,
            )  # fmt: skip
            if matched >= MATCHES_PER_VIEW:
                line.seen_from(sx, sy)
        if self._moved_scans % g.vote_every_scans == 0:
            offset = (self._moved_scans // g.vote_every_scans) % g.vote_stride
            votes, self._ring_at = mirror.vote_mirrors(
                sx, sy, dirx, diry, unexplained, rssi, g.vote_stride, offset, surface,
                g.surface_min_hits, self._hits, self._pos_x, self._pos_y, self._rsum, self._rcount,
                use_rssi, margin, *common, self._cos_phi, self._sin_phi, -self._reach, self._rho_res,
                g.min_pane_distance_m, g.end_gap_m, self._acc, self._ring, self._ring_at,
            )  # fmt: skip
            self.stats["votes"] += votes
            self._manage()

    # --- hypotheses ---------------------------------------------------------------------------
    def _manage(self) -> None:
        """Refine, confirm, trim or drop the lines under test; propose new ones from the vote table.

        Greedy, one pane a round: the line whose verdicts support a pane most strongly is confirmed,
        and its ghosts leave the surfaces. The other lines keep their evidence, less the bins their
        viewpoints saw through the new pane (`_forget_behind`); the rest fades (`evidence_decay`),
        and from now on the pane's explained echoes and claimed matches no longer count for them.
        Resetting every other line instead, as this did before, let a run of false panes (a room's
        midline between two opposite walls, one seen through glass) wipe a true pane's evidence
        each time one was confirmed or trimmed, until the true line expired unconfirmed: glass_room's
        south-west corner, hit at 45° (docs/glass.md).
        """
        g = self.glass
        self._round += 1
        changed = False
        for line in self.lines:
            line.counts *= g.evidence_decay
            line.own_echo *= g.evidence_decay
            if self._recentre(line) and line.confirmed:
                changed = True
        keep: list[PaneLine] = []
        best: tuple[float, PaneLine, list[tuple[float, float]]] | None = None
        for line in self.lines:
            segments = self._segments(line)
            if line.confirmed:
                if segments != line.segments:
                    changed = True
                    line.segments = segments
                    if not segments:
                        line.confirmed = False
                        line.born = self._round
                        _log.debug(
                            "glass pane withdrawn", line=f"{math.degrees(line.phi):.1f}° {line.rho:.2f} m"
                        )
                keep.append(line)
                continue
            if segments and line.baseline >= g.min_baseline_m:
                score = sum(float(self._matched(line, a0, a1)) for a0, a1 in segments)
                if best is None or score > best[0]:
                    best = (score, line, segments)
            if self._round - line.born > g.candidate_rounds:
                self._suppress(line.phi, line.rho)
                self.stats["panes_rejected"] += 1
                continue
            keep.append(line)
        self.lines = keep
        if best is not None:
            _, line, segments = best
            line.confirmed, line.segments = True, segments
            changed = True
            _log.debug("glass pane found", panes=[self._fmt(line, s) for s in segments])
            for other in self.lines:
                if other is not line:
                    self._forget_behind(other, line)
        self._propose()
        if changed:
            self._unjudge_behind_panes()
            self._rebuild_panes()

    def _recentre(self, line: PaneLine) -> bool:
        """Move the line onto its own echoes when they lie off it (`RECENTRE_M`); True if moved.

        A line is placed where its votes peak, and votes from coincidental pairs (two parallel glass
        screens, walls opposite each other) can put that peak a dozen centimetres off the glass. The
        pane's own echoes near normal incidence still fall within `match_tolerance_m` of the line and
        support it, so it is confirmed there; but every ghost it predicts is off by twice that, and the
        misses erode the pane while a proposal on the glass itself is refused as the same line. Its
        verdicts were judged for the old place and start again; its bins keep their state, so a
        confirmed pane stays where it was found until new views judge it anew. Once a line: a line
        through a wall at a slant finds that wall's echoes to one side of it wherever it lies, and
        moved each time would walk along the wall."""
        total, squares, n, along, along_sq, cross = (float(v) for v in line.own_echo)
        if line.recentred or n < RECENTRE_MIN_ECHOES:
            return False
        shift, mean_a = total / n, along / n
        var_a = along_sq / n - mean_a * mean_a
        if abs(shift) < RECENTRE_M or squares / n - shift * shift > RECENTRE_SPREAD_M**2:
            return False
        if var_a < RECENTRE_EXTENT_M**2 or abs(cross / n - mean_a * shift) > RECENTRE_SLOPE * var_a:
            return False  # from one spot, or at an angle to the line
        rho = line.rho + shift
        if any(self._near(other, line.phi, rho) for other in self.lines if other is not line):
            return False  # another line is already there
        _log.debug(
            "glass line moved onto its echoes",
            line=f"{math.degrees(line.phi):.1f}° {line.rho:.2f} m",
            by_m=round(shift, 3),
        )
        line.rho = rho
        line.recentred = True
        line.counts[:] = 0.0
        line.own_echo[:] = 0.0
        self.stats["lines_recentred"] += 1
        return True

    def _unjudge_behind_panes(self) -> None:
        """A confirmed pane's bins that its views saw through a stronger pane are unjudged, and it is
        trimmed or withdrawn with them: found before the glass in front of it was, it was judged on
        what came through that glass (two walls of an office behind it, mirrored onto each other
        across their bisector). Strongest first, so that a weaker pane never unjudges a stronger one."""
        panes = sorted(
            (line for line in self.lines if line.confirmed),
            key=lambda line: -float(line.counts[mirror.V_MATCH].sum() + line.counts[mirror.V_ECHO].sum()),
        )
        for k, pane in enumerate(panes):
            if not pane.confirmed:
                continue
            for other in panes[k + 1 :]:
                if not other.confirmed:
                    continue
                self._forget_behind(other, pane)
                segments = self._segments(other)
                if segments != other.segments:
                    other.segments = segments
                    if not segments:  # nothing left but what came through the glass: rejected
                        other.confirmed = False
                        self._suppress(other.phi, other.rho)
                        self.stats["panes_rejected"] += 1
                        _log.debug(
                            "glass pane withdrawn: seen through another",
                            line=f"{math.degrees(other.phi):.1f}° {other.rho:.2f} m",
                        )
        rejected = {id(line) for line in panes if not line.confirmed}
        self.lines = [line for line in self.lines if id(line) not in rejected]

    def _forget_behind(self, other: PaneLine, pane: PaneLine) -> None:
        """Unjudge the bins of `other` that its viewpoints saw through `pane`: that evidence came
        through the glass (ghosts read as surfaces), and beams through a known pane no longer count."""
        b = other.view_box
        if b[2] < b[0] or other.state.shape[0] == 0 or not pane.segments:
            return
        nx, ny = other.normal
        pnx, pny = pane.normal
        view_x, view_y = 0.5 * (b[0] + b[2]), 0.5 * (b[1] + b[3])
        mirror.unjudge_seen_through(
            other.state, other.counts, nx, ny, other.rho, other.a_min, self.spec.resolution,
            view_x, view_y, pnx, pny, pane.rho, np.array(pane.segments).reshape(-1, 2),
        )  # fmt: skip

    def _matched(self, line: PaneLine, a0: float, a1: float) -> float:
        b0, b1 = line.bins(a0, a1, self.spec.resolution)
        return float(line.counts[mirror.V_MATCH, b0:b1].sum())

    def _propose(self) -> None:
        g = self.glass
        free = min(g.max_lines - len(self.lines), g.proposals_per_round)
        acc = self._acc
        for _ in range(max(0, free)):
            k, b = np.unravel_index(int(np.argmax(acc)), acc.shape)
            if acc[k, b] < g.min_votes:
                return
            phi, rho = self._place(int(k), int(b))
            if any(self._near(line, phi, rho) for line in self.lines):
                self._suppress(phi, rho)
                continue
            self.lines.append(self._new_line(phi, rho))
            self._suppress(phi, rho)

    def _new_line(self, phi: float, rho: float) -> PaneLine:
        """A line under test from this round on, its bins one cell apart across the whole map."""
        n_bins = math.ceil(2.0 * self._reach / self.spec.resolution) + 1
        counts = np.zeros((mirror.N_VERDICTS, n_bins), np.float32)
        line = PaneLine(phi, rho, -self._reach, counts, self._round, self._next_ident)
        self._next_ident += 1
        return line

    def _place(self, k: int, b: int) -> tuple[float, float]:
        """The median of the recent exact votes in and around the table's peak bin: each vote is the
        bisector of an echo and its source, so the table's bins only group them."""
        n_phi = self._acc.shape[0]
        step = math.pi / n_phi
        phi0 = (k + 0.5) * step
        rho0 = (b + 0.5) * self._rho_res - self._reach
        # The mode of the votes, on a fine grid (0.25°, 1 cm) smoothed over its neighbours: votes
        # from wrong sources scatter around the peak, so their median is pulled, their mode is not.
        dphi_bins = np.arange(-1.5 * step, 1.5 * step + 1e-9, math.radians(0.25))
        rho_bins = np.arange(rho0 - 2.0 * self._rho_res, rho0 + 2.0 * self._rho_res + 1e-9, 0.01)
        near, i, j = mirror.vote_mode(
            self._ring, phi0, rho0, 1.5 * step, 2.0 * self._rho_res, dphi_bins, rho_bins
        )
        if near < 5:
            return phi0, rho0
        phi = phi0 + 0.5 * float(dphi_bins[i] + dphi_bins[i + 1])
        r = 0.5 * float(rho_bins[j] + rho_bins[j + 1])
        if phi < 0.0:
            phi, r = phi + math.pi, -r
        elif phi >= math.pi:
            phi, r = phi - math.pi, -r
        return phi, r

    def _near(self, line: PaneLine, phi: float, rho: float) -> bool:
        """Whether (φ, ρ) is `line` again: as steep, and near it where it matters — at its panes'
        ends, or where the laser is (ρ alone compares lines at the map's origin, far away)."""
        g = self.glass
        dphi = abs(line.phi - phi) % math.pi
        if min(dphi, math.pi - dphi) > math.radians(g.same_line_deg):
            return False
        points = [p for a0, a1 in line.segments for p in line.endpoints(a0, a1)]
        if not points and self._last_sensor is not None:
            nx, ny = line.normal
            sx, sy = self._last_sensor
            d = sx * nx + sy * ny - line.rho
            points = [(sx - d * nx, sy - d * ny)]
        if not points:
            return False
        nx, ny = math.cos(phi), math.sin(phi)
        return max(abs(x * nx + y * ny - rho) for x, y in points) <= g.same_line_m

    def _suppress(self, phi: float, rho: float) -> None:
        """Clear the votes of a line proposed or rejected, so the next peak is another line."""
        n_phi = self._acc.shape[0]
        step = math.pi / n_phi
        kw = max(1, math.ceil(math.radians(self.glass.same_line_deg) / step))
        bw = max(1, math.ceil(self.glass.same_line_m / self._rho_res))
        k0 = round(phi / step)
        for dk in range(-kw, kw + 1):
            kk, r = k0 + dk, rho
            if kk < 0 or kk >= n_phi:
                kk, r = kk % n_phi, -rho
            b0 = math.floor((r + self._reach) / self._rho_res)
            self._acc[kk, max(0, b0 - bw) : b0 + bw + 1] = 0.0

    def _segments(self, line: PaneLine) -> list[tuple[float, float]]:
        """The stretches of the line that hold a pane, each with enough evidence (`mirror.line_segments`).

        A bin holds a pane where predicted ghosts appeared (or the pane echoed) at least
        `support_ratio` times as often as beams passed beyond them; a post or frame on the line (direct
        echoes) joins the panes either side of it; a gap of bins not judged open is bridged up to
        `max_gap_bins`. Bins are judged only once their fading evidence reaches `bin_min_matches`. A
        run is a pane when `min_pane_bins` of its bins support one, they hold `weak_ratio` times more
        matches than "ghosts" as strong as their sources (half that once the line is confirmed: a
        symmetric room is no mirror, and corners' bisectors were confirmed at two matches to a
        strong one, and stayed) and, for a line not yet confirmed, `confirm_matches` matches.
        Widened to a post or frame within `frame_reach_m`, the pane ends where that bin begins: the
        post's cell is an obstacle of its own (its echoes), and a pane drawn across it would reach a
        bin past it, into a doorway beside the post. An end bin that holds a pane by the line's own
        echoes alone holds it where they fell, within GLASS_BAND_M of the line (`mirror.echo_extent`).
        """
        g, spec = self.glass, self.spec
        n_bins = line.counts.shape[1]
        if line.state.shape[0] != n_bins:
            line.state = np.zeros(n_bins, np.int8)
        if self._segment_buffer.shape[0] < n_bins:
            self._segment_buffer = np.zeros((n_bins, 2))
        nx, ny = line.normal
        n = mirror.line_segments(
            line.counts, line.state, line.confirmed, nx, ny, line.rho, line.a_min, self._hits,
            g.surface_min_hits, spec.origin_x, spec.origin_y, spec.resolution, spec.width, spec.height,
            g.bin_min_matches, g.support_ratio, g.min_pane_bins, g.confirm_matches, g.weak_ratio,
            g.max_gap_bins, math.ceil(g.frame_reach_m / spec.resolution), self._hit_mask, GLASS_BAND_M,
            self._segment_buffer,
        )  # fmt: skip
        return [(float(a0), float(a1)) for a0, a1 in self._segment_buffer[:n]]

    def _refute_crossed(self, sx: float, sy: float) -> None:
        """The laser itself went through a line: no pane is where it passed."""
        last = self._last_sensor
        self._last_sensor = (sx, sy)
        if last is None:
            return
        for line in self.lines:
            nx, ny = line.normal
            d0 = last[0] * nx + last[1] * ny - line.rho
            d1 = sx * nx + sy * ny - line.rho
            if d0 * d1 >= 0.0:
                continue
            f = d0 / (d0 - d1)
            a = (last[0] + f * (sx - last[0])) * -ny + (last[1] + f * (sy - last[1])) * nx
            b = line.bin_at(a, self.spec.resolution)
            line.been_there(b - 2, b + 2)

    def clear_body(self, x: float, y: float, radius: float) -> None:
        """The robot's body covers the disc of `radius` around (x, y): no pane is there, and the bins
        of every line inside it are open. A pane confirmed across the robot's own cell (a line through
        a corridor, from mirror images of the rooms behind its glass wall) held it where it stood."""
        res = self.spec.resolution
        for line in self.lines:
            nx, ny = line.normal
            d = x * nx + y * ny - line.rho
            if abs(d) >= radius:
                continue
            half = math.sqrt(radius * radius - d * d)
            a = x * -ny + y * nx
            line.been_there(line.bin_at(a - half, res), line.bin_at(a + half, res))

    def _rebuild_panes(self) -> None:
        self._continued = None
        rows: list[list[float]] = []
        for line in self.lines:
            if not line.confirmed:
                continue
            nx, ny = line.normal
            rows.extend([nx, ny, line.rho, a0, a1, line.ident] for a0, a1 in line.segments)
        self._panes = np.array(rows, dtype=np.float64).reshape(-1, 6)
        self._pane_cells[:] = False
        spec = self.spec
        band = np.zeros_like(self._pane_cells)  # the rows beside the panes their own echoes may fill
        for line in self.lines:
            if not line.confirmed:
                continue
            nx, ny = line.normal
            for (x0, y0), (x1, y1) in (line.endpoints(a0, a1) for a0, a1 in line.segments):
                for off, cells_of in ((0.0, self._pane_cells), (-GLASS_BAND_M, band), (GLASS_BAND_M, band)):
                    cells_of[
                        self._cells_along((x0 + off * nx, y0 + off * ny), (x1 + off * nx, y1 + off * ny))
                    ] = True
        self._pane_index = np.flatnonzero(self._pane_cells)
        self._band = np.flatnonzero(band & ~self._pane_cells)
        self._glass = None
        self._behind[:] = False
        if self._panes.shape[0]:
            g = self.glass
            self.stats["cells_cleared"] += mirror.reclassify_cells(
                self._hits, self._ghosts, self._view_x, self._view_y, self._rsum, self._rcount,
                g.rssi, g.rssi_margin_decades * g.rssi_counts_per_decade, self._panes, g.surface_min_hits,
                spec.origin_x, spec.origin_y, spec.resolution, spec.width, spec.height,
                g.min_pane_distance_m, g.end_gap_m, g.match_tolerance_m, self._behind,
                self._pos_x, self._pos_y, self._hit_mask, self._hit_dirs, self._sub_score,
                self._bright_mask,
            )  # fmt: skip

    def _fmt(self, line: PaneLine, seg: tuple[float, float]) -> str:
        (x0, y0), (x1, y1) = line.endpoints(*seg)
        return f"({x0:.2f}, {y0:.2f})-({x1:.2f}, {y1:.2f})"

    # --- classes ------------------------------------------------------------------------------
    def classify(self, out: npt.NDArray[np.int8] | None = None) -> npt.NDArray[np.int8]:
        """CellClass per cell, int8 [row, col]; written into `out` when given."""
        cfg, g = self.config, self.glass
        if out is None:
            out = np.empty(self.spec.shape, dtype=np.int8)
        flat = out.reshape(-1)
        hits, ghosts = self._hits, self._ghosts
        sdc = self.paper._sdc
        # The paper's SDC counts where direct echoes are, and outnumber the ghosts (Algorithm 2 also
        # raises cells a ray merely crossed on its way to reflection noise).
        trusted = (hits >= 1) & (ghosts <= hits)
        # A cell whose echoes the panes mostly explain is a ghost, whatever echoes are left over
        # (a ghost a little outside the match tolerance).
        mostly_direct = hits * g.ghost_share_max >= ghosts
        # Direct hits make an obstacle where the paper's counters agree there is something (SDC > 0):
        # Algorithm 2 lowers the SDC of reflection noise behind the glass it found. Echoes that repeat
        # scan after scan outvote it: a wall seen through glass, which the paper lowers as it lowers
        # noise; the cells of a pane that echoes, lowered by the beams that cross its neighbouring
        # cells. Not where the beams of more scans went through the cell than ended in it and its
        # echoes are as faint as a mirror image's, from afar (`_faint`): reflection noise that won a
        # strongest-echo receiver now and then, and the paper's verdict stands. A wall stops the
        # beams; a pane near normal incidence is passed as often, but its own echo is bright; a dusty
        # pane's faint one is seen from where the robot passes it.
        scans = self._scans
        mirror_faint, suspected = self._faint(g.rssi_margin_decades, g.suspect_rssi_decades)
        noise = (self._passed > scans) & mirror_faint
        outvote = (scans >= g.hits_outvote_sdc) & ~noise
        agreed = (scans >= g.hit_obstacle_min) & ((sdc > 0) | outvote) & mostly_direct
        obstacle = agreed | ((sdc >= cfg.sdc_obstacle_min) & trusted)
        # Cue 3 before any pane is found: echoes far weaker than the map's surfaces at their range are
        # suspected ghosts (R² of clean glass is one to two decades), candidates, not obstacles.
        obstacle &= ~suspected
        obstacle |= self._pane_cells
        candidate = ((hits >= 1) & mostly_direct) | ((sdc >= cfg.sdc_candidate_min) & trusted)
        flat[:] = np.where(self.paper._seen, CellClass.FREE, CellClass.UNKNOWN)
        flat[candidate] = CellClass.CANDIDATE
        flat[obstacle] = CellClass.OBSTACLE
        return out

    def specular(self) -> npt.NDArray[np.bool_]:
        """Cells whose echoes are brighter than any diffuse surface of the map by
        `specular_rssi_decades` (normalised to 1 m): glass near normal incidence, polished metal, a
        surface that goes on unseen beyond where it echoes. Every cell when there is no RSSI to tell
        by (a new array)."""
        g = self.glass
        mean = self._mean_rssi()
        reference = self._reference_rssi(mean)
        if not g.rssi or reference is None:
            return np.ones(self.spec.shape, dtype=np.bool_)
        bright: npt.NDArray[np.bool_] = (self._rcount > 0) & (
            mean > reference + g.specular_rssi_decades * g.rssi_counts_per_decade
        )
        return bright.reshape(self.spec.shape)

    def _mean_rssi(self) -> npt.NDArray[np.float32]:
        """Per cell, the mean RSSI (normalised to 1 m) of its direct echoes; 0 where it has none."""
        measured = self._rcount > 0
        mean: npt.NDArray[np.float32] = np.divide(
            self._rsum, self._rcount, out=np.zeros_like(self._rsum), where=measured
        )
        return mean

    def _reference_rssi(self, mean: npt.NDArray[np.float32]) -> float | None:
        """The map's bright surfaces' RSSI: a high percentile of `mean` over cells with many direct
        echoes, refreshed every REFERENCE_EVERY scans (not classifications: a classify() more, by a
        live view or a map save, must not change the map a replay rebuilds); None until enough cells."""
        if self._reference is None or self._scan_index - self._reference_scan >= REFERENCE_EVERY:
            self._reference_scan = self._scan_index
            solid = self._rcount >= REFERENCE_MIN_ECHOES
            if np.count_nonzero(solid) >= REFERENCE_MIN_CELLS:
                self._reference = float(np.percentile(mean[solid], REFERENCE_PERCENTILE))
        return self._reference

    def _faint_below(self, use_rssi: bool) -> float:
        """The normalised RSSI under which an echo is as faint as a suspected ghost (`_faint`), by the
        latest reference; -inf (none is) without RSSI or a reference yet."""
        return self._under_reference(self.glass.suspect_rssi_decades) if use_rssi else -math.inf

    def _under_reference(self, decades: float) -> float:
        """The normalised RSSI `decades` under the latest reference; -inf (nothing is under it) for
        a figure ≤ 0 or with no reference yet."""
        if self._reference is None or decades <= 0.0:
            return -math.inf
        return self._reference - decades * self.glass.rssi_counts_per_decade

    def echoes_restored(self, bright_saved: bool) -> None:
        """`echo_statistics` were written from a save, which keeps the marks, not their scores: each
        bright sub-square counts as one echo that was not faint, each other marked one as one that was.
        A save made before the bright marks were kept (`bright_saved` false) has none: all its marks
        count as bright, as the mapper that saved it placed them."""
        if not bright_saved:
            self._bright_mask[:] = self._hit_mask
        shifts = np.arange(mirror.SUB * mirror.SUB, dtype=np.uint16)
        bright = (self._bright_mask[:, None] >> shifts) & 1
        marked = (self._hit_mask[:, None] >> shifts) & 1
        self._sub_score[:] = np.where(bright == 1, 1, -marked.astype(np.int16)).reshape(-1)

    def _doubted_sources(self) -> npt.NDArray[np.bool_]:
        """Flat: the cells `_suspected` holds for mirror images, as of the last REFERENCE_EVERY scans
        (a map-wide pass, too dear for every scan; the verdicts change slowly)."""
        if self._doubted is None or self._scan_index - self._doubted_scan >= REFERENCE_EVERY:
            self._doubted_scan = self._scan_index
            self._doubted = self._suspected().reshape(-1)
        return self._doubted

    def continuations(self) -> npt.NDArray[np.bool_]:
        """(H, W): where a found screen may go on unseen past a door in it.

        A glass screen rarely ends at a door: beyond the opening it goes on, and a pane that mirrors
        nothing the robot sees (only a wall along its normal) gives no verdict there. The robot
        heading through the door then knows one jamb, the pane's end, and nothing of the other: it
        kept off the known one and met the unseen one's bare edge (docs/glass.md, the vestibule). So
        at each end of a confirmed pane that echoed (OPENING_ECHO_BINS), a run of OPENING_MIN_M to
        OPENING_MAX_M of open bins (beams went through) followed by bins no beam has judged marks
        those, up to `glass.continuation_m`, or to a bin that is judged or holds direct echoes (a wall
        the screen meets); not when they end on another pane of the line (a door between two found
        panes, judged across only in part: the door itself). Not obstacles: the planner prices them
        (planner/costs.py), so it centres the robot in the door where it can and still drives
        through them when nothing else leads on. The same array until the next round: the caller
        must not write to it."""
        if self._continued is not None and self._continued[0] == self._round:
            return self._continued[1]  # the lines' bins change only in a round (`_manage`)
        res = self.spec.resolution
        out = np.zeros(self.spec.width * self.spec.height, dtype=np.bool_)
        for line in self.lines if self.glass.continuation_m > 0.0 else []:
            if not (line.confirmed and line.judged):
                continue
            for a0, a1 in line.segments:
                first, end = line.bins(a0, a1, res)
                last = end - 1
                if self._echoed_bins(line, first, last) < OPENING_ECHO_BINS:
                    continue
                for start, step in ((last + 1, 1), (first - 1, -1)):
                    bins = self._beyond_opening(line, start, step)
                    if bins is not None:
                        self._mark_bins(line, *bins, out)
        shaped = out.reshape(self.spec.shape)
        shaped.flags.writeable = False
        self._continued = (self._round, shaped)
        return shaped

    def _glass_lines(self) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int8]]:
        """The lines of the confirmed panes, as rows (nx, ny, ρ, line, a_min), and where along each the
        glass wall is, a row of bins each (1: there): from its first found pane to its last. Between
        them a glass wall is one wall, whose bins judged open there are mostly misses of ghosts too
        faint to report (beside the posts of `corridor`'s glass wall), rarely doors. The same arrays
        until the next round."""
        if self._walls is not None and self._walls[0] == self._round:
            return self._walls[1]  # the lines, their places and their bins change only in a round
        lines = [x for x in self.lines if x.confirmed and x.judged]
        rows = [[*line.normal, line.rho, line.ident, line.a_min] for line in lines]
        n_bins = lines[0].state.shape[0] if lines else 0
        walls = np.full((len(lines), n_bins), -1, dtype=np.int8)
        for wall, line in zip(walls, lines, strict=True):
            panes = np.flatnonzero(line.state > 0)
            if panes.size:
                wall[panes[0] : panes[-1] + 1] = 1
        self._walls = (self._round, (np.array(rows, dtype=np.float64).reshape(-1, 5), walls))
        return self._walls[1]

    def _beyond_opening(self, line: PaneLine, b: int, step: int) -> tuple[int, int] | None:
        """From bin `b` on, `step` a bin: the bins (lowest, highest) that no beam judged beyond a run
        of open ones as long as a door; None if there is no such run or nothing unjudged beyond it."""
        res, state = self.spec.resolution, line.state
        lo, hi = math.ceil(OPENING_MIN_M / res - 1e-9), round(OPENING_MAX_M / res)
        reach = round(self.glass.continuation_m / res)
        run = 0
        while 0 <= b < state.shape[0] and state[b] < 0 and run <= hi:
            run, b = run + 1, b + step
        if not lo <= run <= hi:
            return None
        begin, k = b, 0
        while 0 <= b < state.shape[0] and state[b] == 0 and k < reach and not self._bin_echoes(line, b, 0.0):
            k, b = k + 1, b + step
        if k == 0 or self._in_segment(line, b):
            return None  # nothing unjudged, or a door not yet judged across between two found panes
        near, far = sorted((begin, begin + step * (k - 1)))
        return near, far

    def _in_segment(self, line: PaneLine, b: int) -> bool:
        """Whether bin `b`'s middle lies on one of the line's found panes."""
        a = line.bin_middle(b, self.spec.resolution)
        return any(a0 <= a <= a1 for a0, a1 in line.segments)

    def _bin_echoes(self, line: PaneLine, b: int, off: float) -> bool:
        """Whether the cell at bin `b`'s middle, `off` along the line's normal, holds direct echoes."""
        nx, ny = line.normal
        (x, y), _ = line.endpoints(line.bin_middle(b, self.spec.resolution), 0.0)
        spec = self.spec
        c = mirror.cell_at(
            x + off * nx, y + off * ny, spec.origin_x, spec.origin_y, spec.resolution, spec.width, spec.height
        )
        return c >= 0 and self._hits[c] >= self.glass.surface_min_hits

    def _echoed_bins(self, line: PaneLine, first: int, last: int) -> int:
        """How many of the bins first..last hold direct echoes on the line (within GLASS_BAND_M)."""
        return sum(
            any(self._bin_echoes(line, b, off) for off in (0.0, -GLASS_BAND_M, GLASS_BAND_M))
            for b in range(first, last + 1)
        )

    def _mark_bins(self, line: PaneLine, first: int, last: int, out: npt.NDArray[np.bool_]) -> None:
        """Set in `out` (flat) the cells of the line's bins first..last."""
        spec = self.spec
        ends = line.endpoints(line.bin_middle(first, spec.resolution), line.bin_middle(last, spec.resolution))
        out[self._cells_along(*ends)] = True

    def _cells_along(self, p0: tuple[float, float], p1: tuple[float, float]) -> npt.NDArray[np.int64]:
        """The grid cells (flat) the segment p0-p1 passes through (a copy)."""
        spec = self.spec
        r0, c0 = spec.world_to_cell(*p0)
        r1, c1 = spec.world_to_cell(*p1)
        k = supercover(r0, c0, r1, c1, spec.width, spec.height, self._line)
        cells = self._line[:k]
        return cells[cells >= 0]

    def _glass_sources(self) -> npt.NDArray[np.bool_]:
        """Flat: the cells beside the found panes whose direct echoes lie on one (within GLASS_BAND_M,
        and along its extent): its own near-normal echoes, fallen in the row beside its cells. As of
        the last REFERENCE_EVERY scans or the last change of the panes."""
        if self._glass is None or self._scan_index - self._glass_scan >= REFERENCE_EVERY:
            self._glass_scan = self._scan_index
            glass = np.zeros(self._hits.shape[0], dtype=np.bool_)
            cells = self._band[self._hits[self._band] > 0]
            if cells.size:
                n = self._hits[cells]
                px, py = self._pos_x[cells] / n, self._pos_y[cells] / n
                nx, ny, rho, a0, a1 = (self._panes[:, k][:, None] for k in range(5))
                a = px * -ny + py * nx
                on = (np.abs(px * nx + py * ny - rho) <= GLASS_BAND_M) & (a >= a0) & (a <= a1)
                glass[cells[on.any(axis=0)]] = True
            self._glass = glass
        return self._glass

    def _suspected(self) -> npt.NDArray[np.bool_]:
        """Suspected ghosts: `_faint` by `suspect_rssi_decades`."""
        (suspected,) = self._faint(self.glass.suspect_rssi_decades)
        return suspected

    def _faint(self, *decades: float) -> tuple[npt.NDArray[np.bool_], ...]:
        """Flat, one per figure of `decades`: cells whose echoes' RSSI (normalised to 1 m) lies that
        many decades below the map's bright surfaces (a high percentile over cells with many direct
        echoes, refreshed now and then), and that were never seen from nearer than
        `suspect_min_range_m`. None without RSSI (or for a figure ≤ 0). One pass over the map's RSSI."""
        g = self.glass
        none = np.zeros_like(self._pane_cells)
        if not g.rssi:
            return tuple(none for _ in decades)
        mean = self._mean_rssi()
        if self._reference_rssi(mean) is None:
            return tuple(none for _ in decades)
        # A weak echo seen from nearby is a surface: a dusty pane's own faint echo is seen from where
        # the robot passes it, a ghost always from at least the way to the glass and back.
        judged = (self._rcount >= SUSPECT_MIN_ECHOES) & (self._nearest > g.suspect_min_range_m)
        return tuple(judged & (mean < self._under_reference(d)) for d in decades)
