"""The configuration: YAML → frozen, validated structs, one section per part.

Defaults are the paper's Table 1 and the hardware's factory settings. Every error names the file and
the path of the offending key, e.g. ``glassbot.yaml: $.lidar.port: expected int, got str``.
Look-up order: ``--config PATH``, then ``$GLASSBOT_CONFIG``, then ``/etc/glassbot/glassbot.yaml``,
then the built-in defaults.
"""

from __future__ import annotations

import math
import os
import re
from pathlib import Path
from typing import Annotated, Any, Literal

import msgspec
import yaml

from glassbot.drivers import arcos
from glassbot.drivers.base_url import parse_url
from glassbot.errors import GlassbotError
from glassbot.fileio import atomic_write_text

CONFIG_VERSION = 1
SYSTEM_CONFIG = Path("/etc/glassbot/glassbot.yaml")
ENV_VAR = "GLASSBOT_CONFIG"

Port = Annotated[int, msgspec.Meta(ge=1, le=65535)]
Positive = Annotated[float, msgspec.Meta(gt=0)]
NonNegative = Annotated[float, msgspec.Meta(ge=0)]
Count = Annotated[int, msgspec.Meta(ge=0)]


# What the daemon holds per grid cell at its peak, in bytes: the paper mapper's layers (WDC int32, SDC
# and CELL_0 epoch int64, seen), the close-range layer (hits int32, sub-squares uint16, directions
# uint64) and the classes (36); the glass-aware mapper's own (direct and ghost echoes, scans,
# viewpoint, echo position, RSSI, nearest range, sub-squares with their scores and bright marks,
# directions, flags: about 95) and its snapshot, which a save keeps whole; the matcher's echo
# statistics, coarse field and targets (27) and their copy in a save (22); a replan's padded copies,
# costs and queue; and the snapshot a map save copies and compresses. Measured with tracemalloc by
# tests/test_config.py (320; 266 before the sub-squares' scores, 177 before the echoes' directions
# and statistics were saved), which fails when the daemon outgrows it.
GRID_BYTES_PER_CELL = 328
MIB = 1024 * 1024


class ConfigError(GlassbotError):
    """A config file that cannot be used; the message says where and what to fix."""


def non_finite(data: Any, path: str = "$") -> str | None:
    """ "$.lidar.mount.x: expected a finite number, got nan" for the first NaN or infinity in a parsed
    document (YAML's .nan and .inf), else None.

    Checked on the document before it is validated, for every file glassbot reads (config, world
    files): no setting or coordinate is meaningful as NaN or infinity (an infinite cell size or speed
    crashes or hangs the daemon), and a walk covers every field, present and future, at once.
    """
    if isinstance(data, float) and not math.isfinite(data):
        return f"{path}: expected a finite number, got {data}"
    items: Any = ()
    if isinstance(data, dict):
        items = ((f"{path}.{key}", value) for key, value in data.items())
    elif isinstance(data, list | tuple):
        items = ((f"{path}[{i}]", value) for i, value in enumerate(data))
    for where, value in items:
        found = non_finite(value, where)
        if found is not None:
            return found
    return None


def format_bytes(n: float) -> str:
    """1.62 TiB, 13.4 GiB, 812 MiB: the size a grid needs, as a person reads it."""
    if not math.isfinite(n):
        return "more than any memory"
    for unit in ("B", "KiB", "MiB", "GiB", "TiB", "PiB"):
        if n < 1024 or unit == "PiB":
            return f"{n:.3g} {unit}"
        n /= 1024
    raise AssertionError("unreachable")


class _Section(msgspec.Struct, frozen=True, forbid_unknown_fields=True, kw_only=True):
    pass


class Mount(_Section, frozen=True):
    """Where the laser sits on the robot (robot frame: x forward, y left)."""

    x: float = 0.021  # ARIA p3dx-sh LaserX, 21 mm ahead of the centre of rotation; measure yours
    y: float = 0.0
    theta: float = 0.0


