"""The SICK LMS100 as a physical model: beams, glass optics, detection, noise, RSSI.

Each beam is traced through the world. An opaque surface returns a diffuse (Lambertian) echo. A
glass pane splits the beam by Fresnel's equations for an absorbing 5 mm slab (n ≈ 1.5, unpolarised
light): its own specular echo, strong only near normal incidence; the transmitted share, which goes
on to whatever lies behind; and the reflected share, which goes on in the mirror direction and, if
it meets an opaque surface, comes back the same way: a "reflection noise" point behind the pane at
the mirror image, at range = distance to the pane + distance from the pane to that surface. Every
path's returned power is computed; the receiver reports one echo per beam (by default the first
above the detection threshold after speckle fading, as the LMS1xx's DIST1 channel does; or the
strongest), with the datasheet's range noise, a per-run bias, and random dropouts. RSSI is the
reported echo's power on a log scale.

Powers are normalised: 1.0 is what a white Lambertian target (remission 1) at 1 m returns at normal
incidence. `docs/simulation.md` gives the physics, the parameters and their reasons.
Randomness comes only from the numpy Generator passed in, so a seed reproduces every scan.
"""

from __future__ import annotations

import enum
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Annotated, Literal

import msgspec
import numpy as np
import numpy.typing as npt

from glassbot.config import Mount
from glassbot.jit import njit
from glassbot.sim.world import World
from glassbot.types import Pose2D

# The LMS100's sweep at 0.25° (sensor frame: 0 = straight ahead, counter-clockwise).
LMS100_BEAMS = 1081
LMS100_ANGLE_MIN = math.radians(-135.0)
LMS100_ANGLE_INCREMENT = math.radians(0.25)

Probability = Annotated[float, msgspec.Meta(ge=0, le=1)]
NonNegative = Annotated[float, msgspec.Meta(ge=0)]
Positive = Annotated[float, msgspec.Meta(gt=0)]


class Echo(enum.IntEnum):
    """What produced the reported echo of a beam."""

    NONE = 0  # no echo: nothing within range, too weak, or a dropout
    OPAQUE = 1  # an opaque surface, straight
    PANE = 2  # a pane's own return (specular near normal incidence, or its faint backscatter)
    TRANSMITTED = 3  # a surface seen through one or more panes (a real surface)
    PHANTOM = 4  # a path reflected by a pane: "reflection noise", a point where nothing is


class LaserParams(msgspec.Struct, frozen=True, forbid_unknown_fields=True, kw_only=True):
    """The model's parameters. Datasheet figures are fixed; the glass figures marked free are the
    ones left to tune against the raw-LRF map (docs/simulation.md)."""

    # Datasheet (LMS100-10000): 0.5–20 m, systematic error ±30 mm, statistical error 12 mm (1σ).
    max_range_m: Positive = 20.0
    min_range_m: Positive = 0.5
    range_sigma_m: NonNegative = 0.012
    bias_max_m: NonNegative = 0.030
    # Under min_range_m the unit still reports an echo, outside its specification: more noise.
    near_sigma_factor: Annotated[float, msgspec.Meta(ge=1)] = 2.0
    # Telegram values under 16 mm are reserved codes, not ranges.
    min_reported_m: NonNegative = 0.016
    # Datasheet: 18 m scanning range at 10 % remission; read as detected in `reference_detection` of beams.
    reference_remission: Positive = 0.10
    reference_range_m: Positive = 18.0
    reference_detection: Annotated[float, msgspec.Meta(gt=0, lt=1)] = 0.9
    # Free: fading of each path's power from beam to beam, gamma-distributed with this shape and
    # mean 1. Shape 1 (exponential, fully developed speckle) makes the probability that a path
    # gives the reported echo equal to its share of the returned power; larger shapes (averaging
    # over the receiver aperture and the double pulse) make the strongest path win more surely.
    fading_shape: Annotated[int, msgspec.Meta(ge=1, le=64)] = 1
    # Which echo a beam reports when several arrive above the threshold: the first (nearest) or the
    # strongest (after fading). "first" is the device: the LMS1xx outputs its first reflected pulse in
    # DIST1 and a second one, if any, in DIST2 (LMS1xx operating instructions, 3.8.4), and the driver
    # reads DIST1. Calibrated: docs/simulation.md, "Calibration".
    echo: Literal["strongest", "first"] = "first"
    dropout_probability: Probability = 0.001
    # RSSI: 1 at the detection threshold, this many counts per decade of power, saturating at 254.
    rssi_per_decade: Positive = 50.0
    # Glass. n of soda-lime float glass in the near infrared; Fe²⁺ absorbs near 1 µm (free-ish).
    refractive_index: Annotated[float, msgspec.Meta(gt=1)] = 1.5
    absorption_per_m: NonNegative = 10.0
    # Free: angular spread (1σ) of the pane's specular lobe: beam divergence, receiver field of
    # view, pane flatness and dust; sets both how bright and how wide the normal-incidence echo is.
    specular_spread_deg: Positive = 2.0
    # Free: diffuse backscatter of the pane (dust, films), as a remission. Calibrated against the
    # raw-LRF map to 0, a clean pane (docs/simulation.md, "Calibration"): any backscatter that the
    # first-echo receiver can detect makes the pane visible at oblique incidence, which takes the raw
    # map's Eq. 2 further below the paper's band.
    glass_backscatter: NonNegative = 0.0
    # Glass interactions followed per beam (2**n paths at most).
    max_interactions: Annotated[int, msgspec.Meta(ge=1, le=6)] = 3


