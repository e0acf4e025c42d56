"""Mission states and the status the daemon reports (control socket, CLI, logs)."""

from __future__ import annotations

import enum
import time
import uuid
from dataclasses import dataclass, field
from typing import Any


class MissionState(enum.StrEnum):
    IDLE = "idle"
    PLANNING = "planning"
    DRIVING = "driving"
    SUCCEEDED = "succeeded"
    FAILED = "failed"
    ABORTED = "aborted"

    @property
    def active(self) -> bool:
        return self in (MissionState.PLANNING, MissionState.DRIVING)


class FailReason(enum.StrEnum):
    UNREACHABLE = "unreachable"
    GOAL_BLOCKED = "goal_blocked"
    START_BLOCKED = "start_blocked"
    DEVICE_LOST = "device_lost"
    BUMPER = "bumper"
    STALL = "stall"
    TIMEOUT = "timeout"
    OUTSIDE_MAP = "outside_map"


@dataclass
class Mission:
    goal: tuple[float, float]
    id: str = field(default_factory=lambda: uuid.uuid4().hex[:8])
    state: MissionState = MissionState.PLANNING
    reason: str | None = None
    detail: str | None = None
    started: float = field(default_factory=time.monotonic)
    ended: float | None = None
    replans: int = 0
    distance_left_m: float | None = None
    driven_m: float = 0.0

    def finish(self, state: MissionState, reason: str | None = None, detail: str | None = None) -> None:
        if not self.state.active:
            return  # the first ending wins
        self.state = state
        self.reason = reason
        self.detail = detail
        self.ended = time.monotonic()

    def elapsed(self, now: float | None = None) -> float:
        end = self.ended if self.ended is not None else (now if now is not None else time.monotonic())
        return end - self.started

    def summary(self) -> dict[str, Any]:
        return {
            "id": self.id,
            "state": str(self.state),
            "reason": self.reason,
            "detail": self.detail,
            "goal": list(self.goal),
            "elapsed_s": round(self.elapsed(), 3),
            "replans": self.replans,
            "distance_left_m": None if self.distance_left_m is None else round(self.distance_left_m, 3),
            "driven_m": round(self.driven_m, 3),
        }
