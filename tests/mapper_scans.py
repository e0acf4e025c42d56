"""Hand-built LMS100 scans for the mapper tests and the mapper benchmark.

A scan is 1081 beams from -135° to +135° in 0.25° steps (robot frame), as the driver delivers them.
`cast` is a deliberately small ray caster over segments — a test fixture, not the world simulation:
opaque segments return their range; a glass segment returns itself near normal incidence, and
otherwise either a mirror "phantom" (the reflected ray's opaque hit, seen at the summed distance along
the original beam) or whatever lies behind it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from glassbot.types import LaserScan, Pose2D

BEAMS = 1081
ANGLE_MIN = -math.radians(135.0)
INCREMENT = math.radians(0.25)
ANGLES = ANGLE_MIN + np.arange(BEAMS) * INCREMENT


def beam(angle: float) -> int:
    """The index of the beam nearest to a robot-frame angle."""
    return round((angle - ANGLE_MIN) / INCREMENT)


def scan(ranges: npt.ArrayLike, stamp: float = 0.0) -> LaserScan:
    r = np.asarray(ranges, dtype=np.float32)
    assert r.shape == (BEAMS,)
    return LaserScan(r, ANGLE_MIN, INCREMENT, stamp)


def no_echo() -> npt.NDArray[np.float32]:
    return np.zeros(BEAMS, dtype=np.float32)


def wall_ahead(x: float, first: int, last: int) -> npt.NDArray[np.float32]:
    """Beams first..last (inclusive) hit the plane x = `x` in front of a robot at the origin heading +x."""
    r = no_echo()
    a = ANGLES[first : last + 1]
    r[first : last + 1] = x / np.cos(a)
    return r


@dataclass(frozen=True)
class Segment:
    x0: float
    y0: float
    x1: float
    y1: float
    glass: bool = False


def _hits(
    ox: npt.NDArray[np.float64],
    oy: npt.NDArray[np.float64],
    dx: npt.NDArray[np.float64],
    dy: npt.NDArray[np.float64],
    segs: list[Segment],
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    """Nearest hit distance (inf: none) and segment index per ray."""
    sx0 = np.array([s.x0 for s in segs])
    sy0 = np.array([s.y0 for s in segs])
    ex = np.array([s.x1 - s.x0 for s in segs])
    ey = np.array([s.y1 - s.y0 for s in segs])
    denom = dx[:, None] * ey[None, :] - dy[:, None] * ex[None, :]
    qx = sx0[None, :] - ox[:, None]
    qy = sy0[None, :] - oy[:, None]
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (qx * ey[None, :] - qy * ex[None, :]) / denom
        u = (qx * dy[:, None] - qy * dx[:, None]) / denom
    ok = (np.abs(denom) > 1e-12) & (t > 1e-6) & (u >= 0.0) & (u <= 1.0)
    t = np.where(ok, t, np.inf)
    idx = np.argmin(t, axis=1)
    return t[np.arange(t.shape[0]), idx], idx


def cast(
    pose: Pose2D,
    segments: list[Segment],
    rng: np.random.Generator | None = None,
    noise_m: float = 0.012,
    normal_deg: float = 12.0,
) -> npt.NDArray[np.float32]:
    """The 1081 ranges seen from a sensor at `pose`, with glass phantoms (0 where nothing is hit)."""
    a = pose.theta + ANGLES
    dx, dy = np.cos(a), np.sin(a)
    ox = np.full(BEAMS, pose.x)
    oy = np.full(BEAMS, pose.y)
    t, idx = _hits(ox, oy, dx, dy, segments)
    out = t.copy()
    glass = np.array([segments[i].glass for i in idx]) & np.isfinite(t)
    if glass.any():
        g = np.nonzero(glass)[0]
        ex = np.array([segments[i].x1 - segments[i].x0 for i in idx[g]])
        ey = np.array([segments[i].y1 - segments[i].y0 for i in idx[g]])
        norm = np.hypot(ex, ey)
        nx, ny = -ey / norm, ex / norm
        cos_inc = np.abs(dx[g] * nx + dy[g] * ny)
        hx, hy = pose.x + t[g] * dx[g], pose.y + t[g] * dy[g]
        # Mirror: d' = d - 2 (d·n) n, from the pane, among the opaque segments.
        dot = dx[g] * nx + dy[g] * ny
        rx, ry = dx[g] - 2 * dot * nx, dy[g] - 2 * dot * ny
        opaque = [s for s in segments if not s.glass]
        tr, _ = _hits(hx, hy, rx, ry, opaque)
        # Through the pane: the nearest opaque surface behind it.
        tb, _ = _hits(hx, hy, dx[g], dy[g], opaque)
        near_normal = cos_inc > math.cos(math.radians(normal_deg))
        phantom = ~near_normal & (cos_inc > math.cos(math.radians(60.0))) & np.isfinite(tr)
        out[g] = np.where(near_normal, t[g], np.where(phantom, t[g] + tr, t[g] + tb))
    if rng is not None:
        out = out + rng.normal(0.0, noise_m, BEAMS)
    out = np.where(np.isfinite(out) & (out <= 20.0), out, 0.0)
    return out.astype(np.float32)


def room(width: float = 4.0, height: float = 3.53) -> list[Segment]:
    """The paper's 4 m × 3.53 m room with a line of three panes and posts (like environment 1)."""
    w, h = width, height
    segs = [
        Segment(0, 0, w, 0),
        Segment(w, 0, w, h),
        Segment(w, h, 0, h),
        Segment(0, h, 0, 0),
    ]
    y = 2.0
    for k in range(3):
        x0 = 0.3 + k * 1.15
        segs.append(Segment(x0, y, x0 + 1.1, y, glass=True))
        segs.append(Segment(x0 + 1.1, y - 0.02, x0 + 1.15, y - 0.02))  # a post
    return segs