def fresnel_unpolarised(alpha: float, n: float) -> float:
    """Reflectance of one air→glass surface at incidence `alpha` (radians) for unpolarised light."""
    s = math.sin(alpha) / n
    ct, ci = math.sqrt(1.0 - s * s), math.cos(alpha)
    rs = ((ci - n * ct) / (ci + n * ct)) ** 2
    rp = ((ct - n * ci) / (ct + n * ci)) ** 2
    return 0.5 * (rs + rp)


@njit
def _slab(alpha: float, n: float, absorb: float, thick: float) -> tuple[float, float]:
    """Reflectance and transmittance of a parallel slab: both surfaces, incoherent multiple
    reflections and internal absorption, per polarisation, averaged (unpolarised light)."""
    s = math.sin(alpha) / n
    ct = math.sqrt(1.0 - s * s)
    ci = math.cos(alpha)
    tau = math.exp(-absorb * thick / ct)
    rs = ((ci - n * ct) / (ci + n * ct)) ** 2
    rp = ((ct - n * ci) / (ct + n * ci)) ** 2
    den_s = 1.0 - rs * rs * tau * tau
    den_p = 1.0 - rp * rp * tau * tau
    r_s = rs + (1.0 - rs) ** 2 * rs * tau * tau / den_s
    r_p = rp + (1.0 - rp) ** 2 * rp * tau * tau / den_p
    t_s = (1.0 - rs) ** 2 * tau / den_s
    t_p = (1.0 - rp) ** 2 * tau / den_p
    return 0.5 * (r_s + r_p), 0.5 * (t_s + t_p)


def slab_reflectance_transmittance(
    alpha: float, params: LaserParams, thickness: float
) -> tuple[float, float]:
    """(R, T) of a pane at incidence `alpha`; one pass."""
    r, t = _slab(alpha, params.refractive_index, params.absorption_per_m, thickness)
    return float(r), float(t)


_REFLECTED = 1
_THROUGH = 2
_MIN_FACTOR = 1e-7  # paths weaker than this (before 1/r²) cannot reach the threshold


