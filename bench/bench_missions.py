"""Missions: `glassbot demo` over worlds and seeds, the outcome of each and how many reached the goal.

Issue 12's mission target is every built-in world's destination reached with 0 collisions, seeds 0-4;
issue 13's adds `--odometry 0.02 0.05 0.02` in corridor and env1 with the final pose error. The
worlds in `bench/worlds/` were written after the mapper, to try it on buildings it was not made on
(docs/glass.md, "Worlds it was not built on"). A benchmark, not a test: it measures and prints.

    .venv/bin/python bench/bench_missions.py [--worlds env1 bench/worlds/vestibule.yaml ...]
        [--seeds 0 1 2 3 4] [--jobs 2] [--odometry 0.02 0.05 0.02] [--timeout 300] [--out DIR --record]

The simulator runs in real time, so each mission takes its own duration (30-150 s); `--jobs` missions
run at once (each takes most of a core: more than the cores there are slows the loops and changes the
outcomes). Default worlds: the built-in ones. With `--record` each mission's recording (MCAP, for
`glassbot replay`) lies beside its map, so a failure can be looked into afterwards.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))


def mission(
    world: str, seed: int, odometry: list[str], timeout: float, out: Path, *, record: bool
) -> dict[str, Any]:
    name = Path(world).stem
    cmd = [sys.executable, "-m", "glassbot", "demo", "--world", world, "--seed", str(seed), "--json"]
    cmd += ["--out", str(out / f"{name}_{seed}"), "--timeout", str(timeout)]
    if odometry:
        cmd += ["--odometry", *odometry]
    if record:
        cmd += ["--record", str(out / f"{name}_{seed}" / "mission.mcap")]
    try:
        proc = subprocess.run(
            cmd, capture_output=True, text=True, cwd=ROOT, timeout=timeout + 120, check=False
        )
    except subprocess.TimeoutExpired:  # the demo hung past its own mission timeout: one row, not the run
        return {"result": "error", "reason": "demo hung", "world": name, "seed": seed}
    try:
        summary: dict[str, Any] = json.loads(proc.stdout)
    except json.JSONDecodeError:
        tail = proc.stderr.strip().splitlines()[-1:] or ["no output"]
        summary = {"result": "error", "reason": f"exit {proc.returncode}: {tail[0][:120]}"}
    summary["world"], summary["seed"] = name, seed
    return summary


def main() -> None:
    from glassbot.sim.world import builtin_names

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--worlds", nargs="*", default=None, help="built-in names or world files")
    ap.add_argument("--seeds", nargs="*", type=int, default=[0, 1, 2, 3, 4])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--odometry", nargs=3, default=[], metavar=("TRANS", "ROT", "DRIFT"))
    ap.add_argument("--timeout", type=float, default=300.0, help="mission timeout, seconds")
    ap.add_argument("--out", type=Path, default=None, help="where the maps go (default: a temporary folder)")
    ap.add_argument("--record", action="store_true", help="record each mission beside its map (needs --out)")
    args = ap.parse_args()
    if args.record and args.out is None:
        ap.error("--record keeps the recordings in --out DIR: give one")
    worlds = args.worlds or builtin_names()
    jobs = [(w, s) for w in worlds for s in args.seeds]
    with tempfile.TemporaryDirectory() as tmp:
        out = args.out or Path(tmp)
        with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
            results = list(
                pool.map(
                    lambda j: mission(j[0], j[1], args.odometry, args.timeout, out, record=args.record), jobs
                )
            )
    head = ("world", "seed", "result", "reason", "coll", "s", "replans", "pose m", "deg")
    print("{:16} {:>4}  {:10} {:18} {:>4} {:>5} {:>7} {:>7} {:>5}".format(*head))
    for r in results:
        pose = r.get("pose_error_m")
        heading = r.get("heading_error_deg")
        print(
            f"{r['world']:16} {r['seed']:>4}  {r['result']:10} {r.get('reason') or '-'!s:18} "
            f"{r.get('collisions', '-'):>4} {r.get('duration_s', 0):5.0f} {r.get('replans', '-'):>7} "
            f"{'-' if pose is None else f'{pose:.3f}':>7} {'-' if heading is None else f'{heading:.1f}':>5}"
        )
    ok = sum(r["result"] == "succeeded" and r.get("collisions") == 0 for r in results)
    collisions = sum(int(r.get("collisions") or 0) for r in results)
    print(f"reached the goal with 0 collisions: {ok} of {len(results)}; collisions in all: {collisions}")


if __name__ == "__main__":
    main()
