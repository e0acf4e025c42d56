"""Map files: the ROS map_server pair (PGM + YAML) for the class layer, and an `.npz` of every layer.

ROS map_server / Nav2 map_io (trinary mode) read a pixel p as occ = (255 − p) / 255 and call it
occupied if occ > occupied_thresh, free if occ < free_thresh, unknown otherwise. We write free 254,
occupied 0, unknown 205, with occupied_thresh 0.65 and free_thresh 0.196 (map_saver's values:
205 gives occ = 0.19608, just above 0.196, hence unknown; Nav2's newer default 0.25 would read 205
as free). Candidates get their own grey so our own reader gets all four classes back: 50 (occ 0.80,
occupied to map_server) when candidates are blocked, else 230 (occ 0.10, free) — the PGM header says
which grey means candidate, so a foreign map is read by map_server's rule alone.

Image row 0 is the top of the picture, i.e. the highest y; our grids have row 0 at the lowest y, so
rows are flipped on the way out and back. Both files are written atomically (glassbot.fileio); the
PGM first, so a reader never finds a YAML that names a missing image.

Each file can carry the id of the save it came from (`glassbot_generation` in the YAML, a
``glassbot generation=`` comment in the PGM, a `grid_generation` array in the `.npz`), so that a
reader finds out when the files of a map come from different saves (glassbot.mapper.mapset).
"""

from __future__ import annotations

import io
import math
import re
import zipfile
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
import yaml

from glassbot.errors import GlassbotError
from glassbot.fileio import atomic_write_bytes, atomic_write_text
from glassbot.mapper.grid import CellClass, GridSpec

PIXEL_FREE = 254
PIXEL_OCCUPIED = 0
PIXEL_UNKNOWN = 205
PIXEL_CANDIDATE_BLOCKED = 50
PIXEL_CANDIDATE_FREE = 230
OCCUPIED_THRESH = 0.65
FREE_THRESH = 0.196

_CANDIDATE_COMMENT = re.compile(rb"glassbot candidate=(\d+)")
_GENERATION_COMMENT = re.compile(rb"glassbot generation=(\S+)")
GENERATION_KEY = "glassbot_generation"
POSE_KEY = "grid_pose"  # in the .npz: the robot's pose in the map frame when the map was saved


class MapFileError(GlassbotError, ValueError):
    """A map file we cannot read; the message names the file and what is wrong."""


# --- PGM (P5, 8 bit) -----------------------------------------------------------------------------


def encode_pgm(image: npt.NDArray[np.uint8], comment: str = "") -> bytes:
    """A binary PGM of an 8-bit image (row 0 = top line)."""
    if image.ndim != 2 or image.dtype != np.uint8:
        raise ValueError("a PGM image is a 2-D uint8 array")
    h, w = image.shape
    head = b"P5\n" + b"".join(b"# " + line.encode() + b"\n" for line in comment.splitlines())
    return head + f"{w} {h}\n255\n".encode() + np.ascontiguousarray(image).tobytes()


def decode_pgm(data: bytes) -> tuple[npt.NDArray[np.uint8], list[bytes]]:
    """The image and the header comments of a binary PGM with maxval ≤ 255."""
    fields: list[bytes] = []
    comments: list[bytes] = []
    pos = 0
    while len(fields) < 4:
        while pos < len(data) and data[pos : pos + 1].isspace():
            pos += 1
        if pos >= len(data):
            raise MapFileError("truncated PGM header")
        if data[pos : pos + 1] == b"#":
            end = data.find(b"\n", pos)
            end = len(data) if end < 0 else end
            comments.append(data[pos + 1 : end].strip())
            pos = end + 1
            continue
        start = pos
        while pos < len(data) and not data[pos : pos + 1].isspace() and data[pos : pos + 1] != b"#":
            pos += 1
        fields.append(data[start:pos])
    if fields[0] != b"P5":
        raise MapFileError(f"not a binary PGM (magic {fields[0]!r}, expected b'P5')")
    try:
        w, h, maxval = (int(f) for f in fields[1:])
    except ValueError:
        raise MapFileError(f"bad PGM header fields {fields[1:]!r}") from None
    if not (w > 0 and h > 0 and 0 < maxval <= 255):
        raise MapFileError(f"unsupported PGM: {w} x {h}, maxval {maxval} (8-bit only)")
    pos += 1  # exactly one whitespace byte ends the header
    body = data[pos : pos + w * h]
    if len(body) != w * h:
        raise MapFileError(f"PGM data truncated: {len(body)} of {w * h} bytes")
    return np.frombuffer(body, dtype=np.uint8).reshape(h, w).copy(), comments