class LidarConfig(_Section, frozen=True):
    host: str = "192.168.0.1"
    port: Port = 2111
    scan_frequency_hz: Literal[25, 50] = 25
    angular_resolution_deg: float = 0.25  # 0.25 or 0.5
    rssi: bool = True
    # SOPAS access level 3 = "authorized client"; F4724744 is SICK's documented hash of "client".
    access_level: Literal[2, 3, 4] = 3
    password_hash: str = "F4724744"
    connect_timeout_s: Positive = 5.0
    request_timeout_s: Positive = 5.0
    # A unit that was just powered takes up to ~30 s before it measures.
    ready_timeout_s: Positive = 40.0
    mount: Mount = msgspec.field(default_factory=Mount)

    def __post_init__(self) -> None:
        if self.angular_resolution_deg not in (0.25, 0.5):
            raise ValueError(f"angular_resolution_deg must be 0.25 or 0.5, got {self.angular_resolution_deg}")


class BaseConfig(_Section, frozen=True):
    port: str = "/dev/ttyUSB0"  # a serial device, or tcp://host:8101 for a simulator
    baud: Annotated[int, msgspec.Meta(gt=0)] = 9600
    # Switch to a faster rate after connecting when the CONFIGpac allows it (0 = stay).
    host_baud: Count = 0
    subclass: Literal["p3dx", "p3dx-sh"] = "p3dx-sh"
    max_v_m_s: Positive = 0.5
    max_omega_rad_s: Positive = 1.0
    # Without a new set_velocity() for this long the driver commands zero itself.
    command_timeout_s: Positive = 0.5
    connect_timeout_s: Positive = 5.0
    # SIPs that stop for 5 cycles stop the robot, but the session (and its odometry) is kept this
    # long for them to come back; past the robot's own 2 s watchdog, so that what it rolled until
    # then is counted. Then the daemon reconnects, and the new session's odometry starts from zero.
    sip_lost_timeout_s: Positive = 5.0

    def __post_init__(self) -> None:
        # What the driver would refuse at every reconnect: a config error, not a crash of the daemon.
        parse_url(self.port)
        if self.host_baud and self.host_baud not in arcos.BAUD_TO_CODE:
            raise ValueError(
                f"host_baud must be 0 or one of {sorted(arcos.BAUD_TO_CODE)}, got {self.host_baud}"
            )


