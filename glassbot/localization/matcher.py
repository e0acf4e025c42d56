"""Scan-to-map matching: a correlative search, then a refinement on a smooth likelihood field.

1. **Correlative search** (Olson, "Real-Time Correlative Scan Matching", ICRA 2009; Cartographer's
   real-time matcher): every pose of a grid over x, y and θ around the prior is scored by the mean of
   the coarse field (`field.MatchMap.coarse`) under the scan's end points. The scan is rotated once per
   heading; x and y move in whole cells, so a pose costs one table lookup per beam. The heading step
   moves the farthest end point by about one cell. A small cost on the distance from the prior (as
   Cartographer weighs it) picks the prior among equal scores: in a corridor the score is flat along
   it, and the search must not wander there.
2. **Beam selection.** Only beams whose end falls near a target cell (a direct, confirmed obstacle)
   are matched; a beam that ends in a pane cell or in a cell holding more ghosts than direct echoes,
   or that crosses a known pane on its way, is dropped: mirror images would pull the match.
3. **Refinement** (as Hector SLAM's Gauss-Newton, Kohlbrecher et al. 2011): the scan's pose is moved
   to maximise Σ M(end point) on the likelihood field M = 1 − exp(−S), where S sums a Gaussian around
   the mean echo position of each target cell. Hector interpolates its occupancy grid bilinearly,
   which puts a wall at a cell centre; at the 15 cm cells of the paper's map that is up to 7.5 cm off,
   so the field here is evaluated exactly at each point from the cells' echo statistics, with its
   analytic gradient and curvature. Two stages: round Gaussians (σ `sigma_cells`, 0.7 of a cell:
   smooth along a wall, a wide basin), then Gaussians shaped to the wall a cell's echoes line up on
   (σ `sigma_across_cells` across it), so that at a corner one wall does not pull the other's points.
   Each step is a Gauss-Newton step whose matrix is the field's information at each end point (the
   positive part of −∇²M) carried to (x, y, θ), halved when the score would drop.
4. **Confidence.** That matrix is the information the scan holds about the pose. A translation with
   too little of it (the length of a featureless corridor), or a heading (a round room), is
   *degenerate*: the match reports it, and `Match.constrained` leaves the pose there as the prior had
   it instead of a wrong fix. The score is the share of the scan's echoes the field explains.

Kernels take flat arrays (``row * width + col``), as the mapper's do.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from glassbot.config import LocalizationConfig
from glassbot.jit import njit
from glassbot.localization.field import CXX, CXY, CYY, MX, MY, MatchMap
from glassbot.types import LaserScan, Pose2D, wrap_angle

F32 = npt.NDArray[np.float32]
F64 = npt.NDArray[np.float64]
I64 = npt.NDArray[np.int64]
BoolArray = npt.NDArray[np.bool_]

# Radians become metres at this lever arm in the information matrix (θ·L): a 1° error at 1 m is 1.7 cm.
LEVER_M = 1.0
# The correlative search's heading step, bounds (radians).
MIN_ANGLE_STEP = math.radians(0.25)
MAX_ANGLE_STEP = math.radians(1.0)
REFINE_ITERATIONS = 12
# A cell's echoes tell a wall's direction once there are this many, and line up on one when the
# covariance's small eigenvalue is under this share of the large one.
MIN_SHAPE_ECHOES = 4
ELONGATED = 0.25


# ---- kernels ------------------------------------------------------------------------------------


@njit
def scan_points(  # noqa: PLR0917 (a numba kernel)
    ranges: F32, angle_min: float, angle_increment: float, d_min: float, d_max: float, stride: int,
    px: F64, py: F64,
) -> int:  # fmt: skip
    """End points of every `stride`-th beam in [d_min, d_max], in the sensor frame; returns how many."""
    n = 0
    for i in range(0, ranges.shape[0], stride):
        d = ranges[i]
        if d >= d_min and d <= d_max:
            a = angle_min + i * angle_increment
            px[n] = d * math.cos(a)
            py[n] = d * math.sin(a)
            n += 1
    return n


@njit
def correlative(  # noqa: PLR0917 (a numba kernel)
    px: F64, py: F64, n: int, x0: float, y0: float, th0: float, half_cells: int, half_angles: int,
    angle_step: float, field: F32, origin_x: float, origin_y: float, resolution: float, width: int,
    height: int, w_trans: float, w_rot: float, rows: I64, cols: I64,
) -> tuple[float, float, float, float]:  # fmt: skip
    """The best pose of the window (x, y, θ, score): score = mean field under the end points, weighed
    by exp(−w_trans·|Δxy|² − w_rot·Δθ²) from the prior (x0, y0, th0)."""
    best_x = x0
    best_y = y0
    best_th = th0
    best = -1.0
    if n == 0:
        return best_x, best_y, best_th, 0.0
    for k in range(-half_angles, half_angles + 1):
        th = th0 + k * angle_step
        c = math.cos(th)
        s = math.sin(th)
        for i in range(n):
            wx = x0 + c * px[i] - s * py[i]
            wy = y0 + s * px[i] + c * py[i]
            cols[i] = math.floor((wx - origin_x) / resolution)
            rows[i] = math.floor((wy - origin_y) / resolution)
        rot_cost = w_rot * (k * angle_step) ** 2
        for di in range(-half_cells, half_cells + 1):
            for dj in range(-half_cells, half_cells + 1):
                total = 0.0
                for i in range(n):
                    r = rows[i] + di
                    cc = cols[i] + dj
                    if r >= 0 and r < height and cc >= 0 and cc < width:
                        total += field[r * width + cc]
                d2 = (di * di + dj * dj) * resolution * resolution
                score = total / n * math.exp(-w_trans * d2 - rot_cost)
                if score > best:
                    best = score
                    best_x = x0 + dj * resolution
                    best_y = y0 + di * resolution
                    best_th = th
    return best_x, best_y, best_th, best


@njit
def score_poses(  # noqa: PLR0917 (a numba kernel)
    px: F64, py: F64, n: int, xs: F64, ys: F64, ths: F64, field: F32, origin_x: float, origin_y: float,
    resolution: float, width: int, height: int, out: F64,
) -> None:  # fmt: skip
    """out[p, k] = mean field under the end points from (xs[p], ys[p], ths[k]) (the global search)."""
    for k in range(ths.shape[0]):
        c = math.cos(ths[k])
        s = math.sin(ths[k])
        for p in range(xs.shape[0]):
            total = 0.0
            for i in range(n):
                col = math.floor((xs[p] + c * px[i] - s * py[i] - origin_x) / resolution)
                row = math.floor((ys[p] + s * px[i] + c * py[i] - origin_y) / resolution)
                if row >= 0 and row < height and col >= 0 and col < width:
                    total += field[row * width + col]
            out[p, k] = total / max(n, 1)


@njit
def _crosses(x0: float, y0: float, x1: float, y1: float, panes: F64, margin: float) -> bool:  # noqa: PLR0917 (a numba kernel)
    """Whether the segment (x0, y0)-(x1, y1) crosses a pane (rows x0, y0, x1, y1) before its last
    `margin` metres (an echo of the pane itself ends on it, and its cell is dropped anyway)."""
    dx = x1 - x0
    dy = y1 - y0
    length = math.sqrt(dx * dx + dy * dy)
    if length <= margin:
        return False
    t_max = 1.0 - margin / length
    for k in range(panes.shape[0]):
        ax = panes[k, 0]
        ay = panes[k, 1]
        ex = panes[k, 2] - ax
        ey = panes[k, 3] - ay
        den = dx * ey - dy * ex
        if abs(den) < 1e-12:
            continue
        qx = ax - x0
        qy = ay - y0
        t = (qx * ey - qy * ex) / den
        u = (qx * dy - qy * dx) / den
        if t > 0.0 and t < t_max and u >= 0.0 and u <= 1.0:
            return True
    return False


@njit
def select_beams(  # noqa: PLR0917 (a numba kernel)
    px: F64, py: F64, n: int, x: float, y: float, th: float, coarse: F32, gate: bool,
    panes_mask: BoolArray, ghosts: npt.NDArray[np.int32], hits: npt.NDArray[np.int32], pane_segments: F64,
    origin_x: float, origin_y: float, resolution: float, width: int, height: int, qx: F64, qy: F64,
) -> int:  # fmt: skip
    """The beams to match, from the pose (x, y, θ): their ends not in a pane or ghost-dominated cell,
    their paths through no known pane, and with `gate` their ends near a target (coarse field > 0).
    Writes them to (qx, qy); returns how many."""
    glass = panes_mask.shape[0] > 0
    c = math.cos(th)
    s = math.sin(th)
    m = 0
    for i in range(n):
        wx = x + c * px[i] - s * py[i]
        wy = y + s * px[i] + c * py[i]
        col = math.floor((wx - origin_x) / resolution)
        row = math.floor((wy - origin_y) / resolution)
        inside = row >= 0 and row < height and col >= 0 and col < width
        if not inside:
            if gate:
                continue
        else:
            k = row * width + col
            if gate and coarse[k] <= 0.0:
                continue
            if glass and (panes_mask[k] or ghosts[k] > hits[k]):
                continue
        if pane_segments.shape[0] > 0 and _crosses(x, y, wx, wy, pane_segments, resolution):
            continue
        qx[m] = px[i]
        qy[m] = py[i]
        m += 1
    return m


@njit
def cell_precision(  # noqa: PLR0917 (a numba kernel)
    k: int, echo: F32, count: npt.NDArray[np.uint16], inv_a2: float, inv_c2: float, shaped: bool
) -> tuple[float, float, float]:
    """The inverse covariance (pxx, pxy, pyy) of target cell k's Gaussian: isotropic σ_a unshaped (or
    with too few echoes to tell a shape); shaped, σ_a along a wall the cell's echoes line up on and σ_c
    across it, or σ_c both ways for a compact blob (a post, a corner)."""
    if not shaped or count[k] < MIN_SHAPE_ECHOES:
        return inv_a2, 0.0, inv_a2
    l1, l2, vx, vy = _principal(echo[k, CXX], echo[k, CXY], echo[k, CYY])
    if l1 <= 0.0 or l2 > ELONGATED * l1:
        return inv_c2, 0.0, inv_c2
    vx2 = vx * vx
    vxy = vx * vy
    vy2 = vy * vy
    return vx2 * inv_a2 + vy2 * inv_c2, vxy * (inv_a2 - inv_c2), vy2 * inv_a2 + vx2 * inv_c2


@njit
def field_at(  # noqa: PLR0917 (a numba kernel)
    wx: float, wy: float, target: BoolArray, echo: F32, count: npt.NDArray[np.uint16], origin_x: float,
    origin_y: float, resolution: float, width: int, height: int, inv_a2: float, inv_c2: float,
    radius: int, shaped: bool,
) -> tuple[float, float, float, float, float, float]:  # fmt: skip
    """S = Σ exp(−½ dᵀ P d) over the target cells near w (d = w − the cell's mean echo position, P its
    `cell_precision`), with its gradient (gx, gy) and Hessian (hxx, hxy, hyy)."""
    col = math.floor((wx - origin_x) / resolution)
    row = math.floor((wy - origin_y) / resolution)
    s_ = 0.0
    gx = 0.0
    gy = 0.0
    hxx = 0.0
    hxy = 0.0
    hyy = 0.0
    for r in range(row - radius, row + radius + 1):
        if r < 0 or r >= height:
            continue
        for c in range(col - radius, col + radius + 1):
            if c < 0 or c >= width:
                continue
            k = r * width + c
            if not target[k]:
                continue
            dx = wx - echo[k, MX]
            dy = wy - echo[k, MY]
            pxx, pxy, pyy = cell_precision(k, echo, count, inv_a2, inv_c2, shaped)
            ux = pxx * dx + pxy * dy  # P d
            uy = pxy * dx + pyy * dy
            q = dx * ux + dy * uy
            if q > 9.0:  # beyond 3σ (e^-4.5: 1 %)
                continue
            g = math.exp(-0.5 * q)
            s_ += g
            gx -= g * ux
            gy -= g * uy
            hxx += g * (ux * ux - pxx)
            hxy += g * (ux * uy - pxy)
            hyy += g * (uy * uy - pyy)
    return s_, gx, gy, hxx, hxy, hyy


@njit
def explained(  # noqa: PLR0917 (a numba kernel)
    px: F64, py: F64, n: int, x: float, y: float, th: float, target: BoolArray, echo: F32,
    count: npt.NDArray[np.uint16], origin_x: float, origin_y: float, resolution: float, width: int,
    height: int, inv_a2: float, inv_c2: float, radius: int, shaped: bool, level: float,
) -> int:  # fmt: skip
    """How many end points from (x, y, θ) have M ≥ `level`."""
    c = math.cos(th)
    s = math.sin(th)
    k = 0
    for i in range(n):
        s_, _, _, _, _, _ = field_at(
            x + c * px[i] - s * py[i], y + s * px[i] + c * py[i], target, echo, count, origin_x,
            origin_y, resolution, width, height, inv_a2, inv_c2, radius, shaped,
        )  # fmt: skip
        if 1.0 - math.exp(-s_) >= level:
            k += 1
    return k


@njit
def _principal(a: float, b: float, d: float) -> tuple[float, float, float, float]:
    """The eigenvalues l1 ≥ l2 of the symmetric [[a, b], [b, d]] and the unit eigenvector of l1."""
    m = 0.5 * (a + d)
    r = math.sqrt(0.25 * (a - d) * (a - d) + b * b)
    l1 = m + r
    if abs(b) > 1e-12 * (abs(a) + abs(d) + 1e-300):
        vx = l1 - d
        vy = b
    elif a >= d:
        vx, vy = 1.0, 0.0
    else:
        vx, vy = 0.0, 1.0
    nrm = math.sqrt(vx * vx + vy * vy)
    return l1, m - r, vx / nrm, vy / nrm


@njit
def _psd(a: float, b: float, d: float) -> tuple[float, float, float]:
    """The positive part of the symmetric matrix [[a, b], [b, d]] (negative eigenvalues set to 0)."""
    l1, l2, vx, vy = _principal(a, b, d)
    if l2 >= 0.0:
        return a, b, d
    if l1 <= 0.0:
        return 0.0, 0.0, 0.0
    return l1 * vx * vx, l1 * vx * vy, l1 * vy * vy


@njit
def evaluate(  # noqa: PLR0917 (a numba kernel)
    qx: F64, qy: F64, m: int, x: float, y: float, th: float, target: BoolArray, echo: F32,
    count: npt.NDArray[np.uint16], origin_x: float, origin_y: float, resolution: float, width: int,
    height: int, inv_a2: float, inv_c2: float, radius: int, shaped: bool, grad: F64, info: F64,
) -> float:  # fmt: skip
    """Σ M over the end points from (x, y, θ), its gradient and information matrix in (x, y, θ)."""
    c = math.cos(th)
    s = math.sin(th)
    total = 0.0
    grad[:] = 0.0
    info[:, :] = 0.0
    for i in range(m):
        px = qx[i]
        py = qy[i]
        wx = x + c * px - s * py
        wy = y + s * px + c * py
        s_, gx, gy, hxx, hxy, hyy = field_at(
            wx, wy, target, echo, count, origin_x, origin_y, resolution, width, height, inv_a2, inv_c2,
            radius, shaped,
        )  # fmt: skip
        if s_ <= 0.0:
            continue
        e = math.exp(-s_)
        total += 1.0 - e
        mx = e * gx  # ∇M = e^−S ∇S
        my = e * gy
        # −∇²M = e^−S (∇S ∇S^T − ∇²S): its positive part is what the point tells about the pose.
        a, b, d = _psd(e * (gx * gx - hxx), e * (gx * gy - hxy), e * (gy * gy - hyy))
        jx = -s * px - c * py  # ∂w/∂θ
        jy = c * px - s * py
        grad[0] += mx
        grad[1] += my
        grad[2] += mx * jx + my * jy
        info[0, 0] += a
        info[0, 1] += b
        info[1, 1] += d
        info[0, 2] += a * jx + b * jy
        info[1, 2] += b * jx + d * jy
        info[2, 2] += a * jx * jx + 2.0 * b * jx * jy + d * jy * jy
    info[1, 0] = info[0, 1]
    info[2, 0] = info[0, 2]
    info[2, 1] = info[1, 2]
    return total


@njit
def _solve3(a: F64, b: F64, out: F64) -> bool:
    """out = a⁻¹ b for a symmetric positive-definite 3 × 3 `a` (Cholesky); False if it is not."""
    l00 = a[0, 0]
    if l00 <= 0.0:
        return False
    l00 = math.sqrt(l00)
    l10 = a[1, 0] / l00
    l20 = a[2, 0] / l00
    t = a[1, 1] - l10 * l10
    if t <= 0.0:
        return False
    l11 = math.sqrt(t)
    l21 = (a[2, 1] - l20 * l10) / l11
    t = a[2, 2] - l20 * l20 - l21 * l21
    if t <= 0.0:
        return False
    l22 = math.sqrt(t)
    z0 = b[0] / l00
    z1 = (b[1] - l10 * z0) / l11
    z2 = (b[2] - l20 * z0 - l21 * z1) / l22
    out[2] = z2 / l22
    out[1] = (z1 - l21 * out[2]) / l11
    out[0] = (z0 - l10 * out[1] - l20 * out[2]) / l00
    return True


@njit
def refine(  # noqa: PLR0917 (a numba kernel)
    qx: F64, qy: F64, m: int, x: float, y: float, th: float, target: BoolArray, echo: F32,
    count: npt.NDArray[np.uint16], origin_x: float, origin_y: float, resolution: float, width: int,
    height: int, inv_a2: float, inv_c2: float, radius: int, shaped: bool, iterations: int, info_out: F64,
) -> tuple[float, float, float, float]:  # fmt: skip
    """Gauss-Newton ascent of Σ M from (x, y, θ); returns (x, y, θ, Σ M) and the information matrix at
    the result in `info_out`."""
    grad = np.zeros(3)
    info = np.zeros((3, 3))
    grad2 = np.zeros(3)
    info2 = np.zeros((3, 3))
    step = np.zeros(3)
    damped = np.zeros((3, 3))
    best = evaluate(
        qx, qy, m, x, y, th, target, echo, count, origin_x, origin_y, resolution, width, height,
        inv_a2, inv_c2, radius, shaped, grad, info,
    )  # fmt: skip
    for _ in range(iterations):
        damped[:, :] = info
        lam = 1e-6 * (info[0, 0] + info[1, 1] + info[2, 2]) + 1e-9
        for j in range(3):
            damped[j, j] += lam
        if not _solve3(damped, grad, step):
            break
        accepted = False
        for _halving in range(5):
            f = evaluate(
                qx, qy, m, x + step[0], y + step[1], th + step[2], target, echo, count, origin_x,
                origin_y, resolution, width, height, inv_a2, inv_c2, radius, shaped, grad2, info2,
            )  # fmt: skip
            if f >= best:
                accepted = True
                break
            step *= 0.5
        if not accepted:
            break
        x += step[0]
        y += step[1]
        th += step[2]
        best = f
        grad[:] = grad2
        info[:, :] = info2
        if abs(step[0]) < 5e-4 and abs(step[1]) < 5e-4 and abs(step[2]) < 5e-5:
            break
    info_out[:, :] = info
    return x, y, th, best


# ---- the match ----------------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Window:
    """The correlative search's extent around the prior: ± metres and ± radians."""

    half_m: float
    half_rad: float
    # Cost per m² and per rad² away from the prior (Cartographer's translation/rotation delta weights).
    w_trans: float = 0.0
    w_rot: float = 0.0


