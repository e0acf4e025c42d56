"""Mirror geometry of glass panes: the kernels of the glass-aware mapper (docs/glass.md).

A clean pane returns almost nothing at oblique incidence, but it reflects about a tenth of the beam
(R ≈ 0.05–0.2 per surface pair, rising to 1 at grazing incidence). The reflected share that reaches
an opaque surface comes back along the same path: the laser reports a "ghost" at the range of the
whole path, straight on along the beam, that is behind the pane at the **mirror image** of a surface
the robot also sees directly. Everything here follows from that one relation. For a pane on the line
n·p = ρ (unit normal n) and a beam from the sensor s along the unit direction d, crossing the line at
h = s + t d (t = (ρ − n·s) / (n·d)), a ghost at range r mirrors the point

    q = h + (r − t) d',   d' = d − 2 (d·n) n            (the reflected direction),

which must lie on an observed surface. Three uses:

- **voting** (`vote_mirrors`): for a fixed orientation n, as the unknown offset ρ varies, q slides
  along n from s + r d' (t = 0) to the echo itself (t = r). Every observed surface on that slide is
  a pane hypothesis (n, ρ); votes accumulate in a Hough table over scans.
- **verifying** (`verify_line`): for a hypothesis, every beam that crosses it predicts where its
  ghost would be (march the reflected ray through the map to the first surface). An echo there
  supports the pane at the crossing point; a beam that went further than the predicted ghost, or
  returned nothing, refutes it there (the first echo would have been the ghost); an echo nearer than
  the prediction is a surface seen through the glass and says nothing.
- **explaining** (`explain_beams`, `reclassify_cells`): once a pane is confirmed, echoes whose
  mirror lands on a surface are ghosts, now and retroactively.

RSSI: a ghost has its source's power times R² over a longer path, one to two decades below what a
real surface at that range gives. Ranges normalised by 2·k·log10(r) (k counts per decade of power)
make RSSI comparable across ranges: a candidate ghost must be at least `margin` counts below its
source's normalised RSSI, or its mirror relation counts as a coincidence (a real wall opposite a
similar one: a plain corridor is mirror-symmetric about its centre line).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from glassbot.jit import njit
from glassbot.mapper.directions import direction_bit, seen_along

FloatArray = npt.NDArray[np.float64]
F32Array = npt.NDArray[np.float32]
I32Array = npt.NDArray[np.int32]

# Beams closer than this to parallel with a pane (|cos| of the angle between beam and normal) are
# not used: the crossing point is ill-defined and the pane reflects nearly everything there.
MIN_COS_INCIDENCE = 0.2

# Within this of normal incidence a pane returns its own specular echo (the LMS1xx sees glass
# square on); a beam that passes the line there weighs this many misses.
NORMAL_INCIDENCE_COS = math.cos(math.radians(2.0))
NORMAL_MISS_WEIGHT = 10.0

# verify_line's outcomes per beam, counted per bin along the line.
V_MATCH = 0  # an echo where the ghost was predicted: the pane is there
V_MISS = 1  # the beam went on past the predicted ghost (or returned nothing): no mirror there
V_STRONG = 2  # an echo where the ghost was predicted, but as strong as a real surface
V_ECHO = 3  # the pane's own echo (near-normal incidence) on the line
N_VERDICTS = 4

# Echoes on a line within this of its normal are the pane's own (its specular lobe, some 25° wide:
# mapper/directions.py) or a post's face on it: where they lie along n is where the glass is.
OWN_ECHO_COS = math.cos(math.radians(15.0))

# A found pane's own echoes, as a mirror source, show only along the directions they echoed to,
# widened by this many sectors of `directions.SECTOR_DEG` either side (the lobe reaches a little beyond
# the directions the robot happened to see them from).
GLASS_SOURCE_SPREAD = 2


@njit
def cell_at(x: float, y: float, origin_x: float, origin_y: float, res: float, width: int, height: int) -> int:  # noqa: PLR0917 (a numba kernel)
    col = math.floor((x - origin_x) / res)
    row = math.floor((y - origin_y) / res)
    if 0 <= row < height and 0 <= col < width:
        return row * width + col
    return -1


# A cell's echoes mark where in it they fell, on a SUB × SUB grid of bits (glassbot/planner/surfaces.py).
SUB = 4
# A sub-square's score of echoes that are not faint, less those that are (`add_echoes`), stays within
# this: an int16, and a surface seen for minutes is not outvoted by a few minutes of its ghosts.
SCORE_LIMIT = 1000


@njit
def sub_index(x: float, y: float, origin_x: float, origin_y: float, res: float) -> int:
    """The sub-square of its cell that (x, y) lies in (row-major, SUB × SUB)."""
    fx = (x - origin_x) / res
    fy = (y - origin_y) / res
    sx = min(SUB - 1, max(0, int((fx - math.floor(fx)) * SUB)))
    sy = min(SUB - 1, max(0, int((fy - math.floor(fy)) * SUB)))
    return sy * SUB + sx


@njit
def sub_bit(x: float, y: float, origin_x: float, origin_y: float, res: float) -> int:
    """The bit of the sub-square of its cell that (x, y) lies in."""
    return 1 << sub_index(x, y, origin_x, origin_y, res)


@njit
def echo_extent(  # noqa: PLR0917 (a numba kernel)
    nx: float,
    ny: float,
    rho: float,
    a0: float,
    a1: float,
    band: float,
    sub_mask: npt.NDArray[np.uint16],
    origin_x: float,
    origin_y: float,
    res: float,
    width: int,
    height: int,
) -> tuple[float, float]:
    """The stretch a0..a1 of the line n·p = ρ (along-coordinates): how far along it the sub-squares
    within `band` of it that hold direct echoes (`sub_mask`) reach, from their centres half a
    sub-square either way; (inf, -inf) where none do."""
    sub = res / SUB
    fine = 0.5 * sub
    n_a = max(1, math.ceil((a1 - a0) / fine))
    n_o = max(1, math.ceil(band / fine))
    lo, hi = math.inf, -math.inf
    for i in range(n_a):
        a = a0 + (i + 0.5) * (a1 - a0) / n_a
        for j in range(-n_o, n_o + 1):
            o = rho + band * j / n_o
            x = o * nx - a * ny
            y = o * ny + a * nx
            k = cell_at(x, y, origin_x, origin_y, res, width, height)
            if k < 0 or not sub_mask[k] & sub_bit(x, y, origin_x, origin_y, res):
                continue
            cx = origin_x + (math.floor((x - origin_x) / sub) + 0.5) * sub
            cy = origin_y + (math.floor((y - origin_y) / sub) + 0.5) * sub
            along = cx * -ny + cy * nx
            lo = min(lo, along - 0.5 * sub)
            hi = max(hi, along + 0.5 * sub)
    return lo, hi


@njit
def is_weaker(  # noqa: PLR0917 (a numba kernel)
    beam_rssi: float, cell: int, rsum: F32Array, rcount: I32Array, margin: float, use_rssi: bool
) -> int:
    """1 if the echo is `margin` below its source cell's normalised RSSI, 0 if not, -1 if unknown."""
    if not use_rssi or math.isnan(beam_rssi) or rcount[cell] == 0:
        return -1
    if beam_rssi < rsum[cell] / rcount[cell] - margin:
        return 1
    return 0