class GlassConfig(_Section, frozen=True):
    """The glass-aware mapper's cues beyond the paper (glassbot/mapper/glass_aware.py, docs/glass.md)."""

    # Cue 1: panes found from the mirror images of surfaces the robot also sees directly.
    mirror: bool = True
    # Cue 3: a ghost is its source's power times R² over a longer path. The LMS1xx reports RSSI on a
    # logarithmic scale; counts per decade of power (the emulator's; measure a real unit's: RSSI
    # against range on one wall falls by 2 × this per decade of range).
    rssi: bool = True
    rssi_counts_per_decade: Positive = 50.0
    # An echo counts as a possible ghost of a surface only this far below that surface's RSSI
    # (normalised to 1 m). A clean pane's R² is 1-2.5 decades below 1 up to 70° incidence.
    rssi_margin_decades: NonNegative = 0.7
    # Before any pane explains them, cells whose echoes are this much weaker than the map's bright
    # surfaces (normalised to 1 m) are candidates, not obstacles: ghosts of clean glass near normal
    # incidence are two decades down, a dark wall (remission 0.1) seen at 70° about 1.3. 0: off.
    suspect_rssi_decades: NonNegative = 1.8
    # ... unless they were seen from closer than this.
    suspect_min_range_m: NonNegative = 1.5
    # Cells whose echoes are this much brighter than the map's bright surfaces (normalised to 1 m) are
    # specular: a pane near normal incidence (two decades above a white wall), or polished metal. Such
    # a surface goes on unseen beyond where it echoes, so the planner keeps the whole cell, not only
    # where the echoes fell (planner.surfaces).
    specular_rssi_decades: NonNegative = 0.5
    # The Hough table: orientations over 180°; votes every few moving scans, from every n-th beam.
    orientations: Annotated[int, msgspec.Meta(ge=4, le=360)] = 60
    vote_every_scans: Annotated[int, msgspec.Meta(ge=1)] = 2
    vote_stride: Annotated[int, msgspec.Meta(ge=1)] = 3
    # A peak with this many votes becomes a line under test; at most this many lines at once.
    min_votes: Positive = 100.0
    max_lines: Annotated[int, msgspec.Meta(ge=1, le=64)] = 10
    proposals_per_round: Annotated[int, msgspec.Meta(ge=1)] = 1
    # Rounds (of vote_every_scans moving scans) a line may stay under test without confirming.
    candidate_rounds: Annotated[int, msgspec.Meta(ge=1)] = 40
    # Lines closer than this are one line.
    same_line_deg: Positive = 6.0
    same_line_m: Positive = 0.3
    # Verification: a bin of the line (one cell) holds a pane where predicted ghosts appeared this
    # many times and support_ratio times more often than beams passed beyond them; a pane needs
    # confirm_matches in all. Gaps of max_gap_bins without evidence against are bridged.
    bin_min_matches: Positive = 6.0
    support_ratio: Positive = 0.5
    # The verdicts fade by this factor every round, so a bin is judged on what recent beams saw.
    evidence_decay: Annotated[float, msgspec.Meta(gt=0, le=1)] = 0.98
    confirm_matches: Positive = 60.0
    # A stretch becomes a pane only when its matches outnumber this many times its "ghosts" as strong
    # as their sources (within rssi_margin_decades), and stays one down to half of it. Under full
    # speckle (exponential fading) a clean pane whose R² is a decade down, as at 78° (the steepest
    # incidence verified), gives 6 matches to a strong one; a real wall that mirrors another in a
    # symmetric room (a corner's bisector) gives about 2, unless seen far more grazing than its
    # "source".
    weak_ratio: Positive = 4.0
    max_gap_bins: Annotated[int, msgspec.Meta(ge=0)] = 2
    # A pane spans at least this many supporting bins (cells): 0.6 m at 15 cm.
    min_pane_bins: Annotated[int, msgspec.Meta(ge=1)] = 4
    # A predicted ghost within this of the echo's range is a match (cells, noise, bias).
    match_tolerance_m: Positive = 0.15
    # Panes nearer the laser than this, or ghosts nearer their pane, are not considered.
    min_pane_distance_m: Positive = 0.2
    end_gap_m: Positive = 0.3
    # How far a beam that returned nothing would have shown a ghost (its source within this path).
    no_echo_reach_m: Positive = 8.0
    # A pane's end is carried to an opaque post or frame on its line within this distance.
    frame_reach_m: NonNegative = 0.3
    # Direct echoes that make a cell a surface (for mirrors); scans with a direct echo in a cell that
    # make it an obstacle (with SDC > 0, or with hits_outvote_sdc such scans whatever the paper's
    # counters say, but where more scans' beams went through the cell than ended in it and its
    # echoes are as faint as mirror images', from afar: GlassAwareMapper.classify).
    surface_min_hits: Annotated[int, msgspec.Meta(ge=1)] = 2
    hit_obstacle_min: Annotated[int, msgspec.Meta(ge=1)] = 2
    hits_outvote_sdc: Annotated[int, msgspec.Meta(ge=1)] = 6
    # A cell with more than this many ghost echoes per direct one is a ghost.
    ghost_share_max: Positive = 3.0
    # A pane is confirmed only when laser positions this far apart supported it (parallax).
    min_baseline_m: NonNegative = 0.5
    # A glass screen goes on past a door in it: beyond an opening of 0.3-2 m that beams crossed at the
    # end of a pane that echoed, this much of its line that no beam has judged is where the screen
    # may go on unseen. The planner keeps off it by a cost, never forbids it (planner/costs.py). 0: off.
    continuation_m: NonNegative = 2.0