# --- classes ↔ pixels ----------------------------------------------------------------------------


def classes_to_pixels(
    classes: npt.NDArray[np.int8], candidates_blocked: bool = True
) -> npt.NDArray[np.uint8]:
    """Grid [row 0 = lowest y] of CellClass → image [row 0 = top]."""
    lut = np.empty(256, dtype=np.uint8)
    lut[:] = PIXEL_UNKNOWN
    lut[int(CellClass.FREE)] = PIXEL_FREE
    lut[int(CellClass.OBSTACLE)] = PIXEL_OCCUPIED
    lut[int(CellClass.CANDIDATE)] = PIXEL_CANDIDATE_BLOCKED if candidates_blocked else PIXEL_CANDIDATE_FREE
    known = np.isin(classes, [int(c) for c in CellClass])
    if not known.all():
        raise ValueError("classes holds values that are not CellClass members")
    return np.flipud(lut[classes.astype(np.uint8)])


def pixels_to_classes(
    image: npt.NDArray[np.uint8],
    occupied_thresh: float,
    free_thresh: float,
    negate: bool,
    candidate_pixel: int | None,
) -> npt.NDArray[np.int8]:
    """Image [row 0 = top] → grid [row 0 = lowest y], by map_server's trinary rule."""
    shade = image.astype(np.float64) / 255.0
    occ = shade if negate else 1.0 - shade
    out = np.full(image.shape, int(CellClass.UNKNOWN), dtype=np.int8)
    out[occ > occupied_thresh] = int(CellClass.OBSTACLE)
    out[occ < free_thresh] = int(CellClass.FREE)
    if candidate_pixel is not None:
        out[image == candidate_pixel] = int(CellClass.CANDIDATE)
    return np.flipud(out).copy()


# --- the map_server pair -------------------------------------------------------------------------


def encode_ros_map(
    classes: npt.NDArray[np.int8],
    spec: GridSpec,
    candidates_blocked: bool = True,
    image: str = "map.pgm",
    generation: str | None = None,
) -> tuple[bytes, str]:
    """The PGM and the YAML (naming the PGM as `image`) of a class layer."""
    if classes.shape != spec.shape:
        raise ValueError(f"classes has shape {classes.shape}, the grid is {spec.shape}")
    cand = PIXEL_CANDIDATE_BLOCKED if candidates_blocked else PIXEL_CANDIDATE_FREE
    comment = (
        f"glassbot candidate={cand}\n"
        f"resolution {spec.resolution!r} m, origin ({spec.origin_x!r}, {spec.origin_y!r})"
    )
    if generation is not None:
        comment += f"\nglassbot generation={generation}"
    pgm = encode_pgm(classes_to_pixels(classes, candidates_blocked), comment)
    meta: dict[str, Any] = {
        "image": image,
        "mode": "trinary",
        "resolution": float(spec.resolution),
        "origin": [float(spec.origin_x), float(spec.origin_y), 0.0],
        "negate": 0,
        "occupied_thresh": OCCUPIED_THRESH,
        "free_thresh": FREE_THRESH,
    }
    if generation is not None:
        meta[GENERATION_KEY] = generation  # map_server reads only the keys it knows
    return pgm, yaml.safe_dump(meta, sort_keys=False, default_flow_style=None)


