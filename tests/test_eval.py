"""`glassbot eval`: the paper's mapping experiment end to end, as a user runs it.

The command is run through `glassbot.cli.main` with its output captured; its figures are checked
against maps built here from the same simulated scans and scored with numpy, and the paper's finding
(the algorithm's map better than the raw LRF map, fewer phantoms) is checked in env1.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from glassbot.cli import main
from glassbot.config import Config
from glassbot.evaluation.evaluate import EvalSettings, eval_grid, room_window, simulate_world
from glassbot.evaluation.readings import READINGS
from glassbot.mapper import MotionGate, RawMapper, TransparentMapper, metrics
from glassbot.mapper.geometry import sensor_pose
from glassbot.sim.world import World

MAP_KEYS = {"error_rate", "error_rate_truth", "f1", "glass_recall", "phantoms"}


@pytest.fixture(autouse=True)
def _built_in_config(monkeypatch: pytest.MonkeyPatch) -> None:
    """The command reads $GLASSBOT_CONFIG; these tests compare with the built-in defaults."""
    monkeypatch.delenv("GLASSBOT_CONFIG", raising=False)


def eval_json(capsys: pytest.CaptureFixture[str], *args: str) -> dict[str, Any]:
    assert main(["eval", *args, "--json"]) == 0
    doc: dict[str, Any] = json.loads(capsys.readouterr().out)
    return doc


def test_eval_json_has_the_documented_figures_and_is_deterministic(
    capsys: pytest.CaptureFixture[str],
) -> None:
    first = eval_json(capsys, "--world", "env1")
    env1 = first["worlds"]["env1"]
    for name in ("raw", "algorithm"):
        assert set(env1[name]) >= MAP_KEYS
        assert 0.0 <= env1[name]["error_rate"] <= 100.0
        assert 0.0 <= env1[name]["error_rate_truth"] <= 100.0
    assert env1["paper"] == {"raw": 12.26, "algorithm": 6.45}
    assert first["settings"]["seed"] == 0
    assert {p["threshold"] for p in env1["sweep"]} >= {0, 1, 8}
    assert env1["alignment"]["raw"]["error_rate"]["min"] <= env1["raw"]["error_rate"]
    assert "baseline" in first["definitions"] and "truth" in first["definitions"]
    again = eval_json(capsys, "--world", "env1")
    assert again == first
    other_seed = eval_json(capsys, "--world", "env1", "--seed", "3", "--no-alignment")
    assert other_seed["worlds"]["env1"]["raw"] != env1["raw"]


def test_eval_figures_agree_with_maps_built_and_scored_independently(
    capsys: pytest.CaptureFixture[str],
) -> None:
    doc = eval_json(capsys, "--world", "env1", "--method", "2", "--no-alignment")["worlds"]["env1"]
    cfg = Config()
    world = World.builtin("env1")
    runs = simulate_world(world, EvalSettings(method=2))
    spec = eval_grid(world, cfg.mapper.resolution_m)
    rows, cols = room_window(world, spec)

    def build(recording: Any, mapper: Any) -> Any:
        m = mapper(spec, cfg.mapper)
        gate = MotionGate(
            cfg.daemon.motion_threshold_m, cfg.daemon.motion_threshold_rad, cfg.mapper.moved_counts_rotation
        )
        for i, scan in enumerate(recording.scans):
            robot = recording.trajectory.pose(i)
            m.update(scan, sensor_pose(robot, cfg.lidar.mount), gate(robot))
        return m

    baseline = build(runs.opaque, RawMapper).hits[rows, cols] > 0
    raw = build(runs.glass, RawMapper).hits[rows, cols] > 0
    alg = build(runs.glass, TransparentMapper).sdc[rows, cols] > 0
    truth = world.rasterize(spec)
    occupied, glass = truth.occupied[rows, cols], truth.glass[rows, cols]
    # The paper's rooms are 4 m × 3.53 m: 27 × 24 cells of 15 cm.
    assert baseline.shape == (24, 27) and doc["cells"] == 648
    for name, mask in (("raw", raw), ("algorithm", alg)):
        assert doc[name]["error_rate"] == pytest.approx(100.0 * np.mean(mask != baseline))
        assert doc[name]["error_rate_truth"] == pytest.approx(100.0 * np.mean(mask != occupied))
        assert doc[name]["glass_recall"] == pytest.approx(
            np.count_nonzero(mask & glass) / np.count_nonzero(glass)
        )
        assert doc[name]["phantoms"] == metrics.phantoms(mask, occupied)
        tp = np.count_nonzero(mask & occupied)
        assert doc[name]["f1"] == pytest.approx(
            2 * tp / (np.count_nonzero(mask) + np.count_nonzero(occupied))
        )


def test_the_papers_finding_holds_in_env1_algorithm_below_raw_and_fewer_phantoms(
    capsys: pytest.CaptureFixture[str],
) -> None:
    env1 = eval_json(capsys, "--world", "env1", "--no-alignment")["worlds"]["env1"]
    raw, alg = env1["raw"], env1["algorithm"]
    assert alg["error_rate"] < raw["error_rate"]
    assert alg["error_rate_truth"] < raw["error_rate_truth"]
    assert alg["phantoms"] < raw["phantoms"]
    assert raw["phantoms"] > 0  # the raw map does show reflection noise behind the glass


def test_sparse_reflection_noise_behind_found_glass_is_removed(capsys: pytest.CaptureFixture[str]) -> None:
    # The calibrated laser gives a dense mirrored wall that the method keeps (docs/simulation.md, "Are
    # the simulated ghosts too regular?"). Where reflection noise is rare and the pane is seen, as
    # with a strongest-echo receiver and a dusty pane, Algorithm 2 must remove most of it behind the
    # glass: the paper's finding, in one of the paper's rooms and in one of ours.
    doc = eval_json(
        capsys,
        *("--world", "env2", "meeting_room", "--no-alignment"),
        *("--laser", "echo=strongest", "--laser", "glass_backscatter=0.0005"),
    )
    for name in ("env2", "meeting_room"):
        w = doc["worlds"][name]
        assert w["raw"]["phantoms"] >= 20, name  # the raw map does show the noise
        assert w["phantom_reduction"] >= 0.7, (name, w["phantom_reduction"])
        assert w["algorithm"]["error_rate"] < w["raw"]["error_rate"], name


def test_the_planner_map_holds_the_pane_the_robot_drove_along(capsys: pytest.CaptureFixture[str]) -> None:
    # Method 1 in glass_corridor passes the north front at 30 cm: the pane echoes only near normal
    # incidence, under D_min, and across the corridor there is only more glass to mirror. The daemon
    # plans on the close-range layer too (mapper/near.py), and the eval scores that map beside the
    # glass-aware mapper's own.
    w = eval_json(capsys, "--world", "glass_corridor", "--method", "1", "--no-alignment")["worlds"][
        "glass_corridor"
    ]
    aware, planner = w["glass_aware"], w["planner_map"]
    assert set(planner) == set(aware)
    assert planner["pane_recall"] >= 0.9
    assert planner["pane_recall"] >= aware["pane_recall"] + 0.3  # the pane beside the drive
    assert planner["occupied"] >= aware["occupied"]  # its obstacles and more, never fewer
    assert w["planner_map_targets"]["pane_recall_0.9"] is True


def test_mapping_from_noisy_odometry_blurs_the_maps_not_the_baseline(
    capsys: pytest.CaptureFixture[str],
) -> None:
    exact = eval_json(capsys, "--world", "env1", "--method", "2", "--no-alignment")
    odometry = ("--world", "env1", "--method", "2", "--no-alignment", "--odometry", "0.01", "0.03", "0.01")
    noisy = eval_json(capsys, *odometry, "--no-match")
    assert noisy["settings"]["odometry"] == {"trans": 0.01, "rot": 0.03, "drift": 0.01}
    assert noisy["settings"]["match"] is False
    e, n = exact["worlds"]["env1"], noisy["worlds"]["env1"]
    assert n["baseline"] == e["baseline"]  # the "most optimized" map: true poses
    assert n["raw"]["error_rate"] > e["raw"]["error_rate"] + 2.0  # a turn in place smears every wall
    assert main(["eval", "--odometry", "0.01", "-1", "0"]) == 2
    assert "at least 0" in capsys.readouterr().err
    # With scan matching (on by default with --odometry) the maps are those of true poses again.
    matched = eval_json(capsys, *odometry)
    assert matched["settings"]["match"] is True
    m = matched["worlds"]["env1"]
    for kind in ("raw", "algorithm", "glass_aware"):
        assert abs(m[kind]["error_rate_truth"] - e[kind]["error_rate_truth"]) <= 1.0, kind
    for kind in ("raw", "algorithm"):  # as it was without matching (the glass-aware map's panes blur less)
        assert abs(n[kind]["error_rate_truth"] - e[kind]["error_rate_truth"]) > 1.0, kind
    # The poses each map was built from, against the simulator's: exact, drifting, corrected.
    assert e["pose_error"]["max_m"] == 0.0 and e["pose_error"]["heading_max_deg"] == 0.0
    assert n["pose_error"]["heading_final_deg"] > 1.0  # the turn in place
    assert m["pose_error"]["heading_max_deg"] < 0.5 * n["pose_error"]["heading_final_deg"]
    assert m["pose_error"]["mean_m"] < n["pose_error"]["mean_m"]


@pytest.mark.parametrize("method", [1, 2])
def test_the_raw_maps_eq2_stays_in_the_calibrated_band(method: int) -> None:
    # The laser model is calibrated against the raw-LRF map only (docs/simulation.md, "Calibration").
    # Below 5.5 % the simulated glass has become easier than a clean pane seen by a first-echo LMS1xx
    # (a pane visible at oblique incidence, or the strongest-echo receiver, lands at 1-5 %); above
    # 21.4 % it is worse than the worst raw map of the paper (Table 3, env3).
    from glassbot.evaluation.evaluate import grid_maps, scores_on

    for name in ("env1", "env2", "env3"):
        world = World.builtin(name)
        settings = EvalSettings(method=method)
        runs = simulate_world(world, settings)
        p = scores_on(grid_maps(runs, eval_grid(world, 0.15), settings), settings)
        assert 5.5 <= p.raw.error_rate <= 21.4, (name, p.raw.error_rate)


def test_readings_flip_every_switch_once(capsys: pytest.CaptureFixture[str]) -> None:
    doc = eval_json(capsys, "--world", "env1", "--readings", "--no-alignment")
    rows = doc["readings"]
    assert rows[0]["field"] is None
    assert [r["field"] for r in rows[1:]] == [r.field for r in READINGS]
    defaults = Config().mapper
    assert all(getattr(defaults, r.field) == r.default for r in READINGS)
    for row in rows[1:]:
        assert row["value"] != getattr(defaults, row["field"])
        assert set(row["worlds"]["env1"]) >= MAP_KEYS
    assert rows[0]["worlds"]["env1"]["error_rate"] == doc["worlds"]["env1"]["algorithm"]["error_rate"]
    # Reading Alg. 2 lines 10/12 as assignments marks the cells behind the pane: far worse.
    assign = next(r for r in rows if r["field"] == "alg2_behind_op")
    assert assign["worlds"]["env1"]["phantoms"] > doc["worlds"]["env1"]["raw"]["phantoms"]


def test_text_output_prints_table3_beside_ours_and_names_both_baselines(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    assert main(["eval", "--world", "env2", "--no-alignment", "--render", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "Table 3" in out and "19.57" in out and "7.20" in out
    assert "baseline 'paper'" in out and "baseline 'truth'" in out and "with_glass_opaque" in out
    png = tmp_path / "env2-method1.png"
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_our_own_worlds_have_both_driving_methods(capsys: pytest.CaptureFixture[str]) -> None:
    doc = eval_json(capsys, "--world", "meeting_room", "--method", "2", "--no-alignment")
    room = doc["worlds"]["meeting_room"]
    assert room["drive"] == "method2" and room["paper"] is None
    assert set(room["raw"]) >= MAP_KEYS and set(room["algorithm"]) >= MAP_KEYS
    assert {"method1", "method2"} <= set(World.builtin("corridor").drives)


def test_a_world_without_the_drive_or_a_bad_world_is_a_usage_error(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    room = tmp_path / "room.yaml"
    room.write_text(
        "version: 1\nwalls: [{points: [[0, 0], [3, 0], [3, 3], [0, 3]], closed: true}]\n"
        "start: {x: 1, y: 1}\n",
        encoding="utf-8",
    )
    assert main(["eval", "--world", str(room)]) == 2
    assert "no drive 'method1'" in capsys.readouterr().err
    assert main(["eval", "--world", str(tmp_path / "missing.yaml")]) == 2
    assert "no such file" in capsys.readouterr().err
    assert main(["eval", "--world", "env1", "--laser", "echo=sideways"]) == 2
    assert "echo" in capsys.readouterr().err