class MapperConfig(_Section, frozen=True):
    """Table 1 of the paper, and the grid."""

    # "glass_aware": the paper's WDC/SDC plus mirror geometry and RSSI (glassbot/mapper/glass_aware.py);
    # "paper": Algorithms 1-2 alone (glassbot/mapper/transparent.py), the eval's `algorithm`.
    kind: Literal["glass_aware", "paper"] = "glass_aware"
    glass: GlassConfig = msgspec.field(default_factory=GlassConfig)
    resolution_m: Positive = 0.15
    width_m: Positive = 50.0
    height_m: Positive = 50.0
    d_min_m: NonNegative = 0.5
    d_max_m: Positive = 20.0
    th_non_glass: Annotated[int, msgspec.Meta(ge=1)] = 5
    th_glass: Annotated[int, msgspec.Meta(ge=1)] = 1
    th_glass_surface: Annotated[int, msgspec.Meta(ge=1)] = 3
    neighbor_r: Count = 1
    # g(x) = x ** g_exponent, "a function emphasizing the extent of increase" (Table 1: g(x) = x).
    g_exponent: Annotated[int, msgspec.Meta(ge=1, le=3)] = 1
    # The most memory the grid may take (GRID_BYTES_PER_CELL per cell): a typo in the size or the
    # resolution must be refused here, not found when the daemon is killed for its memory.
    max_grid_mib: Annotated[int, msgspec.Meta(ge=1)] = 1024

    # Readings of the pseudo-code where the paper is ambiguous: docs/algorithm.md, "Readings", gives
    # the reason for each default. The defaults are the readings we hold most faithful.
    # Alg. 1 line 24 `WDCMap(cell_n) <- 0`: "run" = at every run boundary, a new run starts counting
    # at 0 (inside the moved branch instead is the same map: WDC is read only in moved scans);
    # "scan" = WDC is a per-scan local map, cleared once before each scan, and line 24 is not used.
    wdc_reset: Literal["run", "scan"] = "run"
    # CELL_0: kept for the whole mapping run (condition 3: "detected regularly"), or only one scan.
    cell0_persistent: bool = True
    # CELL_neighbor(cell_{n-1}(t-1)): "beams" = the cells of beams n-1-r .. n-1+r of the previous
    # scan (Table 1); "cells" = cells within r (Chebyshev) of that scan's cell_{n-1}.
    neighbor_mode: Literal["beams", "cells"] = "beams"
    # Alg. 2 line 17 searches cell_L1 in L[..NUM_CELLS-1]: the end cell itself is not a candidate.
    search_includes_end: bool = False
    # Alg. 2 stops after the first cell_L1 with SDC > 0 (INIT_CELL has then run to the end of L);
    # False = every cell_L1 with SDC > 0 along the line is reinforced in turn.
    alg2_first_only: bool = True
    # Alg. 2 lines 10/12, garbled `->`/`=`: "subtract" (the text says "decreased") or "assign".
    alg2_behind_op: Literal["subtract", "assign"] = "subtract"
    # SDC is a count of detections: never below zero.
    sdc_clamp_zero: bool = True
    # The run that ends with the last beam of a scan is closed as if one more beam had no echo.
    flush_last_run: bool = True
    # Alg. 1 line 8 `P_R(t-1) != P_R(t)`: whether a turn on the spot counts as moving. P_R is the
    # position (x, y) (Table 1), so by default it does not: a fast turn smears every timing error
    # between scan and odometry across the map (docs/algorithm.md, reading 11). Read by MotionGate.
    moved_counts_rotation: bool = False
    # Figure 9's rasterisation: "supercover" (every cell the segment crosses, 4-connected) or
    # "bresenham" (8-connected; a ray can slip diagonally between two cells of a glass surface).
    raster: Literal["supercover", "bresenham"] = "supercover"
    # classify(): SDC >= sdc_obstacle_min is OBSTACLE, SDC >= sdc_candidate_min is CANDIDATE. The
    # paper gives no numbers: one unit of evidence makes a candidate; as much as one opaque run of
    # TH_non-glass beams adds (g(5) = 5) makes an obstacle.
    sdc_candidate_min: Annotated[int, msgspec.Meta(ge=1)] = 1
    sdc_obstacle_min: Annotated[int, msgspec.Meta(ge=1)] = 5
    # RawMapper ("using only data from LRF"): a cell with at least this many echoes is an obstacle.
    raw_min_hits: Annotated[int, msgspec.Meta(ge=1)] = 1

    def __post_init__(self) -> None:
        if self.th_glass >= self.th_non_glass:
            raise ValueError("th_glass must be below th_non_glass (Table 1: TH_glass < TH_non-glass)")
        if self.d_min_m >= self.d_max_m:
            raise ValueError("d_min_m must be below d_max_m")
        if self.sdc_candidate_min > self.sdc_obstacle_min:
            raise ValueError("sdc_candidate_min must not exceed sdc_obstacle_min")
        cols, rows = self.grid_shape()
        need = cols * rows * GRID_BYTES_PER_CELL
        if need > self.max_grid_mib * MIB:
            raise ValueError(
                f"a grid of {self.width_m:g} x {self.height_m:g} m in {self.resolution_m:g} m cells "
                f"({cols:.6g} x {rows:.6g} cells) needs {format_bytes(need)}, over max_grid_mib "
                f"({self.max_grid_mib} MiB): use larger cells or a smaller grid, or raise max_grid_mib"
            )

    def grid_shape(self) -> tuple[float, float]:
        """(columns, rows) of the grid (GridSpec.around's rounding); inf when it cannot be counted."""

        def cells(length: float) -> float:
            n = length / self.resolution_m
            return float(max(1, math.ceil(n))) if math.isfinite(n) else math.inf

        return cells(self.width_m), cells(self.height_m)


