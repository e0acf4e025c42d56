"""Saving a map as the daemon does (`write_map`): one consistent set of PGM + YAML + NPZ whatever
kills the savers, saves serialised, leftovers of killed saves removed, files that follow the umask."""

from __future__ import annotations

import os
import random
import subprocess
import sys
import threading
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import pytest

from glassbot.daemon import write_map
from glassbot.mapper.grid import CellClass, GridSpec
from glassbot.mapper.mapfile import MapFileError, load_layers, load_ros_map
from glassbot.mapper.mapset import load_map
from glassbot.types import Pose2D

GRID = GridSpec(0.1, 200, 200)
DIGITS = 16  # a save's stamp, in base 4, in the first cells of the class layer


def stamped(stamp: int) -> np.ndarray:
    """A class layer that carries `stamp` through the PGM (four classes = base-4 digits)."""
    classes = np.full(GRID.shape, int(CellClass.FREE), dtype=np.int8)
    for k in range(DIGITS):
        classes[0, k] = (stamp >> (2 * k)) & 3
    return classes


def stamp_of(classes: np.ndarray) -> int:
    return sum(int(classes[0, k]) << (2 * k) for k in range(DIGITS))


def save(target: Path, stamp: int) -> list[Path]:
    return write_map(target, GRID, stamped(stamp), {"stamp": np.full(GRID.shape, stamp)}, True)


def saved_stamps(target: Path) -> tuple[int, int]:
    """The save the PGM came from and the one the .npz came from (the loaders any user has)."""
    classes, _ = load_ros_map(target.with_suffix(".yaml"))
    _, layers = load_layers(target.with_suffix(".npz"))
    return stamp_of(classes), int(layers["stamp"][0, 0])


# A saver that never stops: its saves carry worker * 10**6 + i; it reports each one and its duration.
SAVER = """
import sys, time
import numpy as np
from pathlib import Path
from tests.test_mapper_saves import GRID, stamped
from glassbot.daemon import write_map

target, worker = Path(sys.argv[1]), int(sys.argv[2])
# Incompressible, so that writing the .npz takes a while, like a real map's counters.
noise = np.random.default_rng(worker).integers(0, 2**62, GRID.shape, dtype=np.int64)
i = 0
while True:
    i += 1
    stamp = worker * 10**6 + i
    t0 = time.monotonic()
    write_map(target, GRID, stamped(stamp), {"stamp": np.full(GRID.shape, stamp), "noise": noise}, True)
    print(time.monotonic() - t0, flush=True)
"""


def spawn_saver(target: Path, worker: int) -> subprocess.Popen[str]:
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).parent.parent)}
    return subprocess.Popen(
        [sys.executable, "-c", SAVER, str(target), str(worker)],
        stdout=subprocess.PIPE,
        text=True,
        env=env,
    )


def kill_during_a_save(savers: list[subprocess.Popen[str]], rng: random.Random) -> None:
    """SIGKILL every saver at a random moment of a save, once each has finished one."""
    durations = []
    for p in savers:
        assert p.stdout is not None
        line = p.stdout.readline()
        assert line, "a saver died before its first save"
        durations.append(float(line))
    # A random point within the next save (not a wait for a condition: the moment is the test).
    threading.Event().wait(rng.uniform(0.0, max(durations)))
    for p in savers:
        p.kill()
    for p in savers:
        p.wait(timeout=30)
        assert p.stdout is not None
        p.stdout.close()


@pytest.mark.parametrize(("savers", "rounds"), [(1, 6), (3, 5)])
def test_a_save_killed_at_any_moment_leaves_one_consistent_map(
    tmp_path: Path, savers: int, rounds: int
) -> None:
    target = tmp_path / "map"
    save(target, 0)
    rng = random.Random(savers)
    for _ in range(rounds):
        procs = [spawn_saver(target, w + 1) for w in range(savers)]
        try:
            kill_during_a_save(procs, rng)
        finally:
            for p in procs:
                if p.poll() is None:
                    p.kill()
                    p.wait(timeout=30)
        pgm_stamp, npz_stamp = saved_stamps(target)
        assert pgm_stamp == npz_stamp, "the PGM and the .npz come from different saves"
        # Every saver finished one save before it was killed, so the round left a saver's map, never
        # the first (whether a second save got done before the kill is the machine's timing).
        assert pgm_stamp != 0, "the savers did not replace the map"
    # The next save removes what the killed ones left; nothing piles up.
    save(target, 1)
    assert saved_stamps(target) == (1, 1)
    leftovers = [p.name for p in tmp_path.iterdir() if p.name.endswith(".tmp")]
    assert leftovers == []
    assert len(list(tmp_path.iterdir())) <= 7  # 3 files, the lock, the current link, one generation