@njit
def runs_along(  # noqa: PLR0917 (a numba kernel)
    x: float,
    y: float,
    nx: float,
    ny: float,
    surface: I32Array,
    surface_min: int,
    origin_x: float,
    origin_y: float,
    res: float,
    width: int,
    height: int,
) -> bool:
    """Whether the surface at (x, y) runs along n (a cell of it two cells away either way along n).

    A surface perpendicular to a pane is its own mirror image across the pane's line wherever that
    line lies: a ghost of it says that there is a mirror, but not where along n. Such sources are
    left out of the votes and the verdicts.
    """
    for sign in (-2.0, 2.0):  # two cells: a wall two cells thick at 45° to n is not along it
        c = cell_at(x + sign * res * nx, y + sign * res * ny, origin_x, origin_y, res, width, height)
        if c < 0 or surface[c] < surface_min:
            return False
    return True


@njit
def first_surface(  # noqa: PLR0917 (a numba kernel)
    hx: float,
    hy: float,
    dx: float,
    dy: float,
    skip: float,
    max_len: float,
    surface: I32Array,
    surface_min: int,
    origin_x: float,
    origin_y: float,
    res: float,
    width: int,
    height: int,
) -> tuple[float, int]:
    """March from (hx, hy) along (dx, dy) in half-cell steps from `skip` to `max_len`: the distance
    to the first cell with `surface_min` direct echoes and that cell, or (-1, -1)."""
    step = 0.5 * res
    s = skip
    while s <= max_len:
        c = cell_at(hx + s * dx, hy + s * dy, origin_x, origin_y, res, width, height)
        if c >= 0 and surface[c] >= surface_min:
            return s, c
        s += step
    return -1.0, -1


@njit
def first_echo(  # noqa: PLR0917 (a numba kernel)
    hx: float,
    hy: float,
    dx: float,
    dy: float,
    skip: float,
    max_len: float,
    surface: I32Array,
    surface_min: int,
    sub_mask: npt.NDArray[np.uint16],
    origin_x: float,
    origin_y: float,
    res: float,
    width: int,
    height: int,
) -> tuple[float, int]:
    """`first_surface`, to the sub-square: the distance to the first sub-square that holds direct
    echoes (`sub_mask`) in a cell with `surface_min` of them, and that cell, or (-1, -1).

    A wall met at a slant is entered through a corner of its cells up to a cell's diagonal before the
    ray meets the wall itself; what lies in that corner is free, and a mirror image there is no match."""
    step = 0.5 * res
    fine = res / (2 * SUB)
    grid = (origin_x, origin_y, res, width, height)
    s, _ = first_surface(hx, hy, dx, dy, skip, max_len, surface, surface_min, *grid)
    while s >= 0.0:
        # A surface cell, entered at most a coarse step ago: walk it, and what follows it, finely.
        f = max(skip, s - step)
        while f <= max_len:
            x = hx + f * dx
            y = hy + f * dy
            k = cell_at(x, y, *grid)
            if k >= 0 and surface[k] >= surface_min:
                if sub_mask[k] & sub_bit(x, y, origin_x, origin_y, res):
                    return f, k
            elif f > s:
                break
            f += fine
        s, _ = first_surface(hx, hy, dx, dy, f, max_len, surface, surface_min, *grid)
    return -1.0, -1


@njit
def surface_point(c: int, hits: I32Array, pos_x: F32Array, pos_y: F32Array) -> tuple[float, float]:
    """Where in cell `c` its direct echoes lie (their mean): the surface, to a centimetre."""
    n = max(1, hits[c])
    return pos_x[c] / n, pos_y[c] / n


# The sources one echo remembers having voted for: the nearer slides of all orientations meet near
# the echo, where one source is met many times.
SEEN_MAX = 64


@njit
def _clip(f: float, b: float, lo: float, hi: float, j0: int, j1: int) -> tuple[int, int]:  # noqa: PLR0917 (a numba kernel)
    """The samples j of [j0, j1] at which f + j b may lie in [lo, hi) (a sample more either side:
    rounding never drops one). Empty: j0 > j1."""
    if abs(b) < 1e-12:
        return (j0, j1) if lo <= f < hi else (1, 0)
    ja = (lo - f) / b
    jb = (hi - f) / b
    if ja > jb:
        ja, jb = jb, ja
    return max(j0, math.floor(ja) - 1), min(j1, math.ceil(jb) + 1)


