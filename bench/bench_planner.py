"""Benchmark: the full replan, in both modes, against a plain C BFS.

Paper mode: policy + inflate + wavefront + descent + prune. Cost mode (the default): policy + cell
costs + least costs + descent + pruning + centring.

    .venv/bin/python bench/bench_planner.py [--quick] [--blocks]

Maps are deterministic floor plans at 15 cm cells: the paper's 27 × 24-cell room, and buildings of
333 × 333 (50 m), 1000 × 1000 (150 m) and 2000 × 2000 (300 m) cells with corridors, rooms behind
2-cell walls, 1 m doors, glass fronts (CANDIDATE cells, blocked by the default policy) and furniture.
The goal is the reachable cell nearest the top-right corner; the start is the cell farthest from it
(the longest descent and pruning).

In the same run, on the same inflated grid and goal, `bench/bfs.c` (compiled here with `cc -O2`) runs a
textbook 4-connected BFS with int32 costs and times itself around the search only; its costs are
checked equal to ours. scipy.sparse.csgraph (unweighted Dijkstra from the goal, graph built outside
the timing) runs when scipy is installed; it is not a glassbot dependency. By default the contenders
run round-robin (one call of each per repeat: machine load and each other's cache traffic hit all
alike, as in the daemon, where the mapper runs between replans); ``--blocks`` runs each one's repeats
back to back instead, with warm caches.

Columns are medians over the repeats (p90 for the full plan as well), in milliseconds:
  reached    cells the wavefront reaches;  path/wp: grid path cells / waypoints after pruning
  inflate    policy + inflation as plan() runs them (`blocked_cells`, padded `inflate`)
  wavefront() `wavefront(inflated, goal)`, the public call (it pads its input: one extra copy)
  wf padded  the same kernel on the padded grid, as plan() runs it
  desc+prune descent and pruning as plan() runs them (padded arrays)
  plan       `plan(classes, start, goal)`: everything, including checks and the Plan object
  C BFS      bench/bfs.c `bfs`, the textbook BFS;  wf/C and plan/C: wavefront() and plan() over it
  C padded   bench/bfs.c `bfs_padded`: the planner's own layout and sentinel trick, written in C

Cost mode, in the same run and round-robin with the rest:
  costs      policy + cell costs as plan() runs them (`blocked_cells`, `inflation_costs_padded`)
  least costs `least_costs_padded(costs, goal)`, the 8-connected least-cost search
  plan       `plan(classes, start, goal)` in the cost mode, everything
  C BFS lethal  bench/bfs.c `bfs` over the cost mode's lethal cells (the grid it searches);
             least/C and plan/C over it
"""

from __future__ import annotations

import argparse
import ctypes
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from glassbot.config import PlannerConfig, RobotConfig
from glassbot.mapper.grid import CellClass, GridSpec
from glassbot.planner import LETHAL, blocked_cells, inflate, inflation_radius_cells, plan, wavefront
from glassbot.planner.costs import cost_table, inflation_costs_padded
from glassbot.planner.descend import descend_padded
from glassbot.planner.dijkstra import least_costs_padded
from glassbot.planner.inflate import inflate_padded
from glassbot.planner.prune import prune_padded
from glassbot.planner.wavefront import wavefront_padded

RES = 0.15
FREE, OBST, CAND = CellClass.FREE, CellClass.OBSTACLE, CellClass.CANDIDATE
WALL = 2  # cells (0.30 m)
DOOR = 7  # cells (1.05 m)
CORRIDOR = 14  # cells (2.1 m)
PITCH = 160  # corridor to corridor (24 m)


def paper_room() -> np.ndarray:
    """The paper's 27 × 24-cell room: walls, a glass partition with an opening, two pillars."""
    c = np.full((24, 27), FREE, dtype=np.int8)
    c[[0, -1], :] = OBST
    c[:, [0, -1]] = OBST
    c[12, 1:17] = CAND  # glass, open on the right
    c[5:7, 8:10] = OBST
    c[17:19, 18:20] = OBST
    return c