@njit
def _trace(  # noqa: PLR0917 (a numba kernel takes its arrays positionally)
    ox: float,
    oy: float,
    angles: npt.NDArray[np.float64],
    ax: npt.NDArray[np.float64],
    ay: npt.NDArray[np.float64],
    bx: npt.NDArray[np.float64],
    by: npt.NDArray[np.float64],
    glass: npt.NDArray[np.bool_],
    remission: npt.NDArray[np.float64],
    thickness: npt.NDArray[np.float64],
    n_glass: float,
    absorb: float,
    spread: float,
    gain: float,
    backscatter: float,
    max_range: float,
    max_depth: int,
    out_range: npt.NDArray[np.float64],
    out_power: npt.NDArray[np.float64],
    out_kind: npt.NDArray[np.int8],
    out_count: npt.NDArray[np.int64],
    first_glass: npt.NDArray[np.bool_],
    first_range: npt.NDArray[np.float64],
) -> None:
    """Every echo path of every beam: range (m), normalised power, and kind (an `Echo`)."""
    nseg = ax.shape[0]
    cap = out_range.shape[1]
    size = 2 * (max_depth + 2)
    s_px = np.empty(size)
    s_py = np.empty(size)
    s_dx = np.empty(size)
    s_dy = np.empty(size)
    s_path = np.empty(size)
    s_factor = np.empty(size)
    s_flags = np.empty(size, dtype=np.int64)
    s_skip = np.empty(size, dtype=np.int64)
    s_depth = np.empty(size, dtype=np.int64)
    for i in range(angles.shape[0]):
        s_px[0] = ox
        s_py[0] = oy
        s_dx[0] = math.cos(angles[i])
        s_dy[0] = math.sin(angles[i])
        s_path[0] = 0.0
        s_factor[0] = 1.0
        s_flags[0] = 0
        s_skip[0] = -1
        s_depth[0] = 0
        top = 1
        count = 0
        primary = True
        first_glass[i] = False
        first_range[i] = 0.0
        while top > 0:
            top -= 1
            px, py, dx, dy = s_px[top], s_py[top], s_dx[top], s_dy[top]
            path, factor, flags, skip, depth = (
                s_path[top],
                s_factor[top],
                s_flags[top],
                s_skip[top],
                s_depth[top],
            )
            best_t = math.inf
            best = -1
            for j in range(nseg):
                if j == skip:
                    continue
                ex = bx[j] - ax[j]
                ey = by[j] - ay[j]
                den = dx * ey - dy * ex
                if abs(den) < 1e-12:
                    continue
                wx = ax[j] - px
                wy = ay[j] - py
                t = (wx * ey - wy * ex) / den
                if t <= 1e-9 or t >= best_t:
                    continue
                s = (wx * dy - wy * dx) / den
                if s < 0.0 or s > 1.0:
                    continue
                best_t = t
                best = j
            if primary:
                primary = False
                if best >= 0:
                    first_glass[i] = glass[best]
                    first_range[i] = best_t
            if best < 0:
                continue
            r = path + best_t
            if r > max_range:
                continue
            ex = bx[best] - ax[best]
            ey = by[best] - ay[best]
            el = math.hypot(ex, ey)
            nx = -ey / el
            ny = ex / el
            dn = dx * nx + dy * ny
            cosi = min(abs(dn), 1.0)
            if not glass[best]:
                if count < cap:
                    out_range[i, count] = r
                    out_power[i, count] = factor * remission[best] * cosi / (r * r)
                    if flags & _REFLECTED:
                        out_kind[i, count] = 4
                    elif flags & _THROUGH:
                        out_kind[i, count] = 3
                    else:
                        out_kind[i, count] = 1
                    count += 1
                continue
            alpha = math.acos(cosi)
            refl, trans = _slab(alpha, n_glass, absorb, thickness[best])
            # The pane's own echo, from its front face.
            if count < cap:
                lobe = math.exp(-0.5 * (alpha / spread) ** 2)
                out_range[i, count] = r - 0.5 * thickness[best] / max(cosi, 1e-3)
                out_power[i, count] = factor * (refl * gain * lobe + backscatter * cosi) / (r * r)
                out_kind[i, count] = 4 if flags & _REFLECTED else 2
                count += 1
            if depth >= max_depth:
                continue
            hx = px + best_t * dx
            hy = py + best_t * dy
            # Transmitted: the same direction (the slab's few-mm lateral shift is neglected),
            # delayed by the optical path in the glass.
            sin_t = math.sin(alpha) / n_glass
            cos_t = math.sqrt(1.0 - sin_t * sin_t)
            extra = thickness[best] * (n_glass - math.cos(alpha - math.asin(sin_t))) / cos_t
            if factor * trans * trans > _MIN_FACTOR:
                s_px[top], s_py[top], s_dx[top], s_dy[top] = hx, hy, dx, dy
                s_path[top], s_factor[top] = r + extra, factor * trans * trans
                s_flags[top], s_skip[top], s_depth[top] = flags | _THROUGH, best, depth + 1
                top += 1
            # Reflected: the mirror direction; out and back, so the reflectance counts twice.
            if factor * refl * refl > _MIN_FACTOR:
                s_px[top], s_py[top] = hx, hy
                s_dx[top], s_dy[top] = dx - 2.0 * dn * nx, dy - 2.0 * dn * ny
                s_path[top], s_factor[top] = r, factor * refl * refl
                s_flags[top], s_skip[top], s_depth[top] = flags | _REFLECTED, best, depth + 1
                top += 1
        out_count[i] = count