@dataclass(frozen=True, slots=True)
class Glass:
    """What the mapper knows of glass: its pane cells, ghost and direct echo counts (flat, empty when
    the mapper has no such layers) and its panes as segments (rows x0, y0, x1, y1)."""

    panes: BoolArray
    ghosts: npt.NDArray[np.int32]
    hits: npt.NDArray[np.int32]
    segments: F64

    @classmethod
    def none(cls) -> Glass:
        return cls(np.zeros(0, np.bool_), np.zeros(0, np.int32), np.zeros(0, np.int32), np.zeros((0, 4)))


@dataclass(frozen=True, slots=True)
class Match:
    """A refined sensor pose, how well the scan fits there, and what it leaves undetermined."""

    pose: Pose2D
    prior: Pose2D
    score: float  # the share of the scan's echoes the map explains there (M ≥ half a wall's peak)
    beams: int  # beams matched
    information: F64  # 3 × 3 in (x, y, θ·LEVER_M), per matched beam
    degenerate: tuple[tuple[float, float, float], ...]  # unit directions (x, y, θ·LEVER_M) left open

    def constrained(self) -> Pose2D:
        """The match where it is determined, the prior along its degenerate directions."""
        p, q = self.pose, self.prior
        d = np.array([p.x - q.x, p.y - q.y, LEVER_M * wrap_angle(p.theta - q.theta)])
        for v in self.degenerate:
            u = np.asarray(v)
            d -= float(u @ d) * u
        return Pose2D(
            self.prior.x + float(d[0]),
            self.prior.y + float(d[1]),
            wrap_angle(q.theta + float(d[2]) / LEVER_M),
        )


