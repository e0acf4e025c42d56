"""Map files: the ROS map_server pair and the .npz of every layer, written atomically, read back whole."""

from __future__ import annotations

from pathlib import Path
from typing import TypeVar

import numpy as np
import pytest
import yaml

from glassbot.config import MapperConfig
from glassbot.mapper import (
    CellClass,
    GridSpec,
    TransparentMapper,
    load_layers,
    load_ros_map,
    save_layers,
    save_ros_map,
)
from glassbot.mapper.glass_aware import GlassAwareMapper
from glassbot.mapper.mapfile import MapFileError, decode_pgm
from glassbot.mapper.restore import restore_mapper
from glassbot.types import Pose2D
from tests.mapper_scans import cast, room, scan

SPEC = GridSpec(0.15, 7, 5, -1.05, 2.4)


def all_classes() -> np.ndarray:
    rng = np.random.default_rng(5)
    classes = rng.integers(0, 4, SPEC.shape).astype(np.int8)
    classes[0, 0] = CellClass.OBSTACLE  # lowest y, first column: the bottom-left pixel
    classes[-1, 0] = CellClass.FREE  # highest y: the top-left pixel
    return classes


def map_server_reading(yaml_path: Path) -> np.ndarray:
    """What ROS map_server / Nav2 map_io make of the pair in trinary mode: 100 / 0 / -1 per cell,
    data[row 0 = bottom], from the YAML's thresholds and the pixels alone."""
    meta = yaml.safe_load(yaml_path.read_text())
    image, _ = decode_pgm((yaml_path.parent / meta["image"]).read_bytes())
    occ = (255 - image.astype(float)) / 255.0
    cell = np.where(occ > meta["occupied_thresh"], 100, np.where(occ < meta["free_thresh"], 0, -1))
    return np.flipud(cell)


@pytest.mark.parametrize("blocked", [True, False])
def test_the_ros_pair_round_trips_every_class_and_reads_right_in_map_server(
    tmp_path: Path, blocked: bool
) -> None:
    classes = all_classes()
    pgm = save_ros_map(tmp_path / "map.yaml", classes, SPEC, candidates_blocked=blocked)
    assert pgm == tmp_path / "map.pgm"
    data = pgm.read_bytes()
    assert data.startswith(b"P5\n")
    assert data.endswith(bytes(data[-SPEC.width * SPEC.height :]))
    image, _ = decode_pgm(data)
    assert image.shape == (SPEC.height, SPEC.width)
    assert image[-1, 0] == 0 and image[0, 0] == 254  # row 0 of the image is the top, the highest y
    assert set(np.unique(image)) <= {0, 205, 254, 50 if blocked else 230}
    meta = yaml.safe_load((tmp_path / "map.yaml").read_text())
    assert meta == {
        "image": "map.pgm",
        "mode": "trinary",
        "resolution": 0.15,
        "origin": [-1.05, 2.4, 0.0],
        "negate": 0,
        "occupied_thresh": 0.65,
        "free_thresh": 0.196,
    }
    back, spec = load_ros_map(tmp_path / "map.yaml")
    assert spec == SPEC
    assert back.dtype == np.int8 and np.array_equal(back, classes)
    seen_by_ros = map_server_reading(tmp_path / "map.yaml")
    expected = {
        CellClass.FREE: 0,
        CellClass.OBSTACLE: 100,
        CellClass.UNKNOWN: -1,
        CellClass.CANDIDATE: 100 if blocked else 0,
    }
    for cls, value in expected.items():
        assert (seen_by_ros[classes == cls] == value).all(), cls
    assert sorted(p.name for p in tmp_path.iterdir()) == ["map.pgm", "map.yaml"]  # no temporary left


def test_a_foreign_map_is_read_by_map_servers_rule(tmp_path: Path) -> None:
    image = np.array([[0, 100, 205], [254, 255, 220]], dtype=np.uint8)
    (tmp_path / "f.pgm").write_bytes(b"P5\n# made by someone else\n3 2\n# comment\n255\n" + image.tobytes())
    (tmp_path / "f.yaml").write_text(
        "image: f.pgm\nresolution: 0.05\norigin: [1.0, 2.0, 0.0]\nnegate: 0\n"
        "occupied_thresh: 0.65\nfree_thresh: 0.196\n"
    )
    classes, spec = load_ros_map(tmp_path / "f.yaml")
    assert spec == GridSpec(0.05, 3, 2, 1.0, 2.0)
    o, f, u = CellClass.OBSTACLE, CellClass.FREE, CellClass.UNKNOWN
    # 100 -> occ 0.61 unknown; 220 -> occ 0.137 free. Flipped: the image's bottom line is row 0.
    assert classes.tolist() == [[f, f, f], [o, u, u]]


