"""The goals file of `glassbot goto --goal NAME`: named poses in the map frame, clear errors."""

from __future__ import annotations

from pathlib import Path

import pytest

from glassbot.config import Goal
from glassbot.goals import GoalsError, goal_named, load_goals


def test_goals_are_read_with_their_headings(tmp_path: Path) -> None:
    path = tmp_path / "goals.yaml"
    path.write_text("dock: {x: 0.0, y: 0.5, theta_deg: 180}\nlab: {x: 12.5, y: -3}\n")
    assert load_goals(path) == {"dock": Goal(0.0, 0.5, 180.0), "lab": Goal(12.5, -3.0)}
    assert goal_named(path, "lab") == Goal(12.5, -3.0)


@pytest.mark.parametrize(
    ("text", "message"),
    [
        (
            "dock: {x: 1}\n",
            r"\$.dock: object missing required field `y`|\$.dock: object missing required field y",
        ),
        ("dock: {x: 1, y: .nan}\n", r"\$.dock.y: expected a finite number, got nan"),
        ("dock: {x: 1, y: 2, z: 3}\n", r"\$.dock: object contains unknown field"),
        ("- dock\n", r"\$: expected a mapping of names"),
        ("dock: {x: 1, y: [\n", "not valid YAML"),
    ],
)
def test_a_bad_goals_file_says_where(tmp_path: Path, text: str, message: str) -> None:
    path = tmp_path / "goals.yaml"
    path.write_text(text)
    with pytest.raises(GoalsError, match=message):
        load_goals(path)


def test_an_unknown_name_or_no_file_names_what_there_is(tmp_path: Path) -> None:
    path = tmp_path / "goals.yaml"
    path.write_text("dock: {x: 0, y: 0}\nlab: {x: 1, y: 1}\n")
    with pytest.raises(GoalsError, match="no goal 'kitchen'; it has: dock, lab"):
        goal_named(path, "kitchen")
    with pytest.raises(GoalsError, match="no such file"):
        goal_named(tmp_path / "none.yaml", "dock")
    with pytest.raises(GoalsError, match="no goals file is configured"):
        goal_named(None, "dock")