@njit
def vote_mirrors(  # noqa: PLR0917 (a numba kernel)
    sx: float,
    sy: float,
    dirx: FloatArray,
    diry: FloatArray,
    ranges: FloatArray,
    rssi: FloatArray,
    stride: int,
    offset: int,
    surface: I32Array,
    surface_min: int,
    hits: I32Array,
    pos_x: F32Array,
    pos_y: F32Array,
    rsum: F32Array,
    rcount: I32Array,
    use_rssi: bool,
    rssi_margin: float,
    origin_x: float,
    origin_y: float,
    res: float,
    width: int,
    height: int,
    cos_phi: FloatArray,
    sin_phi: FloatArray,
    rho_min: float,
    rho_res: float,
    min_t: float,
    end_gap: float,
    acc: F32Array,
    ring: FloatArray,
    ring_at: int,
) -> tuple[int, int]:
    """Hough votes (orientation, offset) for the panes that would make each echo a mirror image.

    For each orientation n, the candidate sources of an echo slide along n (module docstring); each
    observed surface met there is a source q, and the pane that mirrors q onto the echo g is exact:
    the perpendicular bisector of g and q (the surface point is the mean of its cell's echoes). Its
    orientation and offset get one vote, and go into the `ring` of recent votes at `ring_at` (a line
    proposed from the table is placed at the median of its votes). `ranges` 0 = no echo. Every
    `stride`-th beam from `offset`. An echo whose RSSI shows it as strong as its would-be source does
    not vote. Returns the number of votes cast and the ring's next index.
    """
    n_phi = cos_phi.shape[0]
    n_rho = acc.shape[1]
    n_ring = ring.shape[0]
    phi_step = math.pi / n_phi
    votes = 0
    seen_by = np.full(surface.shape[0], -1, dtype=np.int32)  # the last echo each source voted for
    # The sources, and the box of cells they lie in: the slides are marched only there.
    is_source = np.empty(surface.shape[0], dtype=np.bool_)
    col0, row0, col1, row1 = width, height, -1, -1
    for c in range(surface.shape[0]):
        is_source[c] = surface[c] >= surface_min
        if is_source[c]:
            col, row = c % width, c // width
            col0, row0, col1, row1 = min(col0, col), min(row0, row), max(col1, col), max(row1, row)
    if col1 < 0:
        return 0, ring_at
    inv_res = 1.0 / res
    for i in range(offset, ranges.shape[0], stride):
        r = ranges[i]
        if r <= 0.0:
            continue
        t1 = r - end_gap
        if t1 <= min_t:
            continue
        dx = dirx[i]
        dy = diry[i]
        gx = sx + r * dx
        gy = sy + r * dy
        n_seen = 0
        for k in range(n_phi):
            nx = cos_phi[k]
            ny = sin_phi[k]
            dn = dx * nx + dy * ny
            if abs(dn) < MIN_COS_INCIDENCE:
                continue
            mx = dx - 2.0 * dn * nx
            my = dy - 2.0 * dn * ny
            # q(t) = s + r d' + 2 t (d·n) n, sampled from t = min_t up to t1 one cell apart along n:
            # in cells, sample j lies at f0 + j b.
            step = res / (2.0 * abs(dn))
            bx = 2.0 * step * dn * nx * inv_res
            by = 2.0 * step * dn * ny * inv_res
            fx = (sx + r * mx + 2.0 * min_t * dn * nx - origin_x) * inv_res
            fy = (sy + r * my + 2.0 * min_t * dn * ny - origin_y) * inv_res
            j0, j1 = _clip(fx, bx, col0, col1 + 1, 0, math.floor((t1 - min_t) / step))
            j0, j1 = _clip(fy, by, row0, row1 + 1, j0, j1)
            fx += j0 * bx
            fy += j0 * by
            for _ in range(j0, j1 + 1):
                col = math.floor(fx)
                row = math.floor(fy)
                fx += bx
                fy += by
                if not (0 <= row < height and 0 <= col < width):
                    continue
                c = row * width + col
                if not is_source[c]:
                    continue
                if seen_by[c] == i:
                    continue  # a source votes once an echo (the first SEEN_MAX of them are remembered)
                if n_seen < SEEN_MAX:
                    seen_by[c] = i
                    n_seen += 1
                if is_weaker(rssi[i], c, rsum, rcount, rssi_margin, use_rssi) == 0:
                    continue
                px, py = surface_point(c, hits, pos_x, pos_y)
                # The pane through which q shows at g: |h - q| = r - t for h = s + t d.
                wx = sx - px
                wy = sy - py
                den = 2.0 * (r + dx * wx + dy * wy)
                if den <= 1e-9:
                    continue
                te = (r * r - wx * wx - wy * wy) / den
                if te < min_t or te > t1:
                    continue
                ex = gx - px
                ey = gy - py
                el = math.hypot(ex, ey)
                if el < 1e-6:
                    continue
                ex /= el
                ey /= el
                if abs(dx * ex + dy * ey) < MIN_COS_INCIDENCE:
                    continue
                if runs_along(px, py, ex, ey, surface, surface_min, origin_x, origin_y, res, width, height):
                    continue
                phi = math.atan2(ey, ex)
                if phi < 0.0:
                    phi += math.pi
                    ex = -ex
                    ey = -ey
                if phi >= math.pi:
                    phi -= math.pi
                    ex = -ex
                    ey = -ey
                rho = 0.5 * ((gx + px) * ex + (gy + py) * ey)
                kk = min(n_phi - 1, math.floor(phi / phi_step))
                b = math.floor((rho - rho_min) / rho_res)
                if 0 <= b < n_rho:
                    acc[kk, b] += 1.0
                    votes += 1
                    ring[ring_at, 0] = phi
                    ring[ring_at, 1] = rho
                    ring_at += 1
                    if ring_at == n_ring:
                        ring_at = 0
    return votes, ring_at