@dataclass(frozen=True, slots=True)
class Points:
    """End points in the sensor frame (the first `n` of `px`, `py`)."""

    px: F64
    py: F64
    n: int

    @property
    def reach(self) -> float:
        return float(np.hypot(self.px[: self.n], self.py[: self.n]).max()) if self.n else 0.0

    def every(self, k: int) -> Points:
        return Points(
            np.ascontiguousarray(self.px[: self.n : k]),
            np.ascontiguousarray(self.py[: self.n : k]),
            len(range(0, self.n, k)),
        )


class ScanPoints(Points):
    """A scan's end points in the sensor frame: every `stride`-th beam with an echo in [d_min, d_max]."""

    def __init__(self, scan: LaserScan, d_min: float, d_max: float, stride: int) -> None:
        ranges = np.ascontiguousarray(scan.ranges, dtype=np.float32)
        px = np.empty(ranges.shape[0], dtype=np.float64)
        py = np.empty(ranges.shape[0], dtype=np.float64)
        a0, inc = float(scan.angle_min), float(scan.angle_increment)
        n = scan_points(ranges, a0, inc, d_min, d_max, stride, px, py)
        super().__init__(px, py, n)


def angle_step(reach: float, resolution: float) -> float:
    """The heading step that moves the farthest end point by about one cell (Olson)."""
    if reach <= 0.0:
        return MAX_ANGLE_STEP
    return min(MAX_ANGLE_STEP, max(MIN_ANGLE_STEP, resolution / reach))