def save_ros_map(
    yaml_path: Path, classes: npt.NDArray[np.int8], spec: GridSpec, candidates_blocked: bool = True
) -> Path:
    """Write `<name>.pgm` beside `yaml_path` and the YAML naming it; returns the PGM's path."""
    yaml_path = Path(yaml_path)
    pgm_path = yaml_path.with_suffix(".pgm")
    pgm, text = encode_ros_map(classes, spec, candidates_blocked, pgm_path.name)
    atomic_write_bytes(pgm_path, pgm)
    atomic_write_text(yaml_path, text)
    return pgm_path


def _field(meta: Mapping[str, Any], key: str, path: Path) -> Any:
    if key not in meta:
        raise MapFileError(f"{path}: missing key {key!r}")
    return meta[key]


def load_ros_map(yaml_path: Path) -> tuple[npt.NDArray[np.int8], GridSpec]:
    """The class layer and the grid of a map_server YAML (trinary mode, unrotated origin)."""
    classes, spec, _ = read_ros_map(yaml_path)
    return classes, spec


def read_ros_map(yaml_path: Path) -> tuple[npt.NDArray[np.int8], GridSpec, str | None]:
    """`load_ros_map` and the save the pair came from (None: a map that does not say); a YAML and
    an image from different saves are refused."""
    yaml_path = Path(yaml_path)
    try:
        meta = yaml.safe_load(yaml_path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, yaml.YAMLError) as err:
        raise MapFileError(f"{yaml_path}: cannot read: {err}") from None
    if not isinstance(meta, dict):
        raise MapFileError(f"{yaml_path}: expected a mapping")
    mode = meta.get("mode", "trinary")
    if mode != "trinary":
        raise MapFileError(f"{yaml_path}: mode {mode!r} is not supported (trinary only)")
    try:
        resolution = float(_field(meta, "resolution", yaml_path))
        ox, oy, yaw = (float(v) for v in _field(meta, "origin", yaml_path))
        occupied_thresh = float(_field(meta, "occupied_thresh", yaml_path))
        free_thresh = float(_field(meta, "free_thresh", yaml_path))
        negate = bool(int(meta.get("negate", 0)))
    except (TypeError, ValueError) as err:
        raise MapFileError(f"{yaml_path}: bad value: {err}") from None
    if not math.isclose(yaw, 0.0, abs_tol=1e-12):
        raise MapFileError(f"{yaml_path}: rotated maps (origin yaw {yaw}) are not supported")
    image_path = yaml_path.parent / str(_field(meta, "image", yaml_path))
    try:
        data = image_path.read_bytes()
    except OSError as err:
        raise MapFileError(f"{image_path}: cannot read: {err}") from None
    image, comments = decode_pgm(data)
    candidate: int | None = None
    image_generation: str | None = None
    for c in comments:
        m = _CANDIDATE_COMMENT.search(c)
        if m:
            candidate = int(m.group(1))
        g = _GENERATION_COMMENT.search(c)
        if g:
            image_generation = g.group(1).decode("ascii", "replace")
    generation = meta.get(GENERATION_KEY)
    generation = None if generation is None else str(generation)
    check_same_save({yaml_path: generation, image_path: image_generation})
    h, w = image.shape
    classes = pixels_to_classes(image, occupied_thresh, free_thresh, negate, candidate)
    return classes, GridSpec(resolution, w, h, ox, oy), generation


def check_same_save(generations: Mapping[Path, str | None]) -> None:
    """MapFileError when files that belong together say they come from different saves (a file that
    names no save, written by another tool or an older glassbot, counts as a save of its own unless
    none of them names one)."""
    if len(set(generations.values())) > 1:
        said = ", ".join(f"{p.name} from save {g or '(unnamed)'}" for p, g in generations.items())
        raise MapFileError(
            f"{next(iter(generations)).parent}: the map's files come from different saves ({said}): "
            "a save was interrupted or a file was copied over; save the map again"
        )