@njit
def verify_line(  # noqa: PLR0917 (a numba kernel)
    sx: float,
    sy: float,
    dirx: FloatArray,
    diry: FloatArray,
    ranges: FloatArray,
    rssi: FloatArray,
    nx: float,
    ny: float,
    rho: float,
    a_min: float,
    surface: I32Array,
    surface_min: int,
    hits: I32Array,
    pos_x: F32Array,
    pos_y: F32Array,
    rsum: F32Array,
    rcount: I32Array,
    use_rssi: bool,
    rssi_margin: float,
    origin_x: float,
    origin_y: float,
    res: float,
    width: int,
    height: int,
    min_t: float,
    end_gap: float,
    tol: float,
    d_max: float,
    no_echo_reach: float,
    pane_t: FloatArray,
    pane_owner: I32Array,
    glass_lines: FloatArray,
    glass_state: npt.NDArray[np.int8],
    ghost: npt.NDArray[np.bool_],
    too_near: npt.NDArray[np.bool_],
    owner: int,
    claims: bool,
    claimed: I32Array,
    counts: F32Array,
    doubted: npt.NDArray[np.bool_],
    own_echo: FloatArray,
    glass: npt.NDArray[np.bool_],
    hit_dirs: npt.NDArray[np.uint64],
) -> int:
    """Each beam's verdict on a pane on the line n·p = ρ where it crosses it, into `counts[verdict,
    bin]` (bins of one cell along u = (−n_y, n_x), from `a_min`). A beam that went through another
    line's known pane before this line (at `pane_t`, of line `pane_owner`), or whose echo another
    line's pane explains as its ghost (`ghost`), is left out: that pane shapes its echo. So is one
    whose echo came closer than D_min (`too_near`: its range is not trusted, but it was not empty).
    A beam whose echo another line already matched as its ghost (`claimed`, by a confirmed line, run
    first) is left out too: one echo is one mirror image, and a confirmed line still growing its panes
    explains it better than a line through the glass's corner whose mirror maps the same ghosts onto
    other walls. With `claims`, this line's matches claim their beams. A source the mapper doubts
    (`doubted`: its echoes as weak as a mirror image's) gives no verdict: a row of ghosts, or a pane
    seen through its faint echo, casts no ghost of its own (its image would be R² weaker still, under
    the receiver's threshold); the misses predicted from them eroded a found pane the robot saw from
    across the room, and while the matches counted, a pane was found across the destination inside
    a glass box (meeting_room), where the robot sees images of images. The echoes on the line near
    its normal add their signed distance from it along n (o) and their place along u (a) to
    `own_echo`: [Σo, Σo², count, Σa, Σa², Σao], where the glass itself lies, and whether along this
    line. A `glass` source (a found pane's own echoes) met along a direction it never echoed to
    (`hit_dirs`) gives no verdict: from there the glass passes the ray on and shows no image, and the
    misses predicted from another screen's own echoes eroded a pane seen between two parallel screens
    (docs/glass.md). A beam that goes on through another found glass where its reflection would go
    through that glass too (`glass_lines`, `glass_state`: the glass's line, where no view judged it
    open) gives no verdict: its echo is a surface seen through that glass as well as an image in this
    line. Rooms behind a glass wall repeat (offices of one width): their walls mirror one another across
    lines through the corridor, and those views confirmed panes across it that the robot could not pass.
    Returns this scan's matches."""
    n_bins = counts.shape[1]
    matches = 0
    ux = -ny
    uy = nx
    sn = sx * nx + sy * ny
    for i in range(ranges.shape[0]):
        if too_near[i] or (claimed[i] >= 0 and claimed[i] != owner):
            continue
        dx = dirx[i]
        dy = diry[i]
        dn = dx * nx + dy * ny
        if abs(dn) < MIN_COS_INCIDENCE:
            continue
        t = (rho - sn) / dn
        if t < min_t or t > d_max:
            continue
        other = pane_owner[i] >= 0 and pane_owner[i] != owner
        if other and pane_t[i] < t - tol:
            continue  # went through another pane first
        hx = sx + t * dx
        hy = sy + t * dy
        b = math.floor((hx * ux + hy * uy - a_min) / res)
        if b < 0 or b >= n_bins:
            continue
        r = ranges[i]
        echo = r > 0.0
        if echo and r < t - tol:
            continue  # stopped before the line: says nothing about it
        if echo and r <= t + tol:
            counts[V_ECHO, b] += 1.0
            if abs(dn) >= OWN_ECHO_COS:
                off = (r - t) * dn  # n·(s + r d) - ρ
                along = (sx + r * dx) * ux + (sy + r * dy) * uy
                own_echo[0] += off
                own_echo[1] += off * off
                own_echo[2] += 1.0
                own_echo[3] += along
                own_echo[4] += along * along
                own_echo[5] += along * off
            continue
        if abs(dn) >= NORMAL_INCIDENCE_COS:
            # Square on, a pane mirrors the beam straight back: its own echo comes first, always.
            # A beam that went on through the line there says no pane is there.
            counts[V_MISS, b] += NORMAL_MISS_WEIGHT
            continue
        if other and ghost[i]:
            continue  # another pane explains the echo
        mx = dx - 2.0 * dn * nx
        my = dy - 2.0 * dn * ny
        reach = (r - t + tol) if echo else min(no_echo_reach, d_max) - t
        if reach <= 0.0:
            continue
        m, c = first_surface(
            hx, hy, mx, my, end_gap, reach, surface, surface_min, origin_x, origin_y, res, width, height
        )
        if m < 0.0:
            continue  # nothing to mirror: a surface seen through the glass, or open space
        if doubted[c]:
            continue  # a source as weak as a ghost: its own image would be R² weaker still
        if glass[c] and not seen_along(hit_dirs[c], mx, my, GLASS_SOURCE_SPREAD):
            continue  # glass, met where it shows no image
        px, py = surface_point(c, hits, pos_x, pos_y)
        if runs_along(px, py, nx, ny, surface, surface_min, origin_x, origin_y, res, width, height):
            continue  # its own mirror image wherever the line lies: no verdict on where
        m = (px - hx) * mx + (py - hy) * my  # to the surface itself, not to where the ray enters its cell
        if behind_same_glass(hx, hy, dx, dy, reach - tol, mx, my, m, glass_lines, glass_state, owner, res):
            continue  # the echo and the image both behind that glass: seen through it
        if not echo:
            counts[V_MISS, b] += 1.0
        elif abs(t + m - r) <= tol:
            if is_weaker(rssi[i], c, rsum, rcount, rssi_margin, use_rssi) == 0:
                counts[V_STRONG, b] += 1.0
            else:
                counts[V_MATCH, b] += 1.0
                matches += 1
                if claims:
                    claimed[i] = owner
        elif t + m < r - tol:
            counts[V_MISS, b] += 1.0
    return matches


