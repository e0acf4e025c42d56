"""One evaluation: every world driven, mapped and scored, and (optionally) each reading flipped."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from glassbot.evaluation.evaluate import EvalSettings, WorldEval, WorldRuns, evaluate_runs, simulate_world
from glassbot.evaluation.readings import ReadingEffect, readings_effect
from glassbot.sim.world import World


@dataclass(frozen=True, slots=True)
class Evaluation:
    settings: EvalSettings
    runs: tuple[WorldRuns, ...]
    results: tuple[WorldEval, ...]
    readings: tuple[ReadingEffect, ...] | None


def evaluate(
    worlds: Sequence[World], settings: EvalSettings, *, readings: bool = False, alignment: bool = True
) -> Evaluation:
    """Drive each world once (glass and opaque twin), then map and score as often as needed."""
    runs = tuple(simulate_world(w, settings) for w in worlds)
    results = tuple(evaluate_runs(r, settings, alignment=alignment) for r in runs)
    effects = tuple(readings_effect(runs, results, settings)) if readings else None
    return Evaluation(settings, runs, results, effects)