# --- every layer, losslessly ---------------------------------------------------------------------


def encode_layers(
    spec: GridSpec,
    layers: Mapping[str, npt.NDArray[Any]],
    generation: str | None = None,
    pose: tuple[float, float, float] | None = None,
) -> bytes:
    """An `.npz` of named [row, col] layers (WDC, SDC, classes, ...) and the grid they live on, and the
    robot's pose in the map when it was saved (x, y, θ), if known."""
    for name, a in layers.items():
        if name.startswith("grid_"):
            raise ValueError(f"layer name {name!r} is reserved")
        if a.shape != spec.shape:
            raise ValueError(f"layer {name!r} has shape {a.shape}, the grid is {spec.shape}")
    arrays: dict[str, npt.NDArray[Any]] = {
        "grid_resolution": np.asarray(spec.resolution, dtype=np.float64),
        "grid_shape": np.array([spec.height, spec.width], dtype=np.int64),
        "grid_origin": np.array([spec.origin_x, spec.origin_y], dtype=np.float64),
    }
    if generation is not None:
        arrays["grid_generation"] = np.asarray(generation, dtype=np.str_)
    if pose is not None:
        arrays[POSE_KEY] = np.asarray(pose, dtype=np.float64)
    arrays.update((name, np.asarray(a)) for name, a in layers.items())
    buf = io.BytesIO()
    savez: Callable[..., None] = np.savez_compressed  # its stubs cannot type a ** of arrays
    savez(buf, **arrays)
    return buf.getvalue()


def save_layers(path: Path, spec: GridSpec, layers: Mapping[str, npt.NDArray[Any]]) -> None:
    """`encode_layers`, written atomically."""
    atomic_write_bytes(Path(path), encode_layers(spec, layers))


def load_layers(path: Path) -> tuple[GridSpec, dict[str, npt.NDArray[Any]]]:
    spec, arrays, _, _ = read_layers(path)
    return spec, arrays


Layers = tuple[GridSpec, dict[str, npt.NDArray[Any]], str | None, tuple[float, float, float] | None]


def read_layers(path: Path) -> Layers:
    """`load_layers`, the save the file came from (None: a file that does not say) and the robot's
    pose saved with it (None: not saved)."""
    return _read_layers(Path(path), str(path))


def decode_layers(data: bytes, source: str) -> Layers:
    """`read_layers` of the bytes `encode_layers` made (e.g. received over the control socket)."""
    return _read_layers(io.BytesIO(data), source)


def _read_layers(file: Path | io.BytesIO, source: str) -> Layers:
    try:
        with np.load(file, allow_pickle=False) as npz:
            arrays = {k: npz[k] for k in npz.files}
    except (OSError, ValueError, EOFError, zipfile.BadZipFile) as err:
        raise MapFileError(f"{source}: cannot read: {err}") from None
    try:
        res = float(arrays.pop("grid_resolution"))
        h, w = (int(v) for v in arrays.pop("grid_shape"))
        ox, oy = (float(v) for v in arrays.pop("grid_origin"))
    except KeyError as err:
        raise MapFileError(f"{source}: not a glassbot layer file (no {err})") from None
    generation = arrays.pop("grid_generation", None)
    saved_pose = arrays.pop(POSE_KEY, None)
    pose: tuple[float, float, float] | None = None
    if saved_pose is not None:
        values = [float(v) for v in np.asarray(saved_pose, dtype=np.float64).reshape(-1)]
        if len(values) != 3 or not all(math.isfinite(v) for v in values):
            raise MapFileError(f"{source}: {POSE_KEY} is not a finite (x, y, theta)")
        pose = (values[0], values[1], values[2])
    return GridSpec(res, w, h, ox, oy), arrays, None if generation is None else str(generation), pose