def _room_row(
    c: np.ndarray, rng: np.random.Generator, rows: tuple[int, int], cols: tuple[int, int], door_row: int
) -> None:
    """Rooms side by side in rows [r0, r1), cols [c0, c1); doors in the wall at `door_row`."""
    (r0, r1), (c0, c1) = rows, cols
    x = c0
    while x < c1 - 20:
        width = int(rng.integers(27, 54))
        x1 = min(x + width, c1)
        c[r0:r1, x1 - WALL : x1] = OBST  # partition to the next room
        lo, hi = x + WALL + 2, x1 - WALL - DOOR - 2
        if hi > lo:
            d = int(rng.integers(lo, hi))
            if rng.random() < 0.3:  # a glass front towards the corridor
                c[door_row : door_row + WALL, x:x1] = CAND
            c[door_row : door_row + WALL, d : d + DOOR] = FREE
            if rng.random() < 0.25:  # a door to the next room as well
                dr = int(rng.integers(r0 + 3, max(r0 + 4, r1 - DOOR - 3)))
                c[dr : dr + DOOR, x1 - WALL : x1] = FREE
        for _ in range(int(rng.integers(0, 4))):  # furniture, clear of the walls
            fh, fw = int(rng.integers(3, 10)), int(rng.integers(3, 10))
            fr0, fr1 = r0 + WALL + 6, r1 - WALL - 6 - fh
            fc0, fc1 = x + WALL + 6, x1 - WALL - 6 - fw
            if fr1 > fr0 and fc1 > fc0:
                fr, fc = int(rng.integers(fr0, fr1)), int(rng.integers(fc0, fc1))
                c[fr : fr + fh, fc : fc + fw] = OBST
        x = x1


def building(n: int, seed: int = 7) -> np.ndarray:
    """An n × n floor: a lattice of corridors, between them two rows of rooms back to back."""
    rng = np.random.default_rng(seed)
    c = np.full((n, n), FREE, dtype=np.int8)
    starts = list(range(20, n, PITCH))
    for s in starts:  # blocks between corridor s and the next
        top = s + CORRIDOR
        bottom = min(s + PITCH, n)
        if bottom - top < 30:
            continue
        mid = (top + bottom) // 2
        c[top : top + WALL, :] = OBST
        c[bottom - WALL : bottom, :] = OBST
        c[mid : mid + WALL, :] = OBST
        for cs in starts:  # vertical corridors cut through the blocks
            left, right = cs + CORRIDOR, min(cs + PITCH, n)
            if right - left < 30:
                continue
            c[top:bottom, left - CORRIDOR : left] = FREE
            c[top:bottom, left : left + WALL] = OBST
            c[top:bottom, right - WALL : right] = OBST
            _room_row(c, rng, (top + WALL, mid), (left + WALL, right - WALL), top)
            _room_row(c, rng, (mid + WALL, bottom - WALL), (left + WALL, right - WALL), bottom - WALL)
    c[[0, 1, -2, -1], :] = OBST
    c[:, [0, 1, -2, -1]] = OBST
    return c


def endpoints(
    classes: np.ndarray, cfg: PlannerConfig, seed: tuple[int, int]
) -> tuple[tuple[int, int], tuple[int, int]]:
    """Goal: the cell connected to `seed` nearest the top-right corner; start: the one farthest from it."""
    blocked = inflate(blocked_cells(classes, cfg), inflation_radius_cells(cfg, RobotConfig(), RES))
    h, w = classes.shape
    reach = np.argwhere(wavefront(blocked, seed) >= 0)
    goal = tuple(int(v) for v in reach[np.argmin((reach[:, 0] - h) ** 2 + (reach[:, 1] - w) ** 2)])
    costs = wavefront(blocked, goal)
    start = tuple(int(v) for v in np.unravel_index(int(np.argmax(costs)), costs.shape))
    return (start[0], start[1]), (goal[0], goal[1])