def peak_level(sigma_cells: float) -> float:
    """M on a straight wall of cells at the matched distance: what a perfectly explained beam scores."""
    return 1.0 - math.exp(-sigma_cells * math.sqrt(2.0 * math.pi))


def select(mm: MatchMap, pts: Points, pose: Pose2D, glass: Glass, *, gate: bool) -> Points:
    """The end points that may be matched from `pose`: none through or in glass or ghosts, and with
    `gate` only those near a target."""
    spec = mm.spec
    qx = np.empty(pts.n, dtype=np.float64)
    qy = np.empty(pts.n, dtype=np.float64)
    m = select_beams(
        pts.px, pts.py, pts.n, pose.x, pose.y, pose.theta, mm.coarse, gate, glass.panes, glass.ghosts,
        glass.hits, glass.segments, spec.origin_x, spec.origin_y, spec.resolution, spec.width, spec.height,
        qx, qy,
    )  # fmt: skip
    return Points(qx, qy, m)


def search(mm: MatchMap, pts: Points, prior: Pose2D, window: Window) -> tuple[Pose2D, float]:
    """The correlative search's best sensor pose in `window` around `prior`, and its score."""
    spec = mm.spec
    res = spec.resolution
    step = angle_step(pts.reach, res)
    half_cells = max(0, round(window.half_m / res))
    half_angles = max(0, round(window.half_rad / step))
    rows = np.empty(pts.n, dtype=np.int64)
    cols = np.empty(pts.n, dtype=np.int64)
    x, y, th, score = correlative(
        pts.px, pts.py, pts.n, prior.x, prior.y, prior.theta, half_cells, half_angles, step, mm.coarse,
        spec.origin_x, spec.origin_y, res, spec.width, spec.height, window.w_trans, window.w_rot, rows, cols,
    )  # fmt: skip
    return Pose2D(x, y, wrap_angle(th)), score


