"""`glassbot demo` as a user runs it, in a subprocess."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

pytestmark = pytest.mark.timeout(120)


def test_json_puts_only_the_summary_on_stdout(tmp_path: Path) -> None:
    """`glassbot demo --json | jq` must work: the human lines go to stderr."""
    env = {k: v for k, v in os.environ.items() if k != "GLASSBOT_CONFIG"}
    # A mission timeout of 2 s ends the run soon (failed: timeout); the output's shape is the same.
    argv = ["-m", "glassbot", "demo", "--json", "--out", str(tmp_path / "out"), "--timeout", "2"]
    proc = subprocess.run(
        [sys.executable, *argv], check=False, capture_output=True, text=True, env=env, timeout=110
    )
    summary = json.loads(proc.stdout)  # the whole of stdout is one JSON document
    assert summary["world"] == "env1" and summary["result"] in ("succeeded", "failed")
    assert proc.returncode == (0 if summary["result"] == "succeeded" else 1)
    assert "compiling kernels" in proc.stderr and "driven" in proc.stderr


@pytest.mark.timeout(300)
def test_with_odometry_error_the_robot_still_knows_where_it_is(tmp_path: Path) -> None:
    # A P3-DX a little worse than a good one (2 cm/√m, 0.05 rad/√rad, 0.02 rad/√m), halfway down the
    # 12 m corridor, where the scan pins the pose only across it and along it only the far end's wall
    # (from odometry alone the estimate at the far end is 0.45 m off); matched against the map, a few cm.
    env = {k: v for k, v in os.environ.items() if k != "GLASSBOT_CONFIG"}
    argv = ["-m", "glassbot", "demo", "--world", "corridor", "--goal", "middle"]
    argv += ["--odometry", "0.02", "0.05", "0.02", "--json"]
    argv += ["--out", str(tmp_path / "out")]
    proc = subprocess.run(
        [sys.executable, *argv], check=False, capture_output=True, text=True, env=env, timeout=290
    )
    summary = json.loads(proc.stdout)
    assert summary["result"] == "succeeded" and summary["collisions"] == 0, summary
    assert summary["pose_error_m"] <= 0.10 and summary["heading_error_deg"] <= 3.0, summary
    assert "from the true pose" in proc.stderr