class RobotConfig(_Section, frozen=True):
    """The robot's footprint, a rectangle in the robot frame around its centre of rotation (the point
    the planner plans for and odometry reports). Defaults: the Pioneer P3-DX's body, 455 mm long and
    381 mm wide (datasheet), the axle 210 mm behind the front (ARIA RobotLengthFront). ARIA's own
    p3dx-sh.p gives a larger outline (RobotWidth 425, RobotLength 511, rear 301 mm, with wheels and
    bumpers): measure yours. Read by the planner, the safety box and the simulator (docs/planner.md)."""

    length_m: Positive = 0.455
    width_m: Positive = 0.381
    front_m: Positive = 0.210  # centre of rotation to the front; the rear is length_m - front_m

    def __post_init__(self) -> None:
        if self.front_m >= self.length_m:
            raise ValueError("front_m must be below length_m (the rest is behind the axle)")

    @property
    def rear_m(self) -> float:
        """Centre of rotation to the back of the robot."""
        return self.length_m - self.front_m

    @property
    def inscribed_radius_m(self) -> float:
        """The largest circle around the centre of rotation inside the footprint (half the width)."""
        return min(self.width_m / 2.0, self.front_m, self.rear_m)

    @property
    def circumscribed_radius_m(self) -> float:
        """The smallest circle around the centre of rotation holding the footprint: what a turn on
        the spot sweeps."""
        return math.hypot(max(self.front_m, self.rear_m), self.width_m / 2.0)


class PlannerConfig(_Section, frozen=True):
    # "cost": least-cost path over Nav2-style inflation costs around the robot's real footprint
    # (doors down to ~0.6 m); "paper": Algorithm 3's wavefront over obstacles grown by the robot's
    # circumscribed radius + margin_m, as the paper plans (docs/planner.md).
    mode: Literal["cost", "paper"] = "cost"
    # Clearance beyond the circumscribed radius: the paper mode inflates by both (the margin covers the
    # half-cell diagonal, 0.106 m at 15 cm cells, as inflation is measured between cell centres, and a
    # little tracking error); the cost mode puts a centred waypoint where the path comes nearer.
    margin_m: NonNegative = 0.12
    # Cost mode: a cell is lethal when an obstacle may lie within the inscribed radius of its centre
    # (its distance to a blocked cell's centre, less half a cell diagonal, is at most the inscribed
    # radius) plus this; more than ~0.003 m closes a 0.80 m door at some offsets on 15 cm cells.
    lethal_margin_m: NonNegative = 0.0
    # Cost mode: outside the lethal region the cost decays as 252 exp(-k (d - r_inscribed)) with k this
    # factor (1/m) and d the nearest an obstacle may be, and is 0 beyond inflation_radius_m (Nav2's
    # inflation layer, whose defaults these are).
    cost_scaling_factor: Positive = 10.0
    inflation_radius_m: Positive = 0.55
    # Candidates are SDC 1-4: a phantom or a stray echo seen a few times. Glass the robot drives past
    # climbs into the hundreds within seconds (see docs/planner.md), so only OBSTACLE blocks by default;
    # a blocking candidate near a goal made the env1 demo fail with goal_blocked.
    candidates_blocked: bool = False
    unknown_free: bool = True
    # A start inside the inflation (robot against a wall) is led out to the nearest free cell no
    # farther than this; beyond it the start counts as boxed in (docs/planner.md).
    start_escape_m: NonNegative = 0.5
    # A mission waiting for a goal it cannot plan to yet (fresh obstacles, a pane inferred from mirror
    # images) drives meanwhile to the reachable point nearest the goal, when that is at least this
    # much nearer than where the robot stands: new views there are what may withdraw the obstacle.
    # 0 would chase every cell; a large value turns the approach off (the robot waits where it is).
    approach_gain_m: NonNegative = 0.5
    # Cost mode: measure from where in its cell each obstacle lies (a wall's echoes, a pane's segment:
    # glassbot/planner/surfaces.py), not from its square, so that a door at an angle to the grid passes
    # as one square to it does; each such obstacle widened by surface_margin_m (the pose's and the
    # tracking's errors). The safety box reads the same. Off: every obstacle fills its square.
    surfaces: bool = True
    surface_margin_m: NonNegative = 0.035
    # A cell seen under D_min keeps its square (a pane's echo there has no RSSI to tell it by), unless
    # its echoes came from directions wider than this: a diffuse surface such as a door's jamb, seen
    # from wherever the robot passed it; a clean pane echoes only within its lobe, some 25° wide
    # (glassbot/mapper/directions.py). Then it keeps the sub-squares of its echoes, as a far cell does.
    diffuse_arc_deg: Annotated[float, msgspec.Meta(gt=0, le=180)] = 40.0