def refine_at(
    mm: MatchMap,
    pts: Points,
    start: Pose2D,
    prior: Pose2D,
    *,
    glass: Glass,
    config: LocalizationConfig,
) -> Match:
    """Select the beams at `start`, refine, and judge the result (`prior` is what it corrects)."""
    spec = mm.spec
    res = spec.resolution
    q = select(mm, pts, start, glass, gate=True)
    radius = math.floor(1.0 + 3.0 * config.sigma_cells)
    inv_a2 = 1.0 / (config.sigma_cells * res) ** 2
    inv_c2 = 1.0 / (config.sigma_across_cells * res) ** 2
    grid = (mm.target, mm.echo, mm.count, spec.origin_x, spec.origin_y, res, spec.width, spec.height)
    field = (*grid, inv_a2, inv_c2, radius)
    info = np.zeros((3, 3))
    # Round Gaussians first (a wide basin), then shaped to the walls (no pull from a wall's neighbours).
    x, y, th, _ = refine(
        q.px, q.py, q.n, start.x, start.y, start.theta, *field, False, REFINE_ITERATIONS, info
    )
    x, y, th, _ = refine(q.px, q.py, q.n, x, y, th, *field, True, REFINE_ITERATIONS, info)
    level = 0.5 * peak_level(config.sigma_cells)
    score = explained(pts.px, pts.py, pts.n, x, y, th, *field, False, level) / max(pts.n, 1)
    scaled = info.copy()
    scaled[2, :] /= LEVER_M
    scaled[:, 2] /= LEVER_M
    scaled /= max(q.n, 1)
    return Match(
        pose=Pose2D(x, y, wrap_angle(th)),
        prior=prior,
        score=score,
        beams=q.n,
        information=scaled,
        degenerate=degenerate_directions(scaled, config.degenerate_ratio),
    )