def wall(fn: Callable[[], object]) -> Callable[[], float]:
    """`fn` as a contender: a call that returns its own wall time in ms."""

    def run() -> float:
        t0 = time.perf_counter_ns()
        fn()
        return (time.perf_counter_ns() - t0) / 1e6

    return run


def race(
    contenders: dict[str, Callable[[], float]], repeats: int, blocks: bool = False
) -> dict[str, list[float]]:
    """Round-robin: each repeat runs every contender once, so machine load and the cache traffic of
    the others hit all alike. ``blocks``: each contender's repeats back to back instead (warm caches)."""
    times: dict[str, list[float]] = {name: [] for name in contenders}
    if blocks:
        for name, run in contenders.items():
            times[name] = [run() for _ in range(repeats)]
        return times
    for _ in range(repeats):
        for name, run in contenders.items():
            times[name].append(run())
    return times


def compile_c(tmp: Path) -> ctypes.CDLL | None:
    cc = shutil.which("cc")
    if cc is None:
        return None
    lib = tmp / "libbfs.so"
    src = Path(__file__).with_name("bfs.c")
    subprocess.run([cc, "-O2", "-shared", "-fPIC", "-o", str(lib), str(src)], check=True)
    dll = ctypes.CDLL(str(lib))
    i32p = np.ctypeslib.ndpointer(dtype=np.int32, flags="C_CONTIGUOUS")
    u8p = np.ctypeslib.ndpointer(dtype=np.uint8, flags="C_CONTIGUOUS")
    i32 = ctypes.c_int32
    dll.bfs.argtypes = [u8p, i32, i32, i32, i32, i32p, i32p, i32p]
    dll.bfs.restype = ctypes.c_int64
    dll.bfs_padded.argtypes = [u8p, i32, i32, i32, i32p, i32p]
    dll.bfs_padded.restype = ctypes.c_int64
    return dll


def c_bfs(
    dll: ctypes.CDLL, blocked: np.ndarray, goal: tuple[int, int]
) -> tuple[Callable[[], float], np.ndarray]:
    """The textbook C BFS over the (H, W) grid: a contender returning its own time, and its costs."""
    h, w = blocked.shape
    grid = np.ascontiguousarray(blocked, dtype=np.uint8)
    cost = np.empty((h, w), dtype=np.int32)
    qr = np.empty(h * w, dtype=np.int32)
    qc = np.empty(h * w, dtype=np.int32)
    return (lambda: dll.bfs(grid, h, w, goal[0], goal[1], cost, qr, qc) / 1e6), cost


def c_bfs_padded(
    dll: ctypes.CDLL, padded: np.ndarray, goal: tuple[int, int]
) -> tuple[Callable[[], float], np.ndarray]:
    """The C BFS in the planner's padded layout: a contender, and its (unpadded view of) costs."""
    hp, wp = padded.shape
    grid = np.ascontiguousarray(padded, dtype=np.uint8)
    cost = np.empty((hp, wp), dtype=np.int32)
    queue = np.empty(hp * wp, dtype=np.int32)
    g = (goal[0] + 1) * wp + goal[1] + 1
    return (lambda: dll.bfs_padded(grid, hp, wp, g, cost, queue) / 1e6), cost[1:-1, 1:-1]


def scipy_bfs(blocked: np.ndarray, goal: tuple[int, int]) -> tuple[Callable[[], float], np.ndarray] | None:
    """scipy.sparse.csgraph's unweighted Dijkstra from the goal (graph built here, outside the timing)."""
    try:
        from scipy.sparse import coo_matrix
        from scipy.sparse.csgraph import dijkstra
    except ImportError:
        return None
    h, w = blocked.shape
    idx = np.arange(h * w).reshape(h, w)
    free = ~blocked
    right = free[:, :-1] & free[:, 1:]
    down = free[:-1, :] & free[1:, :]
    src = np.concatenate((idx[:, :-1][right], idx[:-1, :][down]))
    dst = np.concatenate((idx[:, 1:][right], idx[1:, :][down]))
    graph = coo_matrix((np.ones(src.size), (src, dst)), shape=(h * w, h * w)).tocsr()
    g = int(idx[goal])
    d = dijkstra(graph, directed=False, indices=g, unweighted=True).reshape(h, w)
    costs = np.where(np.isfinite(d), d, -1).astype(np.int32)
    return wall(lambda: dijkstra(graph, directed=False, indices=g, unweighted=True)), costs


