"""Named goals in the map frame: a YAML file ``{name: {x, y, theta_deg}}`` (`daemon.goals_file`),
for ``glassbot goto --goal NAME``. Read again at each request, so an edit applies without a restart.
"""

from __future__ import annotations

from pathlib import Path

import msgspec

from glassbot.config import Goal, explain, non_finite, read_yaml
from glassbot.errors import GlassbotError


class GoalsError(GlassbotError):
    """A goals file that cannot be used, or a name it does not hold; the message says which."""


def load_goals(path: str | Path) -> dict[str, Goal]:
    data = read_yaml(path, GoalsError)
    if data is None:
        return {}
    bad = non_finite(data)
    if bad is not None:
        raise GoalsError(f"{path}: {bad}")
    if not isinstance(data, dict):
        raise GoalsError(
            f"{path}: $: expected a mapping of names to {{x, y, theta_deg}}, got {type(data).__name__}"
        )
    goals: dict[str, Goal] = {}
    for name, value in data.items():  # one at a time, so that an error names the goal
        try:
            goals[str(name)] = msgspec.convert(value, Goal, strict=True)
        except msgspec.ValidationError as err:
            raise GoalsError(f"{path}: {explain(err, f'$.{name}')}") from None
    return goals


def goal_named(path: str | Path | None, name: str) -> Goal:
    """The goal `name` of the goals file at `path`."""
    if path is None:
        raise GoalsError("no goals file is configured (daemon.goals_file)")
    goals = load_goals(path)
    if name not in goals:
        known = ", ".join(sorted(goals)) or "none"
        raise GoalsError(f"{path}: no goal {name!r}; it has: {known}")
    return goals[name]
