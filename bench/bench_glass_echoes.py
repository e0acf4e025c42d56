"""What the simulated LMS100 reports for the beams that meet glass, along the paper's drives.

For env1–env3 and both driving methods of section 6.2.1 (one scan per pose at 25 Hz), the beams
whose first surface is a pane are split by what they reported: the pane itself, a surface through
the glass, a phantom (reflection noise), or nothing; once over all such beams and once over those
the mapper keeps (range within D_min..D_max, 0.5–20 m). Then by angle of incidence for env1,
method 1. Both echo selections of the model are shown (the default first).

Run: .venv/bin/python bench/bench_glass_echoes.py
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from glassbot.config import Mount
from glassbot.sim.laser import Echo, LaserModel, LaserParams, ScanResult, sensor_pose
from glassbot.sim.world import World

KINDS = (Echo.PANE, Echo.TRANSMITTED, Echo.PHANTOM, Echo.NONE)
BANDS = (0, 10, 30, 60, 70, 80, 90)


def incidence_deg(world: World, scan: ScanResult) -> npt.NDArray[np.float64]:
    """Angle between each beam and the normal of the pane it meets first (NaN: not a pane)."""
    s = world.segments
    a = scan.sensor.theta + scan.angles
    hx = scan.sensor.x + scan.first_range * np.cos(a)
    hy = scan.sensor.y + scan.first_range * np.sin(a)
    panes = np.where(s.glass)[0]
    dx, dy = s.bx[panes] - s.ax[panes], s.by[panes] - s.ay[panes]
    t = np.clip(((hx[:, None] - s.ax[panes]) * dx + (hy[:, None] - s.ay[panes]) * dy) / (dx**2 + dy**2), 0, 1)
    d = np.hypot(hx[:, None] - s.ax[panes] - t * dx, hy[:, None] - s.ay[panes] - t * dy)
    k = np.argmin(d, axis=1)
    nx, ny = -dy[k] / np.hypot(dx[k], dy[k]), dx[k] / np.hypot(dx[k], dy[k])
    cosi = np.abs(np.cos(a) * nx + np.sin(a) * ny)
    out = np.degrees(np.arccos(np.clip(cosi, 0.0, 1.0)))
    return np.where(scan.hit_glass, out, np.nan)


def run(
    world: World, drive: str, params: LaserParams, seed: int = 1
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    model = LaserModel(np.random.default_rng(seed), params)
    every = np.zeros(len(KINDS))
    kept = np.zeros(len(KINDS))
    bands = np.zeros((len(BANDS) - 1, len(KINDS)))
    for pose in world.trajectory(drive).poses():
        scan = model.scan(world, sensor_pose(pose, Mount()))
        g = scan.hit_glass
        keep = g & (scan.ranges >= 0.5) & (scan.ranges <= 20.0)
        inc = incidence_deg(world, scan)
        for j, kind in enumerate(KINDS):
            is_kind = scan.echo == kind
            every[j] += np.count_nonzero(g & is_kind)
            kept[j] += np.count_nonzero(keep & is_kind)
            for b in range(len(BANDS) - 1):
                band = g & (inc >= BANDS[b]) & (inc < BANDS[b + 1])
                bands[b, j] += np.count_nonzero(band & is_kind)
    return every, kept, bands


def shares(counts: np.ndarray) -> str:
    total = counts.sum()
    return " ".join(f"{100 * c / max(total, 1):6.1f}" for c in counts) + f"  ({int(total)} beams)"


def main() -> None:
    header = " ".join(f"{k.name.lower()[:6]:>6}" for k in KINDS)
    default = LaserParams().echo
    for echo in (default, *(e for e in ("first", "strongest") if e != default)):
        params = LaserParams(echo=echo)
        print(f"\necho selection: {echo}   shares in % of the beams whose first surface is glass")
        print(f"{'world':<6} {'drive':<8} {'which beams':<16} {header}")
        detail = None
        for name in ("env1", "env2", "env3"):
            world = World.builtin(name)
            for drive in ("method1", "method2"):
                every, kept, bands = run(world, drive, params)
                print(f"{name:<6} {drive:<8} {'all':<16} {shares(every)}")
                print(f"{'':<6} {'':<8} {'0.5 m..20 m':<16} {shares(kept)}")
                if name == "env1" and drive == "method1":
                    detail = bands
        assert detail is not None
        print(f"env1 method1 by angle of incidence: {header}")
        for b in range(len(BANDS) - 1):
            print(f"  {BANDS[b]:2d}°–{BANDS[b + 1]:2d}°{'':<24} {shares(detail[b])}")


if __name__ == "__main__":
    main()