def degenerate_directions(info: F64, ratio: float) -> tuple[tuple[float, float, float], ...]:
    """The directions (x, y, θ·LEVER_M) the scan leaves open. A translation is open when its
    information, the heading left free, is under `ratio` of the best-determined translation's (the
    length of a corridor); the heading when its own, the translation left free, is (a round room).
    Translation and heading are judged apart: far beams make the heading's information dwarf any
    translation's, which says nothing of whether the translation is determined."""
    tt = info[:2, :2]
    tr = info[:2, 2]
    rr = float(info[2, 2])
    marginal = tt - np.outer(tr, tr) / rr if rr > 0.0 else tt
    values, vectors = np.linalg.eigh(marginal)
    top = float(values[1])
    if not top > 0.0:
        return ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))
    out: list[tuple[float, float, float]] = []
    if values[0] < ratio * top:
        out.append((float(vectors[0, 0]), float(vectors[1, 0]), 0.0))
    heading = rr - float(tr @ np.linalg.solve(tt, tr)) if np.linalg.det(tt) > 0.0 else 0.0
    if heading < ratio * top:
        out.append((0.0, 0.0, 1.0))
    return tuple(out)


def match(
    mm: MatchMap,
    pts: Points,
    prior: Pose2D,
    window: Window,
    *,
    glass: Glass,
    config: LocalizationConfig,
) -> Match:
    """The correlative search around `prior` (a sensor pose), then the refinement from its best. In a
    search as narrow as tracking's the beams that pass through known glass or end in ghosts from the
    prior are left out of both; in a wider one the prior cannot tell them, and they are left out of the
    refinement only, from the search's best."""
    narrow = window.half_m <= config.search_m and window.half_rad <= math.radians(config.search_deg)
    clear = select(mm, pts, prior, glass, gate=False) if narrow else pts
    start, _ = search(mm, clear.every(2), prior, window)
    if not narrow:
        clear = select(mm, pts, start, glass, gate=False)
    return refine_at(mm, clear, start, prior, glass=glass, config=config)