def test_bad_map_files_are_clear_errors(tmp_path: Path) -> None:
    (tmp_path / "a.yaml").write_text("image: a.pgm\nresolution: 0.1\norigin: [0, 0, 0]\nfree_thresh: 0.2\n")
    with pytest.raises(MapFileError, match="occupied_thresh"):
        load_ros_map(tmp_path / "a.yaml")
    (tmp_path / "b.yaml").write_text(
        "image: b.pgm\nresolution: 0.1\norigin: [0, 0, 0]\noccupied_thresh: 0.65\nfree_thresh: 0.2\n"
    )
    (tmp_path / "b.pgm").write_bytes(b"P5\n4 4\n255\n\x00\x00")
    with pytest.raises(MapFileError, match="truncated"):
        load_ros_map(tmp_path / "b.yaml")
    (tmp_path / "b.pgm").write_bytes(b"P2\n1 1\n255\n0\n")
    with pytest.raises(MapFileError, match="P5"):
        load_ros_map(tmp_path / "b.yaml")


M = TypeVar("M", TransparentMapper, GlassAwareMapper)


def drive_through_room(m: M) -> M:
    """Ten scans of the test room along y = 1.7 into `m`."""
    rng = np.random.default_rng(2)
    for k in range(10):
        pose = Pose2D(0.5 + 0.05 * k, 1.7, 0.0)
        m.update(scan(cast(pose, room(), rng)), pose, moved=True)
    return m


def test_the_npz_keeps_every_counter_and_the_grid(tmp_path: Path) -> None:
    spec = GridSpec(0.15, 34, 32, -0.6, -0.6)
    m = drive_through_room(TransparentMapper(spec, MapperConfig()))
    layers = m.layers()
    assert layers["sdc"].any() and layers["wdc"].any()
    save_layers(tmp_path / "state.npz", spec, layers)
    save_layers(tmp_path / "state.npz", spec, layers)  # overwriting is fine
    back_spec, back = load_layers(tmp_path / "state.npz")
    assert back_spec == spec
    assert back.keys() == layers.keys()
    for name, a in layers.items():
        assert back[name].dtype == a.dtype and np.array_equal(back[name], a), name
    assert [p.name for p in tmp_path.iterdir()] == ["state.npz"]
    with pytest.raises(ValueError, match="shape"):
        save_layers(tmp_path / "x.npz", spec, {"sdc": np.zeros((2, 2))})
    (tmp_path / "junk.npz").write_bytes(b"not a zip")
    with pytest.raises(MapFileError):
        load_layers(tmp_path / "junk.npz")


def test_where_in_its_cells_the_glass_aware_map_saw_echoes_survives_a_save(tmp_path: Path) -> None:
    spec = GridSpec(0.15, 34, 32, -0.6, -0.6)
    m = drive_through_room(GlassAwareMapper(spec, MapperConfig()))
    assert (m.hit_mask[m.hits > 0] != 0).all() and not m.hit_mask[m.hits == 0].any()
    assert (m.hit_dirs[m.hits > 0] != 0).all() and not m.hit_dirs[m.hits == 0].any()
    save_layers(tmp_path / "state.npz", spec, m.layers())
    _, back = load_layers(tmp_path / "state.npz")
    fresh = GlassAwareMapper(spec, MapperConfig())
    assert not {"hit_mask", "hit_dirs"} & set(restore_mapper(fresh, back))
    assert np.array_equal(fresh.hit_mask, m.hit_mask) and np.array_equal(fresh.hit_dirs, m.hit_dirs)
    assert np.array_equal(fresh.surface_mask(), m.surface_mask())  # obstacles placed as before
    del back["hit_mask"], back["hit_dirs"]  # a save from before the layers: the squares, no complaint
    older = GlassAwareMapper(spec, MapperConfig())
    restore_mapper(older, back)
    assert not older.hit_mask.any() and not older.hit_dirs.any()
