"""What each debatable reading of the pseudo-code changes: every `MapperConfig` reading switch flipped
from its default, one at a time, over the same recorded drives (docs/algorithm.md, "Readings").

Only the algorithm's map depends on the readings; the raw map and both baselines stay as they are, so
each row is comparable with the default row and with the raw map of `evaluate`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

from glassbot.config import MapperConfig
from glassbot.evaluation.evaluate import EvalSettings, MapScore, WorldEval, WorldRuns, score_map, with_mapper
from glassbot.evaluation.simulate import build_map
from glassbot.mapper.transparent import TransparentMapper


@dataclass(frozen=True, slots=True)
class Reading:
    """One switch of `MapperConfig`: its default reading and the other one."""

    field: str
    default: Any  # the reading docs/algorithm.md holds most faithful (MapperConfig's default)
    other: Any
    entry: int  # the number of the reading in docs/algorithm.md, "Readings"
    what: str  # what the other reading means, in a few words

    def flipped(self, current: Any) -> Any:
        """The reading that is not in force: a config that already chose `other` is shown `default`."""
        return self.default if current == self.other else self.other


READINGS: tuple[Reading, ...] = (
    Reading("wdc_reset", "run", "scan", 2, "Alg. 1 l.24 unused: WDC cleared once per scan"),
    Reading("cell0_persistent", True, False, 4, "CELL_0 lasts one scan"),
    Reading("neighbor_mode", "beams", "cells", 5, "CELL_neighbor: cells within r of the last scan's cell"),
    Reading("search_includes_end", False, True, 6, "the end cell takes part in Alg. 2's search"),
    Reading("alg2_first_only", True, False, 8, "Alg. 2 visits every positive cell_L1 in turn"),
    Reading("alg2_behind_op", "subtract", "assign", 9, "Alg. 2 l.10/12 as assignments"),
    Reading("sdc_clamp_zero", True, False, 10, "SDC may go below zero"),
    Reading("moved_counts_rotation", False, True, 11, "a turn on the spot is a move"),
    Reading("flush_last_run", True, False, 12, "the last run of a scan is never scored"),
    Reading("raster", "supercover", "bresenham", 13, "Bresenham (8-connected) rasterisation"),
    Reading("g_exponent", 1, 2, 15, "g(x) = x²"),
)


@dataclass(frozen=True, slots=True)
class ReadingEffect:
    """The algorithm's map under one reading, per world."""

    reading: Reading | None  # None: the defaults
    value: Any
    scores: dict[str, MapScore]
    phantom_reduction: dict[str, float]  # against the raw map's phantoms of that world

    @property
    def what(self) -> str:
        if self.reading is None:
            return "the readings of the config"
        if self.value == self.reading.default:
            return "the default reading (the config holds the other)"
        return self.reading.what

    @property
    def label(self) -> str:
        if self.reading is None:
            return "defaults"
        return f"#{self.reading.entry} {self.reading.field}: {self.value}"

    def as_dict(self) -> dict[str, Any]:
        return {
            "field": None if self.reading is None else self.reading.field,
            "value": self.value,
            "entry": None if self.reading is None else self.reading.entry,
            "what": self.what,
            "worlds": {
                name: {**s.as_dict(), "phantom_reduction": self.phantom_reduction[name]}
                for name, s in self.scores.items()
            },
        }


def _score(runs: WorldRuns, result: WorldEval, settings: EvalSettings, mapper: MapperConfig) -> MapScore:
    """The algorithm's map under `mapper`, on the grid of `result`, against its baselines."""
    maps = result.maps
    alg = build_map(runs.glass, TransparentMapper, maps.spec, mapper, settings.config.daemon)
    return score_map(alg.sdc[maps.window], result.baseline, maps.truth, settings.threshold)


def readings_effect(
    runs: Sequence[WorldRuns], results: Sequence[WorldEval], settings: EvalSettings
) -> list[ReadingEffect]:
    """The defaults, then each reading flipped alone, for the worlds of `results` (same order as `runs`)."""
    out: list[ReadingEffect] = []
    variants: list[tuple[Reading | None, Any, MapperConfig]] = [(None, None, settings.config.mapper)]
    for r in READINGS:
        value = r.flipped(getattr(settings.config.mapper, r.field))
        variants.append((r, value, with_mapper(settings, **{r.field: value})))
    for reading, value, mapper in variants:
        scores = {res.world: _score(w, res, settings, mapper) for w, res in zip(runs, results, strict=True)}
        reduction = {
            res.world: (1.0 - scores[res.world].phantoms / res.raw.phantoms) if res.raw.phantoms else math.nan
            for res in results
        }
        out.append(ReadingEffect(reading, value, scores, reduction))
    return out
