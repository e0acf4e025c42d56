"""The simulated world: a 2-D room of line segments, each opaque or glass, with window-frame posts.

A world file is YAML with a ``version`` key. Loading validates it against the structs below, so
every error names the file, the path of the offending key and the reason, the way config errors
do (``env9.yaml: $.segments[2]: glass needs a thickness``). The built-in worlds (the paper's
env1–env3 and a few of our own) live in ``glassbot/sim/worlds/`` and load by name.

Geometry is kept twice: the validated spec (what the file said) and flat numpy arrays of segments
(what the laser kernel and the collision test use). Posts and polygons are solid: a robot inside
one collides even if no edge is near.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Annotated, Any, Literal

import msgspec
import numpy as np
import numpy.typing as npt

from glassbot.config import ConfigError, RobotConfig, explain, non_finite, read_yaml
from glassbot.jit import njit
from glassbot.mapper.grid import GridSpec
from glassbot.sim import drives
from glassbot.sim.drives import DriveSpec, Point, Positive, Trajectory, check_distinct
from glassbot.sim.shapes import edges, polygon_area, self_crossing
from glassbot.types import Pose2D

WORLD_VERSION = 1

Remission = Annotated[float, msgspec.Meta(ge=0, le=1)]
# Window glass: 3–12 mm; anything past 5 cm is a typo (centimetres for metres).
Thickness = Annotated[float, msgspec.Meta(gt=0, le=0.05)]

# Diffuse reflectance at the laser's 905 nm when a file gives none: matt white paint is ~0.8–0.9,
# ordinary painted walls and boards ~0.5–0.8; window frames are often dark anodised metal or wood.
DEFAULT_WALL_REMISSION = 0.7
DEFAULT_POST_REMISSION = 0.4
# The paper's panes: "thick sheets of glass with 0.5 cm thickness" (section 6.1).
DEFAULT_GLASS_THICKNESS = 0.005
# Section 6.1: "an opaque rectangular obstacle (5 cm × 4 cm)" in each gap between panes.
DEFAULT_POST_SIZE: Point = (0.05, 0.04)


class WorldError(ConfigError):
    """A world file that cannot be used; the message names the file, the key path and the reason."""


class _Spec(msgspec.Struct, frozen=True, forbid_unknown_fields=True, kw_only=True):
    pass


class SegmentSpec(_Spec, frozen=True, kw_only=True):
    """One straight piece of wall: opaque, or a glass pane (centre line, with its thickness)."""

    start: Point = msgspec.field(name="from")
    end: Point = msgspec.field(name="to")
    material: Literal["opaque", "glass"] = "opaque"
    thickness: Thickness | None = None  # glass only
    remission: Remission | None = None  # diffuse reflectance at 905 nm (opaque; glass: the laser model's)
    name: str | None = None

    def __post_init__(self) -> None:
        check_distinct(self.start, self.end, "segment")
        if self.material == "glass" and self.thickness is None:
            raise ValueError("glass needs a thickness (metres, e.g. 0.005)")
        if self.material == "opaque" and self.thickness is not None:
            raise ValueError("thickness is for glass only; an opaque segment is its surface")
        if self.material == "glass" and self.remission is not None:
            raise ValueError("a glass pane's returns come from the laser model (Fresnel), not a remission")


class WallSpec(_Spec, frozen=True, kw_only=True):
    """A polyline of opaque wall (closed: the last point joins the first), e.g. a room's outline."""

    points: Annotated[list[Point], msgspec.Meta(min_length=2)]
    closed: bool = False
    remission: Remission | None = None
    name: str | None = None

    def __post_init__(self) -> None:
        for i, (a, b) in enumerate(edges(self.points, self.closed)):
            check_distinct(a, b, f"edge {i}")
        crossing = self_crossing(self.points, self.closed)
        if crossing is not None:
            raise ValueError(f"the wall {crossing}")


class GlassWallSpec(_Spec, frozen=True, kw_only=True):
    """A straight glass wall from `from` to `to`: `panes` equal panes with an opaque post in each gap.

    Posts are `post[0]` along the line (the width of the gap) by `post[1]` across it.
    """

    start: Point = msgspec.field(name="from")
    end: Point = msgspec.field(name="to")
    panes: Annotated[int, msgspec.Meta(ge=1)] = 1
    thickness: Thickness = DEFAULT_GLASS_THICKNESS
    post: tuple[Positive, Positive] = DEFAULT_POST_SIZE
    post_remission: Remission | None = None
    name: str | None = None

    def __post_init__(self) -> None:
        check_distinct(self.start, self.end, "glass wall")
        length = math.hypot(self.end[0] - self.start[0], self.end[1] - self.start[1])
        if (self.panes - 1) * self.post[0] >= length:
            raise ValueError(f"{self.panes - 1} posts of {self.post[0]} m do not fit in {length:.3f} m")