@njit
def behind_same_glass(  # noqa: PLR0917 (a numba kernel)
    hx: float,
    hy: float,
    dx: float,
    dy: float,
    reach: float,
    mx: float,
    my: float,
    m: float,
    glass_lines: FloatArray,
    glass_state: npt.NDArray[np.int8],
    owner: int,
    res: float,
) -> bool:
    """Whether the beam, `reach` on from (hx, hy) along d, and its reflection there, `m` along
    (mx, my), both go through one other found glass: its line (`glass_lines` rows nx, ny, ρ, line,
    a_min) where its bins (`glass_state`, a row each, one cell long) are not judged open."""
    for p in range(glass_lines.shape[0]):
        if int(glass_lines[p, 3]) == owner:
            continue
        nx, ny, rho, a_min = glass_lines[p, 0], glass_lines[p, 1], glass_lines[p, 2], glass_lines[p, 4]
        here = rho - (hx * nx + hy * ny)
        through = 0
        for ex, ey, length in ((dx, dy, reach), (mx, my, m)):
            en = ex * nx + ey * ny
            if abs(en) < 1e-9:
                break
            t = here / en
            if not 0.0 < t < length:
                break
            b = math.floor(((hx + t * ex) * -ny + (hy + t * ey) * nx - a_min) / res)
            if b < 0 or b >= glass_state.shape[1] or glass_state[p, b] < 0:
                break
            through += 1
        if through == 2:
            return True
    return False


@njit
def crossing(  # noqa: PLR0917 (a numba kernel)
    sx: float,
    sy: float,
    dx: float,
    dy: float,
    nx: float,
    ny: float,
    rho: float,
    a0: float,
    a1: float,
    slack: float,
) -> float:
    """Where the ray s + t d crosses the pane segment (line n·p = ρ, along-coordinates a0..a1 widened
    by `slack`): t, or -1 (no crossing ahead, or too near parallel)."""
    dn = dx * nx + dy * ny
    if abs(dn) < 1e-9:
        return -1.0
    t = (rho - (sx * nx + sy * ny)) / dn
    if t <= 0.0:
        return -1.0
    a = (sx + t * dx) * -ny + (sy + t * dy) * nx
    if a < a0 - slack or a > a1 + slack:
        return -1.0
    return t


@njit
def explain_beams(  # noqa: PLR0917 (a numba kernel)
    sx: float,
    sy: float,
    dirx: FloatArray,
    diry: FloatArray,
    ranges: FloatArray,
    rssi: FloatArray,
    panes: FloatArray,
    surface: I32Array,
    surface_min: int,
    hits: I32Array,
    pos_x: F32Array,
    pos_y: F32Array,
    rsum: F32Array,
    rcount: I32Array,
    use_rssi: bool,
    rssi_margin: float,
    origin_x: float,
    origin_y: float,
    res: float,
    width: int,
    height: int,
    min_t: float,
    end_gap: float,
    tol: float,
    ghost: npt.NDArray[np.bool_],
    pane_t: FloatArray,
    pane_owner: I32Array,
    sub_mask: npt.NDArray[np.uint16],
) -> int:
    """Mark the echoes that are mirror images in the confirmed `panes` (rows nx, ny, ρ, a0, a1, line),
    and give each beam's distance to the first pane it crosses (`pane_t`, inf: none) and that pane's
    line (`pane_owner`, -1: none).

    The nearest pane a beam crosses before its echo decides: the echo is a ghost when the reflected
    ray from the crossing meets a surface at the echo's remaining range (and its RSSI does not show it
    as strong as that surface). The surface is met where its direct echoes are (`first_echo`, by the
    sub-squares of `sub_mask`), not where the ray enters its cell. Returns the number of ghosts.
    """
    n = 0
    for i in range(ranges.shape[0]):
        ghost[i] = False
        pane_t[i] = math.inf
        dx = dirx[i]
        dy = diry[i]
        best_t = math.inf
        best = -1
        for p in range(panes.shape[0]):
            t = crossing(sx, sy, dx, dy, panes[p, 0], panes[p, 1], panes[p, 2], panes[p, 3], panes[p, 4], tol)
            if min_t <= t < best_t:
                best_t = t
                best = p
        pane_t[i] = best_t
        pane_owner[i] = -1 if best < 0 else int(panes[best, 5])
        r = ranges[i]
        if best < 0 or r <= 0.0 or best_t >= r - end_gap:
            continue
        nx = panes[best, 0]
        ny = panes[best, 1]
        dn = dx * nx + dy * ny
        mx = dx - 2.0 * dn * nx
        my = dy - 2.0 * dn * ny
        m, c = first_echo(
            sx + best_t * dx,
            sy + best_t * dy,
            mx,
            my,
            end_gap,
            r - best_t + tol,
            surface,
            surface_min,
            sub_mask,
            origin_x,
            origin_y,
            res,
            width,
            height,
        )
        if (
            m >= 0.0
            and abs(best_t + m - r) <= tol
            and is_weaker(rssi[i], c, rsum, rcount, rssi_margin, use_rssi) != 0
        ):
            ghost[i] = True
            n += 1
    return n


