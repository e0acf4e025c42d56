"""Alg. 1 line 8, `P_R(t-1) ≠ P_R(t)`, decided from noisy odometry: the `moved` of `update()`.

The paper updates the SDC map only while the robot moves, so that a robot standing still does not
pile up the same detections. With real odometry "≠" needs a tolerance: the gate reports a move when
the pose has changed by at least `min_translation_m` (or, if rotation counts, `min_rotation_rad`)
since the last scan it reported as moved — not since the previous scan, so a slow drive whose
per-scan step is below the tolerance still counts once it has added up, while jitter never does.
The daemon uses `DaemonConfig.motion_threshold_m/_rad` and `MapperConfig.moved_counts_rotation`.
"""

from __future__ import annotations

from glassbot.types import Pose2D, wrap_angle


class MotionGate:
    def __init__(self, min_translation_m: float, min_rotation_rad: float, count_rotation: bool) -> None:
        self.min_translation_m = min_translation_m
        self.min_rotation_rad = min_rotation_rad
        self.count_rotation = count_rotation
        self._anchor: Pose2D | None = None

    def __call__(self, pose: Pose2D) -> bool:
        """Whether the robot has moved since the last scan that counted as moved (False for the first)."""
        if self._anchor is None:
            self._anchor = pose
            return False
        moved = self._anchor.distance_to(pose) >= self.min_translation_m or (
            self.count_rotation and abs(wrap_angle(pose.theta - self._anchor.theta)) >= self.min_rotation_rad
        )
        if moved:
            self._anchor = pose
        return moved

    def reset(self) -> None:
        self._anchor = None