def main() -> int:
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--quick", action="store_true", help="fewer repeats")
    parser.add_argument(
        "--blocks", action="store_true", help="run each contender's repeats back to back (warm caches)"
    )
    args = parser.parse_args()
    q = 5 if args.quick else 1
    cfg = PlannerConfig(mode="paper")
    cost_cfg = PlannerConfig()  # the default: cost mode
    robot = RobotConfig()
    radius = inflation_radius_cells(cfg, robot, RES)
    table, reach = cost_table(cost_cfg, robot, RES)
    corridor = (20 + CORRIDOR // 2, 20 + CORRIDOR // 2)  # the first corridor crossing
    cases = [
        ("27 x 24 (paper)", paper_room(), (3, 3), 3000 // q),
        ("333 x 333 (50 m)", building(333), corridor, 300 // q),
        ("1000 x 1000", building(1000), corridor, 40 // q),
        ("2000 x 2000", building(2000), corridor, 15 // q),
    ]
    with tempfile.TemporaryDirectory() as tmpdir:
        dll = compile_c(Path(tmpdir))
        rows = []
        cost_rows = []
        notes = []
        for name, classes, seed, reps in cases:
            grid = GridSpec(RES, classes.shape[1], classes.shape[0])
            start, goal = endpoints(classes, cfg, seed)
            sxy, gxy = grid.cell_to_world(*start), grid.cell_to_world(*goal)
            blocked = inflate(blocked_cells(classes, cfg), radius)
            # Warm up every kernel (numba compiles or loads its cache on the first call).
            p = plan(classes, sxy, gxy, grid=grid, config=cfg)
            pc = plan(classes, sxy, gxy, grid=grid, config=cost_cfg)
            costs = wavefront(blocked, goal)
            padded = inflate_padded(blocked_cells(classes, cfg), radius)
            costs_padded = wavefront_padded(padded, goal)
            surface = inflation_costs_padded(blocked_cells(classes, cost_cfg), table, reach)
            least = least_costs_padded(surface, goal)
            lethal = np.ascontiguousarray(surface[1:-1, 1:-1] >= LETHAL)
            contenders = {
                "inflate": wall(lambda c=classes: inflate_padded(blocked_cells(c, cfg), radius)),
                "wave": wall(lambda b=blocked, g=goal: wavefront(b, g)),
                "wavep": wall(lambda b=padded, g=goal: wavefront_padded(b, g)),
                "desc": wall(
                    lambda c=costs_padded, s=start, b=padded: prune_padded(descend_padded(c, s, b), b)
                ),
                "plan": wall(lambda c=classes, s=sxy, g=gxy, gr=grid: plan(c, s, g, grid=gr, config=cfg)),
                "costs": wall(
                    lambda c=classes: inflation_costs_padded(blocked_cells(c, cost_cfg), table, reach)
                ),
                "least": wall(lambda sf=surface, g=goal: least_costs_padded(sf, g)),
                "cplan": wall(
                    lambda c=classes, s=sxy, g=gxy, gr=grid: plan(c, s, g, grid=gr, config=cost_cfg)
                ),
            }
            others = []
            if dll is not None:
                contenders["c"], c_costs = c_bfs(dll, blocked, goal)
                contenders["cp"], cp_costs = c_bfs_padded(dll, padded, goal)
                contenders["cl"], _ = c_bfs(dll, lethal, goal)  # the same C BFS over the lethal grid
                others += [c_costs, cp_costs]
            t = race(contenders, reps, blocks=args.blocks)
            for other in others:
                if not np.array_equal(other, costs):
                    print(f"{name}: C BFS and wavefront DISAGREE", file=sys.stderr)
                    return 1
            t_infl, t_wave, t_wavep, t_desc, t_plan = (
                t[k] for k in ("inflate", "wave", "wavep", "desc", "plan")
            )
            t_c, t_cp, t_cl = t.get("c", []), t.get("cp", []), t.get("cl", [])
            sp = scipy_bfs(blocked, goal)
            t_sp: list[float] = []
            if sp is not None:
                if not np.array_equal(sp[1], costs):
                    print(f"{name}: scipy and wavefront DISAGREE", file=sys.stderr)
                    return 1
                t_sp = race({"scipy": sp[0]}, max(1, reps // 10))["scipy"]
            med = statistics.median
            c_med = med(t_c) if t_c else float("nan")
            cp_med = med(t_cp) if t_cp else float("nan")
            cl_med = med(t_cl) if t_cl else float("nan")
            rows.append(
                (
                    name,
                    f"{int((costs >= 0).sum()):>9,}",
                    f"{len(p.cells):>5}/{len(p.waypoints):<3}",
                    f"{med(t_infl):8.3f}",
                    f"{med(t_wave):11.3f}",
                    f"{med(t_wavep):9.3f}",
                    f"{med(t_desc):10.3f}",
                    f"{med(t_plan):8.3f} / {np.percentile(t_plan, 90):8.3f}",
                    f"{c_med:8.3f}",
                    f"{cp_med:8.3f}",
                    f"{med(t_wave) / c_med:5.2f}",
                    f"{med(t_plan) / c_med:5.2f}",
                    f"{med(t_sp):9.3f}" if t_sp else "        -",
                )
            )
            t_costs, t_least, t_cplan = t["costs"], t["least"], t["cplan"]
            cost_rows.append(
                (
                    name,
                    f"{int((least >= 0).sum()):>9,}",
                    f"{len(pc.cells):>5}/{len(pc.waypoints):<3}",
                    f"{med(t_costs):8.3f}",
                    f"{med(t_least):11.3f}",
                    f"{med(t_cplan):8.3f} / {np.percentile(t_cplan, 90):8.3f}",
                    f"{cl_med:8.3f}",
                    f"{med(t_least) / cl_med:7.2f}",
                    f"{med(t_cplan) / cl_med:6.2f}",
                )
            )
        if dll is None:
            notes.append("no `cc` on PATH: C BFS skipped")
        try:
            import scipy  # noqa: F401
        except ImportError:
            notes.append(
                "scipy not installed: scipy.sparse.csgraph skipped (it is not a glassbot dependency)"
            )
    header = (
        "grid",
        "reached",
        "path/wp",
        " inflate",
        "wavefront()",
        "wf padded",
        "desc+prune",
        "plan med / p90     ",
        "   C BFS",
        "C padded",
        "wf/C",
        "plan/C",
        "scipy dij",
    )
    cost_header = (
        "grid",
        "reached",
        "path/wp",
        "   costs",
        "least costs",
        "plan med / p90     ",
        "C BFS lethal",
        "least/C",
        "plan/C",
    )
    mode = "each contender's repeats back to back" if args.blocks else "contenders round-robin"
    print(
        f"planner replan, ms (median; plan also p90); {mode}; numba {_numba_version()}, {os.cpu_count()} CPUs"
    )
    _table("paper mode (Algorithm 3)", header, rows)
    _table("cost mode (the default), the C BFS over its lethal grid", cost_header, cost_rows)
    for n in notes:
        print(f"note: {n}")
    return 0


def _table(title: str, header: tuple[str, ...], rows: list[tuple[str, ...]]) -> None:
    widths = [max(len(h), *(len(r[i]) for r in rows)) for i, h in enumerate(header)]
    print(title)
    print("  ".join(h.ljust(w) for h, w in zip(header, widths, strict=True)))
    for r in rows:
        print("  ".join(v.ljust(w) for v, w in zip(r, widths, strict=True)))


def _numba_version() -> str:
    import numba

    return str(numba.__version__)


if __name__ == "__main__":
    sys.exit(main())