class FollowerConfig(_Section, frozen=True):
    max_v_m_s: Positive = 0.3
    max_omega_rad_s: Positive = 0.8
    accel_m_s2: Positive = 0.3
    alpha_rad_s2: Positive = 1.5
    rotate_in_place_rad: Positive = 0.6
    waypoint_tolerance_m: Positive = 0.15
    goal_tolerance_m: Positive = 0.15
    slow_radius_m: Positive = 0.5


class SafetyConfig(_Section, frozen=True):
    stopping_distance_m: Positive = 0.35
    stale_scan_periods: Positive = 3.0
    stale_odometry_cycles: Positive = 3.0
    reconnect_initial_s: Positive = 0.5
    reconnect_max_s: Positive = 10.0
    # A mission fails when a device stays unreachable this long (the robot is held still meanwhile).
    device_lost_timeout_s: Positive = 10.0
    # Echoes under mapper.d_min_m (which the paper's mapper drops) or inside the stopping distance that
    # make a cell an obstacle for the planner: a pane is seen best where it is nearest
    # (glassbot/mapper/near.py). 0 turns it off.
    near_range_hits: Annotated[int, msgspec.Meta(ge=0)] = 3


class LocalizationConfig(_Section, frozen=True):
    """Scan-to-map matching (glassbot/localization/): the daemon's pose is odometry corrected by it."""

    enabled: bool = True
    # Tracking: each scan, a correlative search this far around the odometry prior (± x and y, ± heading),
    # then the refinement. One odometry cycle drifts millimetres; the window covers a slipping wheel.
    search_m: Positive = 0.15
    search_deg: Positive = 4.0
    # After a reconnect of the base or the laser the robot may have moved unseen (a P3-DX rolls on its
    # last setpoint until its 2 s watchdog stops it, ~0.7 m at 0.3 m/s): a wider search.
    relocalize_m: Positive = 1.0
    relocalize_deg: Positive = 30.0
    # Scans the wide search is tried on before the daemon falls back on chained odometry.
    relocalize_scans: Annotated[int, msgspec.Meta(ge=1)] = 25
    # The refinement's likelihood field: a Gaussian of this σ (in cells) around each obstacle cell's
    # mean echo position. 0.7 cells keeps a wall's field smooth along the wall (the cells' means are a
    # cell apart): a corridor's length is then told from its width by a factor of 20.
    sigma_cells: Annotated[float, msgspec.Meta(ge=0.3, le=1.5)] = 0.7
    # ... then, once a cell's echoes show a wall's direction, σ across it (noise and a little pose
    # jitter): a wall no longer pulls the points of its neighbour at a corner toward itself.
    sigma_across_cells: Annotated[float, msgspec.Meta(ge=0.1, le=1.5)] = 0.3
    # Every n-th beam takes part (the refinement); the coarse search takes every 2n-th.
    beam_stride: Annotated[int, msgspec.Meta(ge=1, le=16)] = 2
    # A beam is matched only where its end lies this near an obstacle after the coarse search.
    gate_m: Positive = 0.3
    # A match is applied when it explains this share of the scan's echoes, from this many beams, on
    # a map with this many obstacle cells; the correction moves at most this much per scan.
    min_score: Annotated[float, msgspec.Meta(ge=0, le=1)] = 0.35
    min_beams: Annotated[int, msgspec.Meta(ge=1)] = 60
    min_map_cells: Annotated[int, msgspec.Meta(ge=1)] = 30
    max_jump_m: Positive = 0.2
    max_jump_deg: Positive = 5.0
    # ... and no more than odometry can have erred since the last applied match: this much (the
    # matcher's own scatter: a standing robot's encoders do not drift), plus `jump_per_m` of the way
    # driven (m per m, and rad per m for the heading) and `jump_per_rad` of the turn (rad per rad:
    # a turn's scans also lag or lead odometry by milliseconds, a degree in a fast turn).
    jump_base_m: Positive = 0.03
    jump_base_deg: Positive = 2.0
    jump_per_m: NonNegative = 0.1
    jump_per_rad: NonNegative = 0.5
    # Matches beyond that which agree with each other (within the base) for this long mean the robot
    # was moved unseen (pushed, a wheel slipping): a wide search, as after an outage.
    disagree_s: Positive = 1.0
    # A direction whose information is under this share of the best one's is degenerate (a corridor's
    # length): the correction leaves the pose there to odometry.
    degenerate_ratio: Annotated[float, msgspec.Meta(gt=0, lt=1)] = 0.05