class PostSpec(_Spec, frozen=True, kw_only=True):
    """A solid opaque rectangle: a window frame between panes, a pillar, a table."""

    center: Point
    size: tuple[Positive, Positive] = DEFAULT_POST_SIZE  # along its angle, across it
    angle_deg: float = 0.0
    remission: Remission | None = None
    name: str | None = None


class PolygonSpec(_Spec, frozen=True, kw_only=True):
    """A solid opaque polygon (e.g. the diamond of env3); a robot inside it collides."""

    points: Annotated[list[Point], msgspec.Meta(min_length=3)]
    remission: Remission | None = None
    name: str | None = None

    def __post_init__(self) -> None:
        if abs(polygon_area(self.points)) < 1e-9:
            raise ValueError("polygon has no area")
        crossing = self_crossing(self.points, closed=True)
        if crossing is not None:
            raise ValueError(f"the polygon {crossing}")


class PoseSpec(_Spec, frozen=True, kw_only=True):
    x: float
    y: float
    theta_deg: float = 0.0

    def pose(self) -> Pose2D:
        return Pose2D(self.x, self.y, math.radians(self.theta_deg))


class WorldFile(_Spec, frozen=True, kw_only=True):
    version: Literal[1]
    name: str | None = None
    description: str = ""
    walls: list[WallSpec] = msgspec.field(default_factory=list)
    segments: list[SegmentSpec] = msgspec.field(default_factory=list)
    glass_walls: list[GlassWallSpec] = msgspec.field(default_factory=list)
    posts: list[PostSpec] = msgspec.field(default_factory=list)
    polygons: list[PolygonSpec] = msgspec.field(default_factory=list)
    start: PoseSpec
    goals: dict[str, PoseSpec] = msgspec.field(default_factory=dict)
    drives: dict[str, DriveSpec] = msgspec.field(default_factory=dict)

    def __post_init__(self) -> None:
        if not (self.walls or self.segments or self.glass_walls or self.posts or self.polygons):
            raise ValueError("a world needs some geometry (walls, segments, glass_walls, posts or polygons)")


_NAMED_SECTIONS: tuple[tuple[str, Any], ...] = (("goals", PoseSpec), ("drives", DriveSpec))


@dataclass(frozen=True, slots=True)
class Segments:
    """Flat arrays of every segment, for the kernels. Glass segments are pane centre lines."""

    ax: npt.NDArray[np.float64]
    ay: npt.NDArray[np.float64]
    bx: npt.NDArray[np.float64]
    by: npt.NDArray[np.float64]
    glass: npt.NDArray[np.bool_]
    remission: npt.NDArray[np.float64]  # opaque segments; 0 for glass
    thickness: npt.NDArray[np.float64]  # glass segments; 0 for opaque
    names: tuple[str, ...]

    @property
    def half_thickness(self) -> npt.NDArray[np.float64]:
        return self.thickness / 2.0

    def __len__(self) -> int:
        return len(self.ax)


@dataclass(frozen=True, slots=True)
class Raster:
    """Ground truth on a grid, `[row, col]`: every obstacle (glass included), and glass alone."""

    occupied: npt.NDArray[np.bool_]
    glass: npt.NDArray[np.bool_]
    # Pane cells alone: glass that no opaque surface (post, frame, wall) shares its cell with.
    panes: npt.NDArray[np.bool_]