def _gamma_quantile(shape: int, q: float) -> float:
    """The q-quantile of a gamma distribution of integer `shape` and mean 1 (Erlang CDF, bisection)."""

    def cdf(x: float) -> float:
        kx = shape * x
        term, total = 1.0, 1.0
        for i in range(1, shape):
            term *= kx / i
            total += term
        return 1.0 - math.exp(-kx) * total

    lo, hi = 0.0, 1.0
    while cdf(hi) < q:
        hi *= 2.0
    for _ in range(100):
        mid = 0.5 * (lo + hi)
        if cdf(mid) < q:
            lo = mid
        else:
            hi = mid
    return 0.5 * (lo + hi)


def detection_threshold(params: LaserParams) -> float:
    """The normalised power a faded echo must exceed: set so that a target of the reference
    remission at the reference range is detected in `reference_detection` of the beams."""
    mean = params.reference_remission / params.reference_range_m**2
    return mean * _gamma_quantile(params.fading_shape, 1.0 - params.reference_detection)


def specular_gain(params: LaserParams) -> float:
    """Peak specular return of a perfect mirror relative to a white Lambertian target at the same range.

    A mirror whose normals spread with σ sends its reflection into a lobe of σ' = 2σ; the receiver
    of area A at range d collects A/d² of it: A/(d² 2π(2σ)²). A white Lambertian target returns
    A/(π d²). Their ratio is 1/(8σ²).
    """
    sigma = math.radians(params.specular_spread_deg)
    return 1.0 / (8.0 * sigma * sigma)


@dataclass(frozen=True, slots=True)
class Paths:
    """Every echo path of every beam, before detection (deterministic geometry and optics)."""

    range: npt.NDArray[np.float64]  # [beam, k]
    power: npt.NDArray[np.float64]
    kind: npt.NDArray[np.int8]
    count: npt.NDArray[np.int64]  # valid paths per beam
    first_glass: npt.NDArray[np.bool_]  # the beam's first surface is a pane
    first_range: npt.NDArray[np.float64]  # distance to the first surface (0: none)


@dataclass(frozen=True, slots=True)
class ScanResult:
    """One simulated sweep, with what the ground truth knows about each beam."""

    sensor: Pose2D  # the sensor's true pose in the world
    angles: npt.NDArray[np.float64]  # sensor frame
    ranges: npt.NDArray[np.float32]  # metres, 0.0 = no echo (what the device reports)
    rssi: npt.NDArray[np.uint16]
    echo: npt.NDArray[np.int8]  # an `Echo` per beam
    true_range: npt.NDArray[np.float64]  # noise-free range of the reported path (0: none)
    hit_glass: npt.NDArray[np.bool_]  # the beam's first surface is a pane
    first_range: npt.NDArray[np.float64]  # distance to the first surface along the beam (0: none)

    def points(self) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.int8]]:
        """World x, y and echo kind of every reported echo."""
        ok = self.ranges > 0
        a = self.sensor.theta + self.angles[ok]
        r = self.ranges[ok].astype(np.float64)
        return self.sensor.x + r * np.cos(a), self.sensor.y + r * np.sin(a), self.echo[ok]

    def echo_counts(self, beams: npt.NDArray[np.bool_] | None = None) -> dict[Echo, int]:
        kinds = self.echo if beams is None else self.echo[beams]
        return {e: int(np.count_nonzero(kinds == e)) for e in Echo}