def test_saves_from_threads_are_serialised(tmp_path: Path) -> None:
    target = tmp_path / "map"
    errors: list[BaseException] = []

    def saver(worker: int) -> None:
        try:
            for i in range(4):
                save(target, worker * 100 + i)
        except BaseException as err:  # reported below, in the test's thread
            errors.append(err)

    threads = [threading.Thread(target=saver, args=(w,)) for w in range(1, 4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=60)
    assert not errors
    pgm_stamp, npz_stamp = saved_stamps(target)
    assert pgm_stamp == npz_stamp and pgm_stamp % 100 == 3  # some worker's last save, whole


@pytest.fixture
def umask_027() -> Iterator[None]:
    old = os.umask(0o027)
    try:
        yield
    finally:
        os.umask(old)


def test_map_files_follow_the_umask(tmp_path: Path, umask_027: None) -> None:
    # The service runs with UMask=0027: operators in the glassbot group may read the map (0640).
    for path in save(tmp_path / "map", 7):
        assert (path.stat().st_mode & 0o777) == 0o640, path
    assert (tmp_path / "map.yaml").resolve().parent.stat().st_mode & 0o777 == 0o750


def test_load_map_reads_one_save_and_refuses_files_of_two(tmp_path: Path) -> None:
    save(tmp_path / "a", 1)
    save(tmp_path / "b", 2)
    m = load_map(tmp_path / "a.yaml")
    assert stamp_of(m.classes) == 1 and int(m.layers["stamp"][0, 0]) == 1
    assert m.grid == GRID and m.generation is not None
    # Someone copies b's counters over a's: the loader says so instead of mixing the two.
    (tmp_path / "a.npz").unlink()
    (tmp_path / "a.npz").write_bytes((tmp_path / "b.npz").read_bytes())
    with pytest.raises(MapFileError, match=r"come from different saves \(a.yaml from save \w+, a.npz from"):
        load_map(tmp_path / "a")
    # And the ROS pair alone: b's image under a's YAML.
    (tmp_path / "a.pgm").unlink()
    (tmp_path / "a.pgm").write_bytes((tmp_path / "b.pgm").read_bytes())
    with pytest.raises(MapFileError, match="come from different saves"):
        load_ros_map(tmp_path / "a.yaml")
    # A save makes the set whole again.
    save(tmp_path / "a", 3)
    assert stamp_of(load_map(tmp_path / "a").classes) == 3


def test_a_save_replaces_an_older_glassbots_files_and_their_leftovers(tmp_path: Path) -> None:
    target = tmp_path / "map"
    for name in ("map.yaml", "map.pgm", "map.npz"):
        (tmp_path / name).write_bytes(b"from an older glassbot")
    stale = [".map.yaml.k2x_9qaz.tmp", ".map.npz.0123456789ab.tmp", ".map.gen.0123456789ab.tmp"]
    for name in stale[:2]:
        (tmp_path / name).write_bytes(b"half a save")
    (tmp_path / stale[2]).mkdir()
    (tmp_path / stale[2] / "map.pgm").write_bytes(b"half a save")
    other = tmp_path / ".map2.yaml.0123456789ab.tmp"  # another map's save in progress: not ours
    other.write_bytes(b"")
    save(target, 5)
    assert stamp_of(load_map(target).classes) == 5
    names = {p.name for p in tmp_path.iterdir()}
    assert not names & set(stale)
    assert other.name in names


def test_a_save_keeps_the_robots_pose_in_the_map_frame(tmp_path: Path) -> None:
    # The pose the daemon starts from when it is restarted on this map (`glassbot daemon --map`).
    write_map(tmp_path / "floor", GRID, stamped(4), {"stamp": stamped(4)}, True, pose=Pose2D(1.25, -0.5, 2.0))
    m = load_map(tmp_path / "floor")
    assert m.pose == Pose2D(1.25, -0.5, 2.0)
    assert "grid_pose" not in m.layers
    save(tmp_path / "floor", 5)  # a save without a pose (another tool's, a daemon that never had one)
    assert load_map(tmp_path / "floor").pose is None
