"""The compiled kernels and the same code run as plain Python agree (what NUMBA_DISABLE_JIT=1 runs)."""

from __future__ import annotations

from typing import Any

import msgspec
import numpy as np
import pytest

from glassbot.config import MapperConfig
from glassbot.mapper import GridSpec, RawMapper, TransparentMapper, classify, geometry, raw, transparent
from glassbot.types import Pose2D
from tests.mapper_scans import cast, room, scan

SPEC = GridSpec(0.15, 34, 32, -0.6, -0.6)


def drive(mapper: TransparentMapper | RawMapper, scans: int = 12) -> None:
    """Method 2 of section 6.2.1, shortened: towards the glass at 45°, then along it."""
    segs = room()
    rng = np.random.default_rng(7)
    pose = Pose2D(0.6, 0.5, 0.785)
    for k in range(scans):
        if k == scans // 2:
            pose = Pose2D(pose.x, pose.y, 0.0)  # turn on the spot
        s = scan(cast(pose, segs, rng))
        mapper.update(s, pose, moved=k % 5 != 4)  # now and then the robot stood still
        pose = pose.compose(Pose2D(0.05, 0.0, 0.0))


def pure_python(monkeypatch: pytest.MonkeyPatch) -> None:
    """Swap every compiled kernel of the mapper for its Python source, in every module that uses it."""
    for mod in (classify, geometry, raw, transparent):
        for name, obj in list(vars(mod).items()):
            py = getattr(obj, "py_func", None)
            if py is not None:
                monkeypatch.setattr(mod, name, py)


READINGS: list[dict[str, Any]] = [
    {},
    {"raster": "bresenham", "neighbor_mode": "cells", "cell0_persistent": False},
    {"wdc_reset": "scan", "alg2_first_only": False, "sdc_clamp_zero": False, "search_includes_end": True},
    {"alg2_behind_op": "assign", "flush_last_run": False, "g_exponent": 2},
]


@pytest.mark.parametrize("readings", READINGS, ids=lambda r: ",".join(r) or "defaults")
def test_the_transparent_kernel_as_python_gives_the_same_map(
    readings: dict[str, Any], monkeypatch: pytest.MonkeyPatch
) -> None:
    cfg = msgspec.structs.replace(MapperConfig(), **readings)
    compiled = TransparentMapper(SPEC, cfg)
    drive(compiled)
    assert compiled.sdc.any() and compiled.stats["runs_candidate"] > 0
    with monkeypatch.context() as mp:
        pure_python(mp)
        assert not hasattr(transparent.transparent_scan, "py_func")
        python = TransparentMapper(SPEC, cfg)
        drive(python)
    for name, layer in compiled.layers().items():
        assert np.array_equal(layer, python.layers()[name]), name
    assert compiled.stats == python.stats


def test_the_raw_kernel_as_python_gives_the_same_map(monkeypatch: pytest.MonkeyPatch) -> None:
    compiled = RawMapper(SPEC, MapperConfig())
    drive(compiled)
    with monkeypatch.context() as mp:
        pure_python(mp)
        python = RawMapper(SPEC, MapperConfig())
        drive(python)
    for name, layer in compiled.layers().items():
        assert np.array_equal(layer, python.layers()[name]), name