class World:
    """A validated world: its geometry as arrays, the robot's start, named goals and drives."""

    def __init__(self, spec: WorldFile, source: str = "<world>") -> None:
        self.spec = spec
        self.source = source
        self.name = spec.name or Path(source).stem
        self.start = spec.start.pose()
        self.goals = {name: g.pose() for name, g in spec.goals.items()}
        self.drives: dict[str, DriveSpec] = dict(spec.drives)
        self.segments, self.solids, self.solid_names = _build_geometry(spec)

    # -- loading ----------------------------------------------------------------------------------

    @classmethod
    def from_mapping(cls, data: Any, source: str = "<world>") -> World:
        if not isinstance(data, dict):
            got = "an empty file" if data is None else type(data).__name__
            raise WorldError(f"{source}: $: expected a mapping with a version key, got {got}")
        bad = non_finite(data)
        if bad is not None:
            raise WorldError(f"{source}: {bad}")
        # msgspec does not name mapping keys in its paths ("$.drives[...]"); checking the entries
        # of the named sections one by one first lets the error say "$.drives.method2".
        for section, entry_type in _NAMED_SECTIONS:
            entries = data.get(section)
            if not isinstance(entries, dict):
                continue
            for key, value in entries.items():
                try:
                    msgspec.convert(value, entry_type, strict=True)
                except msgspec.ValidationError as err:
                    raise WorldError(f"{source}: {explain(err, f'$.{section}.{key}')}") from None
        try:
            spec = msgspec.convert(data, WorldFile, strict=True)
        except msgspec.ValidationError as err:
            raise WorldError(f"{source}: {explain(err)}") from None
        world = cls(spec, source)
        clash = world.start_clash(RobotConfig())  # the default robot, the P3-DX
        if clash is not None:
            raise WorldError(f"{source}: $.start: {clash}")
        return world

    @classmethod
    def load(cls, path_or_name: str | os.PathLike[str]) -> World:
        """A world file, or a built-in world by name (``World.load("env1")``)."""
        p = Path(path_or_name)
        if not p.exists() and isinstance(path_or_name, str) and path_or_name in builtin_names():
            return cls.builtin(path_or_name)
        return cls.from_mapping(read_yaml(p, WorldError), str(p))

    @classmethod
    def builtin(cls, name: str) -> World:
        names = builtin_names()
        if name not in names:
            raise WorldError(f"no built-in world {name!r}; there are: {', '.join(names)}")
        res = resources.files("glassbot.sim").joinpath("worlds", f"{name}.yaml")
        with resources.as_file(res) as path:
            return cls.from_mapping(read_yaml(path, WorldError), f"{name}.yaml")

    def trajectory(self, drive: str, rate_hz: float = drives.SCAN_RATE_HZ) -> Trajectory:
        """The named drive's true poses, sampled at `rate_hz` (the scan rate)."""
        if drive not in self.drives:
            have = ", ".join(self.drives) or "none"
            raise WorldError(f"{self.source}: no drive {drive!r} (the world has: {have})")
        return drives.trajectory(self.drives[drive], rate_hz)

    # -- derived worlds ---------------------------------------------------------------------------

    def with_glass_opaque(self) -> World:
        """The same room with every pane made opaque: the paper's baseline (section 6.2.2, Figure 13a)."""
        segs = [
            msgspec.structs.replace(s, material="opaque", thickness=None) if s.material == "glass" else s
            for s in self.spec.segments
        ]
        segs += [
            msgspec.structs.replace(s, material="opaque", thickness=None) for s in _expand_glass(self.spec)
        ]
        spec = msgspec.structs.replace(
            self.spec,
            name=f"{self.name}-opaque",
            segments=segs,
            glass_walls=[],
            posts=list(self.spec.posts) + _glass_wall_posts(self.spec),
        )
        return World(spec, self.source)

    # -- queries ----------------------------------------------------------------------------------

    def bounds(self) -> tuple[float, float, float, float]:
        """(x_min, y_min, x_max, y_max) of all geometry."""
        s = self.segments
        xs = np.concatenate([s.ax, s.bx])
        ys = np.concatenate([s.ay, s.by])
        return float(xs.min()), float(ys.min()), float(xs.max()), float(ys.max())

    def surface_distances(self, xs: npt.ArrayLike, ys: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Distance from each point (rows) to each segment's surface (columns), negative inside a pane."""
        px = np.atleast_1d(np.asarray(xs, dtype=np.float64))[:, None]
        py = np.atleast_1d(np.asarray(ys, dtype=np.float64))[:, None]
        s = self.segments
        dx, dy = s.bx - s.ax, s.by - s.ay
        t = np.clip(((px - s.ax) * dx + (py - s.ay) * dy) / (dx * dx + dy * dy), 0.0, 1.0)
        d: npt.NDArray[np.float64] = np.hypot(px - (s.ax + t * dx), py - (s.ay + t * dy)) - s.thickness / 2.0
        return d

    def distance_to_surface(self, xs: npt.ArrayLike, ys: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Distance from each point to the nearest surface (a pane's centre line counts)."""
        out: npt.NDArray[np.float64] = np.maximum(self.surface_distances(xs, ys).min(axis=1), 0.0)
        return out

    def collides(self, pose: Pose2D, radius: float) -> bool:
        """Whether a round robot of `radius` at `pose` touches anything; glass counts."""
        if float(self.distance_to_surface(pose.x, pose.y)[0]) < radius:
            return True
        return any(_inside_polygon(pose.x, pose.y, poly) for poly in self.solids)

    def footprint_collides(self, pose: Pose2D, robot: RobotConfig) -> bool:
        """Whether the robot's rectangular footprint (`robot:`, around its centre of rotation) at
        `pose` touches anything; glass counts (its half thickness around the centre line)."""
        if self._footprint_segment(pose, robot) >= 0:
            return True
        return any(_inside_polygon(pose.x, pose.y, poly) for poly in self.solids)

    def _footprint_segment(self, pose: Pose2D, robot: RobotConfig) -> int:
        """The index of the first segment the footprint at `pose` touches, -1 for none."""
        s = self.segments
        half = robot.width_m / 2.0
        box = (-robot.rear_m, robot.front_m, -half, half)  # robot frame: x forward, y left
        where = (pose.x, pose.y, pose.theta)
        return int(_footprint_hits(s.ax, s.ay, s.bx, s.by, s.half_thickness, where, box))

    def start_clash(self, robot: RobotConfig) -> str | None:
        """Why the robot (its footprint, `robot:`) cannot stand at the start, or None.

        Its footprint must not overlap a segment (a pane's thickness counts) or stand on a post or
        polygon, and it must stand inside the room: the closed wall of the largest area, if any.
        """
        x, y = self.start.x, self.start.y
        where = (
            f"the robot ({robot.length_m:g} x {robot.width_m:g} m, heading "
            f"{math.degrees(self.start.theta):g}°) at ({x:g}, {y:g})"
        )
        i = self._footprint_segment(self.start, robot)
        if i >= 0:
            gap = max(0.0, float(self.surface_distances(x, y)[0, i]))
            return f"{where} overlaps {self.segments.names[i]}, {gap:.3f} m from its centre"
        for name, solid in zip(self.solid_names, self.solids, strict=True):
            if _inside_polygon(x, y, solid):
                return f"{where} is inside {name}"
        rooms = [w for w in self.spec.walls if w.closed]
        if rooms:
            room = max(rooms, key=lambda w: abs(polygon_area(w.points)))
            if not _inside_polygon(x, y, np.array(room.points, dtype=np.float64)):
                return f"{where} is outside the room ({room.name or 'its largest closed wall'})"
        return None

    def rasterize(self, grid: GridSpec) -> Raster:
        """Cells any surface passes through or a solid covers; `glass` holds the panes' cells."""
        occupied = np.zeros(grid.shape, dtype=np.bool_)
        glass = np.zeros(grid.shape, dtype=np.bool_)
        opaque = np.zeros(grid.shape, dtype=np.bool_)
        s = self.segments
        for i in range(len(s)):
            rows, cols = _segment_cells(grid, s.ax[i], s.ay[i], s.bx[i], s.by[i])
            occupied[rows, cols] = True
            (glass if s.glass[i] else opaque)[rows, cols] = True
        if self.solids:
            gx, gy = grid.cell_centres(*np.indices(grid.shape))
            for poly in self.solids:
                inside = _inside_polygon_many(gx, gy, poly)
                occupied |= inside
                opaque |= inside
        return Raster(occupied, glass, glass & ~opaque)


def builtin_names() -> list[str]:
    folder = resources.files("glassbot.sim").joinpath("worlds")
    return sorted(p.name.removesuffix(".yaml") for p in folder.iterdir() if p.name.endswith(".yaml"))


# -- geometry helpers -----------------------------------------------------------------------------


def _rectangle(center: Point, size: tuple[float, float], angle_deg: float) -> list[Point]:
    c, s = math.cos(math.radians(angle_deg)), math.sin(math.radians(angle_deg))
    hx, hy = size[0] / 2.0, size[1] / 2.0
    corners = [(-hx, -hy), (hx, -hy), (hx, hy), (-hx, hy)]
    return [(center[0] + c * u - s * v, center[1] + s * u + c * v) for u, v in corners]


def _glass_wall_layout(g: GlassWallSpec) -> tuple[list[tuple[Point, Point]], list[Point]]:
    """The panes (start, end) and the post centres of a glass wall."""
    (x0, y0), (x1, y1) = g.start, g.end
    length = math.hypot(x1 - x0, y1 - y0)
    ux, uy = (x1 - x0) / length, (y1 - y0) / length
    gap = g.post[0]
    pane = (length - (g.panes - 1) * gap) / g.panes
    panes: list[tuple[Point, Point]] = []
    posts: list[Point] = []
    for k in range(g.panes):
        s0 = k * (pane + gap)
        panes.append(((x0 + ux * s0, y0 + uy * s0), (x0 + ux * (s0 + pane), y0 + uy * (s0 + pane))))
        if k < g.panes - 1:
            sc = s0 + pane + gap / 2.0
            posts.append((x0 + ux * sc, y0 + uy * sc))
    return panes, posts


def _expand_glass(spec: WorldFile) -> list[SegmentSpec]:
    out: list[SegmentSpec] = []
    for gi, g in enumerate(spec.glass_walls):
        base = g.name or f"glass_wall{gi}"
        panes, _ = _glass_wall_layout(g)
        for k, (a, b) in enumerate(panes):
            out.append(
                SegmentSpec(start=a, end=b, material="glass", thickness=g.thickness, name=f"{base}.{k + 1}")
            )
    return out


def _glass_wall_posts(spec: WorldFile) -> list[PostSpec]:
    out: list[PostSpec] = []
    for gi, g in enumerate(spec.glass_walls):
        base = g.name or f"glass_wall{gi}"
        _, centres = _glass_wall_layout(g)
        angle = math.degrees(math.atan2(g.end[1] - g.start[1], g.end[0] - g.start[0]))
        for k, c in enumerate(centres):
            out.append(
                PostSpec(
                    center=c,
                    size=g.post,
                    angle_deg=angle,
                    remission=g.post_remission,
                    name=f"{base}.post{k + 1}",
                )
            )
    return out


def _build_geometry(spec: WorldFile) -> tuple[Segments, list[npt.NDArray[np.float64]], list[str]]:
    rows: list[tuple[float, float, float, float, bool, float, float, str]] = []
    solids: list[npt.NDArray[np.float64]] = []
    solid_names: list[str] = []

    def add_polygon(points: list[Point], remission: float, name: str) -> None:
        for i, (a, b) in enumerate(edges(points, closed=True)):
            rows.append((a[0], a[1], b[0], b[1], False, remission, 0.0, f"{name}[{i}]"))
        solids.append(np.array(points, dtype=np.float64))
        solid_names.append(name)

    for wi, w in enumerate(spec.walls):
        rem = w.remission if w.remission is not None else DEFAULT_WALL_REMISSION
        for i, (a, b) in enumerate(edges(w.points, w.closed)):
            rows.append((a[0], a[1], b[0], b[1], False, rem, 0.0, f"{w.name or f'wall{wi}'}[{i}]"))
    for si, s in enumerate(spec.segments + _expand_glass(spec)):
        glass = s.material == "glass"
        rem = 0.0 if glass else (s.remission if s.remission is not None else DEFAULT_WALL_REMISSION)
        thick = s.thickness if s.thickness is not None else 0.0
        rows.append((*s.start, *s.end, glass, rem, thick, s.name or f"segment{si}"))
    for pi, p in enumerate(list(spec.posts) + _glass_wall_posts(spec)):
        rem = p.remission if p.remission is not None else DEFAULT_POST_REMISSION
        add_polygon(_rectangle(p.center, p.size, p.angle_deg), rem, p.name or f"post{pi}")
    for qi, q in enumerate(spec.polygons):
        rem = q.remission if q.remission is not None else DEFAULT_WALL_REMISSION
        add_polygon(list(q.points), rem, q.name or f"polygon{qi}")

    cols = list(zip(*rows, strict=True))
    segments = Segments(
        ax=np.array(cols[0], dtype=np.float64),
        ay=np.array(cols[1], dtype=np.float64),
        bx=np.array(cols[2], dtype=np.float64),
        by=np.array(cols[3], dtype=np.float64),
        glass=np.array(cols[4], dtype=np.bool_),
        remission=np.array(cols[5], dtype=np.float64),
        thickness=np.array(cols[6], dtype=np.float64),
        names=tuple(str(n) for n in cols[7]),
    )
    return segments, solids, solid_names


@njit
def _point_box(  # noqa: PLR0917 (a numba helper)
    px: float, py: float, x0: float, x1: float, y0: float, y1: float
) -> float:
    return math.hypot(max(x0 - px, px - x1, 0.0), max(y0 - py, py - y1, 0.0))


@njit
def _point_segment(  # noqa: PLR0917 (a numba helper)
    px: float, py: float, ax: float, ay: float, dx: float, dy: float
) -> float:
    t = min(1.0, max(0.0, ((px - ax) * dx + (py - ay) * dy) / max(dx * dx + dy * dy, 1e-18)))
    return math.hypot(ax + t * dx - px, ay + t * dy - py)


@njit
def _footprint_hits(  # noqa: PLR0917 (a numba kernel: positional arrays)
    s_ax: npt.NDArray[np.float64],
    s_ay: npt.NDArray[np.float64],
    s_bx: npt.NDArray[np.float64],
    s_by: npt.NDArray[np.float64],
    half_thickness: npt.NDArray[np.float64],
    pose: tuple[float, float, float],
    box: tuple[float, float, float, float],
) -> int:
    """The first segment that comes nearer than its half thickness to the box [x0, x1] x [y0, y1] of
    the robot frame at `pose`, or meets it; -1 for none.

    Apart, the nearest points of a segment and a convex box include an end of the segment or a corner
    of the box; whether they meet is a Liang-Barsky clip of the segment to the box.
    """
    px, py, theta = pose
    x0, x1, y0, y1 = box
    c, s = math.cos(theta), math.sin(theta)
    for i in range(s_ax.shape[0]):
        # The segment's ends in the robot frame.
        ux, uy = s_ax[i] - px, s_ay[i] - py
        ax, ay = c * ux + s * uy, -s * ux + c * uy
        ux, uy = s_bx[i] - px, s_by[i] - py
        bx, by = c * ux + s * uy, -s * ux + c * uy
        dx, dy = bx - ax, by - ay
        t0, t1 = 0.0, 1.0
        meets = True
        for p, q in ((-dx, ax - x0), (dx, x1 - ax), (-dy, ay - y0), (dy, y1 - ay)):
            if p == 0.0:
                if q < 0.0:
                    meets = False
            elif p < 0.0:
                t0 = max(t0, q / p)
            else:
                t1 = min(t1, q / p)
        if meets and t0 <= t1:
            return i
        gap = min(_point_box(ax, ay, x0, x1, y0, y1), _point_box(bx, by, x0, x1, y0, y1))
        for cx, cy in ((x0, y0), (x0, y1), (x1, y0), (x1, y1)):
            gap = min(gap, _point_segment(cx, cy, ax, ay, dx, dy))
        if gap < half_thickness[i]:
            return i
    return -1


def _inside_polygon_many(
    x: npt.NDArray[np.float64], y: npt.NDArray[np.float64], poly: npt.NDArray[np.float64]
) -> npt.NDArray[np.bool_]:
    """Even-odd rule, vectorised over the points."""
    inside = np.zeros(np.shape(x), dtype=np.bool_)
    n = len(poly)
    for i in range(n):
        (x1, y1), (x2, y2) = poly[i], poly[(i + 1) % n]
        if y1 == y2:
            continue
        crosses = (y1 > y) != (y2 > y)
        x_at = x1 + (y - y1) * (x2 - x1) / (y2 - y1)
        inside ^= crosses & (x < x_at)
    return inside


def _inside_polygon(x: float, y: float, poly: npt.NDArray[np.float64]) -> bool:
    return bool(_inside_polygon_many(np.array([x]), np.array([y]), poly)[0])


def _segment_cells(
    grid: GridSpec, ax: float, ay: float, bx: float, by: float
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """The grid cells a segment passes through (sampled finely enough to miss none but grazed corners)."""
    length = math.hypot(bx - ax, by - ay)
    n = max(2, math.ceil(length / (grid.resolution / 16.0)) + 1)
    t = np.linspace(0.0, 1.0, n)
    rows, cols = grid.world_to_cells(ax + t * (bx - ax), ay + t * (by - ay))
    keep = (rows >= 0) & (rows < grid.height) & (cols >= 0) & (cols < grid.width)
    return rows[keep], cols[keep]
