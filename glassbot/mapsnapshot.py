"""A copy of the daemon's map, written to files, or sent over the control socket for the CLI to write.

`glassbot map save PATH` asks the daemon for a snapshot (`map.get`) and writes the files itself, on
its own side: under systemd's PrivateTmp= the daemon's /tmp is not the operator's.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import msgspec
import numpy as np
import numpy.typing as npt

from glassbot.mapper import mapset
from glassbot.mapper.grid import GridSpec
from glassbot.mapper.mapfile import MapFileError, decode_layers, encode_layers
from glassbot.types import Pose2D

# In the wire's .npz, the classes of the PGM (the mapper's layers hold their own "classes", without
# the close-range obstacles).
_PGM_CLASSES = "pgm_classes"


class _Wire(msgspec.Struct, forbid_unknown_fields=True):
    candidates_blocked: bool
    npz: bytes  # base64 in JSON


@dataclass(frozen=True)
class MapSnapshot:
    grid: GridSpec
    classes: npt.NDArray[np.int8]  # what the planner sees, close-range obstacles included: the PGM
    layers: dict[str, npt.NDArray[Any]]  # the counters: the .npz
    candidates_blocked: bool
    pose: Pose2D | None = None  # the robot's, in the map frame (a daemon restarted on the map starts there)

    def write(self, path: Path) -> list[Path]:
        """`path`.yaml + .pgm (ROS map_server) and `path`.npz (the counters and the pose), as one save."""
        return mapset.save_map(
            path, self.grid, self.classes, self.layers, self.candidates_blocked, pose=self.pose
        )

    def to_wire(self) -> dict[str, Any]:
        """A JSON-able form (compressing takes a while: call it in a thread)."""
        p = self.pose
        npz = encode_layers(
            self.grid,
            {**self.layers, _PGM_CLASSES: self.classes},
            pose=None if p is None else (p.x, p.y, p.theta),
        )
        return {"candidates_blocked": self.candidates_blocked, "npz": npz}

    @classmethod
    def from_wire(cls, obj: Any) -> MapSnapshot:
        try:
            wire = msgspec.convert(obj, _Wire)
        except msgspec.ValidationError as err:
            raise MapFileError(f"not a map: {err}") from None
        grid, layers, _, pose = decode_layers(wire.npz, "the daemon's map")
        classes = layers.pop(_PGM_CLASSES, None)
        if classes is None or classes.dtype != np.int8:
            raise MapFileError("the daemon's map has no int8 class layer")
        return cls(grid, classes, layers, wire.candidates_blocked, None if pose is None else Pose2D(*pose))