@njit
def reclassify_cells(  # noqa: PLR0917 (a numba kernel)
    hits: I32Array,
    ghosts: I32Array,
    view_x: F32Array,
    view_y: F32Array,
    rsum: F32Array,
    rcount: I32Array,
    use_rssi: bool,
    rssi_margin: float,
    panes: FloatArray,
    surface_min: int,
    origin_x: float,
    origin_y: float,
    res: float,
    width: int,
    height: int,
    min_t: float,
    end_gap: float,
    tol: float,
    behind: npt.NDArray[np.bool_],
    pos_x: F32Array,
    pos_y: F32Array,
    sub_mask: npt.NDArray[np.uint16],
    dir_mask: npt.NDArray[np.uint64],
    sub_score: npt.NDArray[np.int16],
    bright_mask: npt.NDArray[np.uint16],
) -> int:
    """Retroactive: move to `ghosts` the echoes of every cell that was seen through a pane (from the
    mean of its viewpoints) and whose mirror image across it is an observed surface, with where they
    fell and whence (`sub_mask`, `dir_mask`, `sub_score`, `bright_mask`); mark `behind` the cells
    seen through a pane that stay real (surfaces behind the glass). Returns cells moved."""
    moved = 0
    for c in range(hits.shape[0]):
        h = hits[c]
        if h == 0:
            continue
        vx = view_x[c] / h
        vy = view_y[c] / h
        cx = origin_x + (c % width + 0.5) * res
        cy = origin_y + (c // width + 0.5) * res
        ex = cx - vx
        ey = cy - vy
        r = math.hypot(ex, ey)
        if r <= min_t + end_gap:
            continue
        dx = ex / r
        dy = ey / r
        for p in range(panes.shape[0]):
            nx = panes[p, 0]
            ny = panes[p, 1]
            t = crossing(vx, vy, dx, dy, nx, ny, panes[p, 2], panes[p, 3], panes[p, 4], tol)
            if t < min_t or t > r - end_gap:
                continue
            dist = cx * nx + cy * ny - panes[p, 2]
            behind[c] = True
            # The mirror image of the cell's centre: a surface in that cell or one beside it (the
            # centre is up to half a cell from the echoes).
            qx = cx - 2.0 * dist * nx
            qy = cy - 2.0 * dist * ny
            q = -1
            for oy in (-res, 0.0, res):
                for ox in (-res, 0.0, res):
                    k = cell_at(qx + ox, qy + oy, origin_x, origin_y, res, width, height)
                    if k >= 0 and hits[k] >= surface_min and (q < 0 or hits[k] > hits[q]):
                        q = k
            if q < 0:
                continue
            mean_rssi = rsum[c] / rcount[c] if rcount[c] > 0 else math.nan
            if is_weaker(mean_rssi, q, rsum, rcount, rssi_margin, use_rssi) == 0:
                continue
            ghosts[c] += h
            hits[c] = 0
            pos_x[c] = 0.0
            pos_y[c] = 0.0
            view_x[c] = 0.0
            view_y[c] = 0.0
            rsum[c] = 0.0
            rcount[c] = 0
            sub_mask[c] = 0
            dir_mask[c] = 0
            sub_score[c * SUB * SUB : (c + 1) * SUB * SUB] = 0
            bright_mask[c] = 0
            moved += 1
            break
    return moved


@njit
def add_echoes(  # noqa: PLR0917 (a numba kernel)
    sx: float,
    sy: float,
    dirx: FloatArray,
    diry: FloatArray,
    ranges: FloatArray,
    rssi: FloatArray,
    ghost: npt.NDArray[np.bool_],
    pane_t: FloatArray,
    origin_x: float,
    origin_y: float,
    res: float,
    width: int,
    height: int,
    hits: I32Array,
    ghosts: I32Array,
    view_x: F32Array,
    view_y: F32Array,
    rsum: F32Array,
    rcount: I32Array,
    behind: npt.NDArray[np.bool_],
    pos_x: F32Array,
    pos_y: F32Array,
    nearest: F32Array,
    scan: int,
    last_scan: I32Array,
    scans: I32Array,
    sub_mask: npt.NDArray[np.uint16],
    dir_mask: npt.NDArray[np.uint64],
    sub_score: npt.NDArray[np.int16],
    bright_mask: npt.NDArray[np.uint16],
    faint_below: float,
    faint_from: float,
) -> None:
    """Count each echo in its cell: as a ghost, or as a direct hit with its viewpoint, position,
    RSSI, the nearest range it was seen from, the sub-square it fell in (`sub_mask`) and the sector
    of its direction (`dir_mask`, glassbot/mapper/directions.py), and as
    `behind` a known pane when the beam went through one first. `scans` counts the scans (numbered
    `scan`) that hit a cell directly: a wall two metres away takes some sixteen beams of one scan.

    `bright_mask` marks the sub-squares most of whose echoes were not as faint as a suspected ghost
    (`sub_score`, SUB² per cell: +1 for each echo, -1 for each with a normalised RSSI under
    `faint_below` seen from beyond `faint_from`): where the surface that makes the cell an obstacle
    lies. A wall's mirror image falls into the cell of a door's jamb and would mark the doorway;
    speckle lifts one of its echoes in five over any gate, so no single echo decides."""
    for i in range(ranges.shape[0]):
        r = ranges[i]
        if r <= 0.0:
            continue
        c = cell_at(sx + r * dirx[i], sy + r * diry[i], origin_x, origin_y, res, width, height)
        if c < 0:
            continue
        if ghost[i]:
            ghosts[c] += 1
            continue
        if pane_t[i] < r:
            behind[c] = True
        hits[c] += 1
        pos_x[c] += sx + r * dirx[i]
        pos_y[c] += sy + r * diry[i]
        b = sub_index(sx + r * dirx[i], sy + r * diry[i], origin_x, origin_y, res)
        sub_mask[c] |= 1 << b
        j = c * SUB * SUB + b
        if rssi[i] < faint_below and r > faint_from:  # NaN (no RSSI) is not faint
            sub_score[j] = max(sub_score[j] - 1, -SCORE_LIMIT)
        else:
            sub_score[j] = min(sub_score[j] + 1, SCORE_LIMIT)
        if sub_score[j] > 0:
            bright_mask[c] |= 1 << b
        elif sub_score[j] < 0:
            bright_mask[c] &= ~np.uint16(1 << b)
        dir_mask[c] |= direction_bit(dirx[i], diry[i])
        nearest[c] = min(nearest[c], r)
        if last_scan[c] != scan:
            last_scan[c] = scan
            scans[c] += 1
        view_x[c] += sx
        view_y[c] += sy
        if not math.isnan(rssi[i]):
            rsum[c] += rssi[i]
            rcount[c] += 1


@njit
def vote_mode(  # noqa: PLR0917 (a numba kernel)
    ring: FloatArray,
    phi0: float,
    rho0: float,
    half_phi: float,
    half_rho: float,
    phi_edges: FloatArray,
    rho_edges: FloatArray,
) -> tuple[int, int, int]:
    """The mode of the `ring`'s votes (φ, ρ) within `half_phi`, `half_rho` of (φ0, ρ0), on the grid
    of `phi_edges` (offsets from φ0) × `rho_edges`, each bin smoothed over its eight neighbours.

    A vote is the same line again as (φ ± π, −ρ). Returns the number of votes near (φ0, ρ0) and the
    mode's bin (i, j); bins are numpy.histogram2d's (right edge open but the last's)."""
    n_i = phi_edges.shape[0] - 1
    n_j = rho_edges.shape[0] - 1
    hist = np.zeros((n_i, n_j))
    near = 0
    for k in range(ring.shape[0]):
        phi = ring[k, 0]
        if math.isnan(phi):
            continue
        dphi = phi - phi0
        rho = ring[k, 1]
        if abs(dphi) > 0.5 * math.pi:
            dphi -= math.copysign(math.pi, dphi)
            rho = -rho
        if abs(dphi) > half_phi or abs(rho - rho0) > half_rho:
            continue
        near += 1
        if not (phi_edges[0] <= dphi <= phi_edges[n_i] and rho_edges[0] <= rho <= rho_edges[n_j]):
            continue
        i = min(n_i - 1, np.searchsorted(phi_edges, dphi, side="right") - 1)
        j = min(n_j - 1, np.searchsorted(rho_edges, rho, side="right") - 1)
        hist[i, j] += 1.0
    smooth = hist.copy()
    smooth[1:, :] += hist[:-1, :]
    smooth[:-1, :] += hist[1:, :]
    for j in range(n_j - 1, 0, -1):  # plus the neighbour below (downwards: not yet summed itself)
        smooth[:, j] += smooth[:, j - 1]
    for j in range(n_j - 1):  # then plus the one above, as summed in the first pass
        smooth[:, j] += smooth[:, j + 1]
    best = np.argmax(smooth)
    return near, best // n_j, best % n_j


@njit
def line_segments(  # noqa: PLR0917 (a numba kernel)
    counts: F32Array,
    state: npt.NDArray[np.int8],
    confirmed: bool,
    nx: float,
    ny: float,
    rho: float,
    a_min: float,
    hits: I32Array,
    surface_min: int,
    origin_x: float,
    origin_y: float,
    res: float,
    width: int,
    height: int,
    bin_min: float,
    support_ratio: float,
    min_pane_bins: int,
    confirm_matches: float,
    weak_ratio: float,
    max_gap_bins: int,
    frame_bins: int,
    sub_mask: npt.NDArray[np.uint16],
    band: float,
    out: FloatArray,
) -> int:
    """Judge the bins of a line and return its stretches that hold a pane (`GlassAwareMapper._segments`
    says the rules): `state` is updated in place, the stretches (a0, a1) go into `out`, their number
    is returned. A bin is solid where its cell holds `surface_min` direct echoes (a post, a frame).
    An end bin that holds a pane by its own echoes alone ends where the sub-squares (`sub_mask`)
    holding direct echoes within `band` of the line do (`echo_extent`)."""
    n = counts.shape[1]
    solid = np.zeros(n, dtype=np.bool_)
    support = np.zeros(n, dtype=np.bool_)
    refuted = np.zeros(n, dtype=np.bool_)
    for b in range(n):
        match = counts[V_MATCH, b]
        against = counts[V_MISS, b] + counts[V_STRONG, b]
        echo = counts[V_ECHO, b]
        if match + against + echo >= bin_min:
            pane = (match >= support_ratio * against or echo >= against) and match + echo >= 1.0
            state[b] = 1 if pane else -1
        a = a_min + (b + 0.5) * res
        c = cell_at(rho * nx - a * ny, rho * ny + a * nx, origin_x, origin_y, res, width, height)
        solid[b] = c >= 0 and hits[c] >= surface_min
        support[b] = state[b] > 0
        refuted[b] = state[b] < 0 and not solid[b]
    n_out = 0
    b = 0
    while b < n:
        if not (support[b] or solid[b]):
            b += 1
            continue
        # A run: bins that support a pane or are solid, bridged over gaps of max_gap_bins at most
        # that nothing refutes.
        r0 = r1 = b
        k = b + 1
        while k < n:
            if support[k] or solid[k]:
                r1 = k
            elif k - r1 > max_gap_bins or refuted[k]:
                break
            k += 1
        b = r1 + 1
        b0, b1, inside = -1, -1, 0
        for k in range(r0, r1 + 1):
            if support[k]:
                inside += 1
                b1 = k
                if b0 < 0:
                    b0 = k
        if inside < min_pane_bins:
            continue
        matched = 0.0
        strong = 0.0
        for k in range(b0, b1 + 1):
            matched += counts[V_MATCH, k]
            strong += counts[V_STRONG, k]
        if matched < (0.5 * weak_ratio if confirmed else weak_ratio) * strong:
            continue  # too many "ghosts" as strong as their sources: no mirror, a symmetric room
        if not confirmed and matched < confirm_matches:
            continue  # too little evidence yet
        w0 = _frame_end(b0, -1, solid, refuted, frame_bins)
        w1 = _frame_end(b1, 1, solid, refuted, frame_bins)
        a0 = a_min + (w0 + 1 if w0 < b0 else b0) * res
        a1 = a_min + (w1 if w1 > b1 else b1 + 1) * res
        # An end at its end bin's edge (a post next to it, or none), that bin held by its own echoes
        # alone: the pane ends where they fell (a door jamb's echoes drew it 0.13 m into a door).
        grid = (origin_x, origin_y, res, width, height)
        if w0 >= b0 - 1 and _by_own_echoes(counts, b0, support_ratio):
            lo, _ = echo_extent(nx, ny, rho, a0, a0 + res, band, sub_mask, *grid)
            a0 = max(a0, lo) if math.isfinite(lo) else a0
        if w1 <= b1 + 1 and _by_own_echoes(counts, b1, support_ratio):
            _, hi = echo_extent(nx, ny, rho, a1 - res, a1, band, sub_mask, *grid)
            a1 = min(a1, hi) if math.isfinite(hi) else a1
        out[n_out, 0] = a0
        out[n_out, 1] = max(a0, a1)
        n_out += 1
    return n_out


@njit
def _by_own_echoes(counts: F32Array, b: int, support_ratio: float) -> bool:
    """Whether a bin that holds a pane holds it by the line's own echoes, not by its images."""
    return bool(counts[V_MATCH, b] < support_ratio * (counts[V_MISS, b] + counts[V_STRONG, b]))


@njit
def _frame_end(
    b: int, direction: int, solid: npt.NDArray[np.bool_], refuted: npt.NDArray[np.bool_], frame_bins: int
) -> int:
    """Widen a run's end `b` to an opaque post or frame on the line within `frame_bins`."""
    for k in range(1, frame_bins + 1):
        bb = b + direction * k
        if bb < 0 or bb >= solid.shape[0] or refuted[bb]:
            return b
        if solid[bb]:
            return bb
    return b


@njit
def unjudge_seen_through(  # noqa: PLR0917 (a numba kernel)
    state: npt.NDArray[np.int8],
    counts: F32Array,
    nx: float,
    ny: float,
    rho: float,
    a_min: float,
    res: float,
    vx: float,
    vy: float,
    pnx: float,
    pny: float,
    prho: float,
    segments: FloatArray,
) -> int:
    """Unjudge the bins of a line (n·p = ρ, bins of `res` from `a_min`) that the view (vx, vy) sees
    through a pane (its line n_p·p = ρ_p, its `segments` a0..a1 along it): their state and counts
    back to 0. Returns how many."""
    ux, uy = -pny, pnx
    d0 = vx * pnx + vy * pny - prho  # the viewpoint's side of the pane's line
    hidden = 0
    for b in range(state.shape[0]):
        if state[b] == 0:
            continue
        a = a_min + (b + 0.5) * res
        bx = rho * nx - a * ny
        by = rho * ny + a * nx
        d1 = bx * pnx + by * pny - prho
        if not d0 * d1 < 0.0:
            continue
        f = d0 / (d0 - d1)
        along = (vx + f * (bx - vx)) * ux + (vy + f * (by - vy)) * uy
        for k in range(segments.shape[0]):
            if segments[k, 0] <= along <= segments[k, 1]:
                state[b] = 0
                counts[:, b] = 0.0
                hidden += 1
                break
    return hidden


def compile_kernels() -> None:
    """Run every kernel once on a tiny grid, so that none compiles inside the daemon's loop (numba
    compiles on first call; the disk cache makes later runs quick)."""
    n, w, h = 4, 4, 4
    f = np.zeros(n)
    d = np.ones(n)
    b = np.zeros(n, dtype=np.bool_)
    i32 = np.zeros(w * h, dtype=np.int32)
    f32 = np.zeros(w * h, dtype=np.float32)
    cells = np.zeros(w * h, dtype=np.bool_)
    panes = np.array([[0.0, 1.0, 0.3, -1.0, 1.0, 0.0]])
    glass_lines = np.array([[0.0, 1.0, 0.3, 0.0, -1.0]])
    glass_state = np.zeros((1, 20), dtype=np.int8)
    grid = (0.0, 0.0, 0.15, w, h)
    owner = np.full(n, -1, dtype=np.int32)
    pane_t = np.full(n, np.inf)
    vote_mirrors(
        0.1, 0.1, d, d, d, f, 1, 0, i32, 1, i32, f32, f32, f32, i32, True, 1.0, *grid,
        d[:2], d[:2], -1.0, 0.1, 0.1, 0.1, np.zeros((2, 20), np.float32), np.zeros((4, 2)), 0,
    )  # fmt: skip
    verify_line(
        0.1, 0.1, d, d, d, f, 0.0, 1.0, 0.3, -1.0, i32, 1, i32, f32, f32, f32, i32, True, 1.0, *grid,
        0.1, 0.1, 0.1, 5.0, 5.0, pane_t, owner, glass_lines, glass_state, b, b, 1, True, owner.copy(),
        np.zeros((N_VERDICTS, 20), np.float32), cells, np.zeros(6), cells, np.zeros(w * h, np.uint64),
    )  # fmt: skip
    explain_beams(
        0.1, 0.1, d, d, d, f, panes, i32, 1, i32, f32, f32, f32, i32, True, 1.0, *grid,
        0.1, 0.1, 0.1, b, np.empty(n), np.empty(n, dtype=np.int32), np.zeros(w * h, dtype=np.uint16),
    )  # fmt: skip
    add_echoes(
        0.1, 0.1, d, d, f, f, b, pane_t, *grid, i32, i32.copy(), f32, f32.copy(), f32.copy(), i32.copy(),
        cells, f32.copy(), f32.copy(), np.full(w * h, np.inf, dtype=np.float32), 1, i32.copy(), i32.copy(),
        np.zeros(w * h, dtype=np.uint16), np.zeros(w * h, dtype=np.uint64),
        np.zeros(w * h * SUB * SUB, dtype=np.int16), np.zeros(w * h, dtype=np.uint16), -math.inf, 1.5,
    )  # fmt: skip
    reclassify_cells(
        i32, i32.copy(), f32, f32.copy(), f32.copy(), i32.copy(), True, 1.0, panes, 1, *grid,
        0.1, 0.1, 0.1, cells.copy(), f32.copy(), f32.copy(), np.zeros(w * h, dtype=np.uint16),
        np.zeros(w * h, dtype=np.uint64), np.zeros(w * h * SUB * SUB, dtype=np.int16),
        np.zeros(w * h, dtype=np.uint16),
    )  # fmt: skip
    vote_mode(np.zeros((4, 2)), 0.1, 0.1, 0.1, 0.1, np.linspace(-0.1, 0.1, 3), np.linspace(0.0, 0.2, 3))
    cell_at(0.1, 0.1, *grid)  # called from Python too (a door's continuation): a signature of its own
    line_segments(
        np.zeros((N_VERDICTS, 20), np.float32), np.zeros(20, np.int8), False, 0.0, 1.0, 0.3, -1.0, i32, 1,
        *grid, 6.0, 0.5, 4, 60.0, 4.0, 2, 2, np.zeros(w * h, dtype=np.uint16), 0.05, np.zeros((20, 2)),
    )  # fmt: skip
    unjudge_seen_through(
        np.ones(20, np.int8), np.zeros((N_VERDICTS, 20), np.float32), 0.0, 1.0, 0.3, -1.0, 0.1, 0.0, 0.0,
        1.0, 0.0, 0.5, np.array([[-1.0, 1.0]]),
    )  # fmt: skip