class Goal(_Section, frozen=True):
    """A pose in the map frame (a named goal, the initial pose)."""

    x: float
    y: float
    theta_deg: float = 0.0


class DaemonConfig(_Section, frozen=True):
    # None: $RUNTIME_DIRECTORY/control.sock, else /run/glassbot/control.sock.
    socket_path: str | None = None
    # None: $STATE_DIRECTORY, else /var/lib/glassbot. The map is saved here.
    state_dir: str | None = None
    mission_timeout_s: Positive = 600.0
    motion_threshold_m: NonNegative = 0.01
    motion_threshold_rad: NonNegative = 0.01
    # A plan that fails in a way the map may undo (start or goal in fresh obstacles, no way through
    # now) holds the robot and is retried as the map changes; the mission fails after this long.
    plan_retry_s: NonNegative = 15.0
    # Obstacle cells blocked this long are established: a new mission's goal in them (or in their
    # lethal band) is refused rather than waited for (glassbot/replanning.py).
    established_obstacle_s: NonNegative = 1.0
    # The control socket (glassbot/control.py): at this many connections a new one closes the one
    # idle longest (so `glassbot stop` always gets in); kept below LimitNOFILE minus a reserve.
    control_max_connections: Annotated[int, msgspec.Meta(ge=1)] = 64
    # A connection that sends no request for this long is closed (subscribers, e.g. `goto --wait`, are not).
    control_idle_timeout_s: Positive = 30.0
    # A subscriber that leaves this many bytes of events unread (about a minute of status) is dropped.
    control_send_buffer_bytes: Annotated[int, msgspec.Meta(ge=4096)] = 256 * 1024
    # A saved map to start from (`glassbot map save PATH`: PATH, PATH.yaml or PATH.npz); None: a new map
    # whose frame is the odometry frame at the first connection.
    map: str | None = None
    # The robot's pose in that map at start; None: the pose saved with the map, else a global search.
    initial_pose: Goal | None = None
    # Named goals for `glassbot goto --goal NAME`: a YAML file `{name: {x, y, theta_deg}}` (map frame).
    goals_file: str | None = None


class SimConfig(_Section, frozen=True):
    world: str = "env1"
    seed: int = 0
    rate: Positive = 1.0
    lidar_port: Annotated[int, msgspec.Meta(ge=0, le=65535)] = 2111
    base_port: Annotated[int, msgspec.Meta(ge=0, le=65535)] = 8101


class FoxgloveConfig(_Section, frozen=True):
    """The live view: a Foxglove WebSocket server inside the daemon."""

    enabled: bool = False
    # Localhost only by default: a remote operator comes through an SSH tunnel (docs/operations.md).
    host: str = "127.0.0.1"
    port: Annotated[int, msgspec.Meta(ge=0, le=65535)] = 8765  # 0: any free port (it is logged)


class RecordConfig(_Section, frozen=True):
    """MCAP recordings of the live channels and of the raw device bytes (`glassbot replay` reads them)."""

    # A directory (a new timestamped file per start) or a file ending in .mcap; None: no recording.
    path: str | None = None
    # A file that reaches this size is closed and the next one opened.
    max_file_mb: Positive = 512.0
    # Written data is at most this old when the daemon is killed (a chunk is closed and flushed).
    flush_interval_s: Positive = 1.0


class VizConfig(_Section, frozen=True):
    foxglove: FoxgloveConfig = msgspec.field(default_factory=FoxgloveConfig)
    record: RecordConfig = msgspec.field(default_factory=RecordConfig)
    # /map, /glass, /path go out this often (a map is large).
    map_period_s: Positive = 1.0
    # /scan at most this often (0: every scan). A viewer needs no 25 Hz, and each LaserScan costs the
    # loop ~0.3 ms while a viewer listens; a recording keeps every scan's bytes on /raw/lidar anyway.
    scan_period_s: NonNegative = 0.1