class LaserModel:
    """An LMS100 with its own per-run bias, drawing all randomness from `rng`."""

    def __init__(self, rng: np.random.Generator, params: LaserParams | None = None) -> None:
        self.params = params if params is not None else LaserParams()
        self.rng = rng
        self.bias = float(rng.uniform(-self.params.bias_max_m, self.params.bias_max_m))
        self.threshold = detection_threshold(self.params)
        self.gain = specular_gain(self.params)

    def trace(self, world: World, sensor: Pose2D, angles: npt.ArrayLike | None = None) -> Paths:
        a = lms100_angles() if angles is None else np.asarray(angles, dtype=np.float64)
        p = self.params
        n = len(a)
        cap = 2 ** (p.max_interactions + 1)
        out = Paths(
            range=np.zeros((n, cap)),
            power=np.zeros((n, cap)),
            kind=np.zeros((n, cap), dtype=np.int8),
            count=np.zeros(n, dtype=np.int64),
            first_glass=np.zeros(n, dtype=np.bool_),
            first_range=np.zeros(n),
        )
        s = world.segments
        _trace(
            sensor.x,
            sensor.y,
            np.ascontiguousarray(sensor.theta + a),
            s.ax,
            s.ay,
            s.bx,
            s.by,
            s.glass,
            s.remission,
            s.thickness,
            p.refractive_index,
            p.absorption_per_m,
            math.radians(p.specular_spread_deg),
            self.gain,
            p.glass_backscatter,
            p.max_range_m,
            p.max_interactions,
            out.range,
            out.power,
            out.kind,
            out.count,
            out.first_glass,
            out.first_range,
        )
        return out

    def scan(self, world: World, sensor: Pose2D, angles: npt.ArrayLike | None = None) -> ScanResult:
        """One sweep from the sensor's true pose; `angles` in the sensor frame (default: the LMS100's)."""
        a = lms100_angles() if angles is None else np.asarray(angles, dtype=np.float64)
        paths = self.trace(world, sensor, a)
        p = self.params
        n = len(a)
        valid = np.arange(paths.range.shape[1])[None, :] < paths.count[:, None]
        # Speckle fading, then detection; one draw per real path, so the draws are reproducible.
        faded = np.zeros_like(paths.power)
        faded[valid] = paths.power[valid] * self.rng.gamma(p.fading_shape, 1.0 / p.fading_shape, valid.sum())
        detected = faded > self.threshold
        if p.echo == "strongest":
            pick = np.argmax(np.where(detected, faded, -1.0), axis=1)
        else:
            pick = np.argmin(np.where(detected, paths.range, np.inf), axis=1)
        rows = np.arange(n)
        ok = detected[rows, pick]
        ok &= self.rng.random(n) >= p.dropout_probability
        true_range = np.where(ok, paths.range[rows, pick], 0.0)
        sigma = np.where(true_range < p.min_range_m, p.range_sigma_m * p.near_sigma_factor, p.range_sigma_m)
        measured = true_range + self.bias + sigma * self.rng.standard_normal(n)
        ok &= (measured >= p.min_reported_m) & (measured <= p.max_range_m)
        power = faded[rows, pick]
        rssi = np.zeros(n, dtype=np.uint16)
        rssi[ok] = np.clip(np.rint(1.0 + p.rssi_per_decade * np.log10(power[ok] / self.threshold)), 1, 254)
        return ScanResult(
            sensor=sensor,
            angles=a,
            ranges=np.where(ok, measured, 0.0).astype(np.float32),
            rssi=rssi,
            echo=np.where(ok, paths.kind[rows, pick], Echo.NONE).astype(np.int8),
            true_range=np.where(ok, true_range, 0.0),
            hit_glass=paths.first_glass,
            first_range=paths.first_range,
        )


def lms100_angles() -> npt.NDArray[np.float64]:
    """The 1081 beam angles of a 0.25° sweep, sensor frame."""
    return LMS100_ANGLE_MIN + np.arange(LMS100_BEAMS, dtype=np.float64) * LMS100_ANGLE_INCREMENT


def sensor_pose(robot: Pose2D, mount: Mount) -> Pose2D:
    return robot.compose(Pose2D(mount.x, mount.y, mount.theta))


class WorldScanSource:
    """A `ScanSource` for the LMS100 emulator: beams cast in the world from the robot's true pose.

    `pose` returns the robot's true pose now (the simulated robot's, not odometry's). The sweep is
    cast from one pose; in 40 ms at 0.3 m/s the robot moves 12 mm, about the noise.
    """

    def __init__(self, world: World, laser: LaserModel, pose: Callable[[], Pose2D], mount: Mount) -> None:
        self.world = world
        self.laser = laser
        self._pose = pose
        self.mount = mount
        self.last: ScanResult | None = None  # the last sweep, with its ground truth (for logs, pictures)

    def scan(
        self, t: float, angle_min: float, angle_increment: float, count: int
    ) -> tuple[npt.NDArray[np.float32], npt.NDArray[np.uint16]]:
        angles = angle_min + np.arange(count, dtype=np.float64) * angle_increment
        result = self.laser.scan(self.world, sensor_pose(self._pose(), self.mount), angles)
        self.last = result
        return result.ranges, result.rssi
