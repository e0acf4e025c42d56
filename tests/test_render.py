"""Pictures: a PNG that shows the glass in its own colour, the path, and the phantoms of a scan."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

from glassbot.sim import render as render_mod
from glassbot.sim.laser import Echo, LaserModel, LaserParams
from glassbot.sim.render import RenderError, render
from glassbot.sim.world import World
from glassbot.types import Pose2D


def _colour_present(png: Path, hex_colour: str, min_pixels: int = 20) -> bool:
    import matplotlib.image

    img = matplotlib.image.imread(png)[..., :3]
    want = np.array([int(hex_colour[i : i + 2], 16) / 255.0 for i in (1, 3, 5)])
    return int(np.sum(np.all(np.abs(img - want) < 0.02, axis=-1))) >= min_pixels


def test_a_world_with_a_path_and_a_scan_is_drawn_with_glass_and_phantoms_in_their_colours(
    tmp_path: Path,
) -> None:
    w = World.builtin("env1")
    tr = w.trajectory("method1")
    # A pane at 45° in front of the sensor mirrors the south wall into the room's north half.
    mirror = World.from_mapping(
        {
            "version": 1,
            "walls": [{"points": [[0, 0], [4, 0], [4, 3.53], [0, 3.53]], "closed": True}],
            "segments": [{"from": [1.0, 0.5], "to": [2.5, 2.0], "material": "glass", "thickness": 0.005}],
            "start": {"x": 2.5, "y": 0.5},
        },
        "mirror",
    )
    model = LaserModel(np.random.default_rng(0), LaserParams(echo="first", glass_backscatter=0.0))
    scan = model.scan(mirror, Pose2D(2.6, 1.0, np.pi * 0.75))
    assert (scan.echo == Echo.PHANTOM).sum() > 20  # the picture below has phantoms to show

    out = render(tmp_path / "env1.png", mirror, trajectory=tr, scan=scan, title="mirror")
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert _colour_present(out, render_mod.GLASS_COLOUR)
    assert _colour_present(out, render_mod.PATH_COLOUR)
    assert _colour_present(out, render_mod.PHANTOM_COLOUR)
    assert _colour_present(out, render_mod.REAL_POINT_COLOUR)

    # Without glass there is no glass colour and no phantom in the picture.
    plain = render(tmp_path / "plain.png", w.with_glass_opaque())
    assert not _colour_present(plain, render_mod.GLASS_COLOUR)
    assert not _colour_present(plain, render_mod.PHANTOM_COLOUR)


def test_without_matplotlib_the_error_says_what_to_install(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setitem(sys.modules, "matplotlib.figure", None)  # import fails as if not installed
    with pytest.raises(RenderError, match=r"needs matplotlib: pip install 'glassbot\[viz\]'"):
        render(tmp_path / "x.png", World.builtin("env1"))
    assert not (tmp_path / "x.png").exists()