class Config(_Section, frozen=True):
    version: Literal[1] = 1
    lidar: LidarConfig = msgspec.field(default_factory=LidarConfig)
    base: BaseConfig = msgspec.field(default_factory=BaseConfig)
    mapper: MapperConfig = msgspec.field(default_factory=MapperConfig)
    robot: RobotConfig = msgspec.field(default_factory=RobotConfig)
    planner: PlannerConfig = msgspec.field(default_factory=PlannerConfig)
    follower: FollowerConfig = msgspec.field(default_factory=FollowerConfig)
    safety: SafetyConfig = msgspec.field(default_factory=SafetyConfig)
    localization: LocalizationConfig = msgspec.field(default_factory=LocalizationConfig)
    daemon: DaemonConfig = msgspec.field(default_factory=DaemonConfig)
    sim: SimConfig = msgspec.field(default_factory=SimConfig)
    viz: VizConfig = msgspec.field(default_factory=VizConfig)


_MSGSPEC_ERROR = re.compile(r"^(?P<what>.*?)(?: - at `(?P<path>[^`]*)`)?$", re.DOTALL)


def explain(err: msgspec.ValidationError, root: str = "$") -> str:
    """msgspec's "Expected `int`, got `str` - at `$.lidar.port`" as "$.lidar.port: expected int, got str".

    Shared by every YAML file glassbot validates (config, world files), so their errors read alike.
    `root` stands for `$` when the value validated sits deeper in a document (e.g. `$.drives.method1`).
    """
    m = _MSGSPEC_ERROR.match(str(err))
    assert m is not None  # the pattern matches any string
    what = m["what"].replace("`", "")
    what = what[:1].lower() + what[1:]
    path = (m["path"] or "$").replace("$", root, 1)
    return f"{path}: {what}"


def read_yaml(path: str | os.PathLike[str], error: type[Exception] = ConfigError) -> Any:
    """The parsed document of a YAML file; `error` (naming the file) when it cannot be read or parsed."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise error(f"{p}: no such file") from None
    except (OSError, UnicodeDecodeError) as err:
        raise error(f"{p}: cannot read: {err}") from None
    try:
        return yaml.safe_load(text)
    except yaml.YAMLError as err:
        mark = getattr(err, "problem_mark", None)
        where = f" (line {mark.line + 1}, column {mark.column + 1})" if mark is not None else ""
        problem = getattr(err, "problem", None) or str(err)
        raise error(f"{p}: not valid YAML{where}: {problem}") from None


def from_mapping(data: Any, source: str = "<config>") -> Config:
    """Validate a parsed document (None = empty file = all defaults)."""
    if data is None:
        data = {}
    if not isinstance(data, dict):
        raise ConfigError(f"{source}: $: expected a mapping of sections, got {type(data).__name__}")
    bad = non_finite(data)
    if bad is not None:
        raise ConfigError(f"{source}: {bad}")
    try:
        return msgspec.convert(data, Config, strict=True)
    except msgspec.ValidationError as err:
        raise ConfigError(f"{source}: {explain(err)}") from None


def load(path: str | os.PathLike[str]) -> Config:
    return from_mapping(read_yaml(path), str(Path(path)))


def resolve_path(explicit: str | os.PathLike[str] | None = None) -> Path | None:
    """Which file to load: --config, then $GLASSBOT_CONFIG, then /etc/glassbot/glassbot.yaml, else None."""
    if explicit is not None:
        return Path(explicit)
    env = os.environ.get(ENV_VAR)
    if env:
        return Path(env)
    if SYSTEM_CONFIG.exists():
        return SYSTEM_CONFIG
    return None


def load_effective(explicit: str | os.PathLike[str] | None = None) -> tuple[Config, Path | None]:
    """The config in force and the file it came from (None: built-in defaults)."""
    path = resolve_path(explicit)
    if path is None:
        return Config(), None
    return load(path), path


def to_yaml(config: Config) -> str:
    return yaml.safe_dump(msgspec.to_builtins(config), sort_keys=False)


def save(config: Config, path: str | os.PathLike[str]) -> None:
    atomic_write_text(Path(path), to_yaml(config))
