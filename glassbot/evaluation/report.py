"""The evaluation as text tables (Table 3 beside ours) and as one JSON-ready object."""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Sequence
from typing import Any

import msgspec

from glassbot.evaluation.evaluate import (
    METHOD_TEXT,
    PAPER_TABLE3,
    EvalSettings,
    MapScore,
    Spread,
    WorldEval,
    phantom_reduction,
)
from glassbot.evaluation.readings import ReadingEffect


def definitions(settings: EvalSettings) -> dict[str, str]:
    t, tb = _num(settings.threshold), _num(settings.baseline_threshold)
    return {
        "error_rate": "Eq. 2 (section 6.4) in percent against the paper-style baseline, over the cells of "
        "the world's bounding box",
        "error_rate_truth": "Eq. 2 in percent against the ground truth (glass counted as obstacle)",
        "binarisation": f"a result cell is 1 where its count > {t} (raw map: hits; algorithm: SDC, "
        "candidates included; T = 4 is the map the planner blocks by default)",
        "baseline": "paper-style (section 6.2.2, Figure 13a): the same drive with the same laser in the "
        f"room with every pane made opaque (World.with_glass_opaque()), raw-LRF map, 1 where hits > {tb}",
        "truth": "World.rasterize(): every cell a surface passes through or a solid covers, glass included",
        "phantoms": "cells marked 1 farther than one cell (Chebyshev) from every truly occupied cell",
        "glass_recall": "share of the true glass cells marked 1",
        "pane_recall": "share of the true pane cells marked 1, cells shared with posts, frames and walls "
        "excluded",
        "glass_aware": "the daemon's default mapper (mapper.kind: glass_aware, docs/glass.md): the paper's "
        "WDC/SDC plus panes found from their mirror images and RSSI; its obstacles, binarised at T",
        "planner_map": "what the daemon plans on: the glass-aware map's obstacles and the close-range "
        "layer's (glassbot/mapper/near.py: cells with safety.near_range_hits echoes under D_min or in the "
        "stopping box's reach, which Algorithm 1 drops; never cleared)",
        "pose_error": "the poses the raw, algorithm and glass-aware maps were built from (odometry's, "
        "corrected by the matcher with --odometry and matching) against the simulator's true poses, over "
        "the drive's scans: distance in m and heading in degrees, mean, max and at the last scan",
        "phantom_reduction": "1 - algorithm phantoms / raw phantoms",
        "finding_holds": "algorithm error below the raw map's against both baselines, and phantoms down "
        "by at least 70 %",
    }


def _num(v: float) -> str:
    return f"{v:g}"


def _clean(value: Any) -> Any:
    """NaN and infinities as null: JSON has no NaN."""
    if isinstance(value, float) and not math.isfinite(value):
        return None
    if isinstance(value, dict):
        return {k: _clean(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_clean(v) for v in value]
    return value


def as_json(
    settings: EvalSettings, results: Sequence[WorldEval], readings: Sequence[ReadingEffect] | None
) -> dict[str, Any]:
    out: dict[str, Any] = {
        "settings": {
            "seed": settings.seed,
            "method": settings.method,
            "threshold": settings.threshold,
            "baseline_threshold": settings.baseline_threshold,
            "resolution_m": settings.config.mapper.resolution_m,
            "laser": msgspec.to_builtins(settings.laser),
            "odometry": dataclasses.asdict(settings.odometry),
            "match": settings.match,
        },
        "definitions": definitions(settings),
        "paper_table3": {k: {"raw": v[0], "algorithm": v[1]} for k, v in PAPER_TABLE3.items()},
        "worlds": {r.world: r.as_dict() for r in results},
    }
    if readings is not None:
        out["readings"] = [e.as_dict() for e in readings]
    cleaned: dict[str, Any] = _clean(out)
    return cleaned


def _f(v: float, digits: int = 2, width: int = 6) -> str:
    return f"{'—':>{width}}" if not math.isfinite(v) else f"{v:{width}.{digits}f}"


def _pct(v: float) -> str:
    return "—" if not math.isfinite(v) else f"{100 * v:.0f} %"


def odometry_text(settings: EvalSettings) -> str:
    o = settings.odometry
    matched = ", corrected by scan-to-map matching (as the daemon)" if settings.match else ""
    if o.zero:
        return f"true (exact odometry){matched}; the baseline from true poses too"
    return (
        f"odometry with trans={o.trans:g} m/√m, rot={o.rot:g} rad/√rad, drift={o.drift:g} rad/√m{matched} "
        "for the raw and the algorithm's maps; the baseline from true poses (the 'most optimized' map)"
    )


def header(settings: EvalSettings) -> str:
    p = settings.laser
    d = definitions(settings)
    return "\n".join(
        [
            f"glassbot eval — section 6.2, method {settings.method} ({METHOD_TEXT[settings.method]}), "
            f"seed {settings.seed}",
            f"laser model: echo={p.echo}, glass_backscatter={p.glass_backscatter:g}, "
            f"specular_spread_deg={p.specular_spread_deg:g}, fading_shape={p.fading_shape} "
            "(docs/simulation.md)",
            f"poses: {odometry_text(settings)}",
            f"Eq. 2: {d['binarisation']}; cells of each world's bounding box at "
            f"{settings.config.mapper.resolution_m * 100:g} cm",
            f"baseline 'paper': {d['baseline']}",
            f"baseline 'truth': {d['truth']}",
        ]
    )


def table3(results: Sequence[WorldEval]) -> str:
    lines = [
        "Table 3 — error rate by Eq. 2 (%): the paper's, and ours against each baseline",
        f"{'':<19}{'using only data from LRF':^27}  {'using LRF and the algorithm':^27}",
        f"{'world':<13}{'cells':>6}{'paper':>9}{'ours':>9}{'truth':>9}  {'paper':>9}{'ours':>9}{'truth':>9}"
        "   finding",
    ]
    sums: dict[str, list[float]] = {k: [] for k in ("pr", "r", "rt", "pa", "a", "at")}
    for r in results:
        paper = r.paper
        pr, pa = paper if paper is not None else (math.nan, math.nan)
        lines.append(
            f"{r.world:<13}{r.cells:>6}{_f(pr, width=9)}{_f(r.raw.error_rate, width=9)}"
            f"{_f(r.raw.error_rate_truth, width=9)}  {_f(pa, width=9)}{_f(r.algorithm.error_rate, width=9)}"
            f"{_f(r.algorithm.error_rate_truth, width=9)}   {'holds' if r.finding_holds else 'MISSED'}"
        )
        if paper is not None:
            for k, v in zip(
                sums,
                (
                    pr,
                    r.raw.error_rate,
                    r.raw.error_rate_truth,
                    pa,
                    r.algorithm.error_rate,
                    r.algorithm.error_rate_truth,
                ),
                strict=True,
            ):
                sums[k].append(v)
    if len(sums["pr"]) > 1:
        m = {k: sum(v) / len(v) for k, v in sums.items()}
        lines.append(
            f"{'mean':<13}{'':>6}{_f(m['pr'], width=9)}{_f(m['r'], width=9)}{_f(m['rt'], width=9)}  "
            f"{_f(m['pa'], width=9)}{_f(m['a'], width=9)}{_f(m['at'], width=9)}   (the paper's three rooms)"
        )
    return "\n".join(lines)


def safety(results: Sequence[WorldEval]) -> str:
    lines = [
        "Against the ground truth (safety): F1 of occupied cells, glass recall, phantoms (marked cells "
        "farther than one cell from every true surface: the reflection ghosts)",
        f"{'world':<14}{'map':<13}{'F1':>6}{'prec.':>7}{'recall':>7}{'kappa':>7}{'glass':>7}{'panes':>7}"
        f"{'phantoms':>10}{'reduction':>11}{'% truth':>9}",
    ]
    for r in results:
        rows = (
            ("raw LRF", r.raw),
            ("algorithm", r.algorithm),
            ("glass-aware", r.glass_aware),
            ("planner map", r.planner_map),
        )
        for name, s in rows:
            red = "" if name == "raw LRF" else _pct(phantom_reduction(r.raw, s))
            label = r.world if name == "raw LRF" else ""
            lines.append(
                f"{label:<14}{name:<13}{_f(s.f1, width=6)}{_f(s.precision, width=7)}{_f(s.recall, width=7)}"
                f"{_f(s.kappa, width=7)}{_f(s.glass_recall, width=7)}{_f(s.pane_recall, width=7)}"
                f"{s.phantoms:>10}{red:>11}{_f(s.error_rate_truth, width=9)}"
            )
        for name, score in (("glass-aware", r.glass_aware), ("planner map", r.planner_map)):
            missed = [k for k, ok in r.glass_aware_targets(score).items() if not ok]
            lines.append(
                f"{'':<14}{name} targets: {'all met' if not missed else 'missed ' + ', '.join(missed)}"
            )
    lines.append(
        "paper-style baseline against the truth: "
        + ", ".join(f"{r.world} {r.baseline_error_truth:.2f} %" for r in results)
        + " (walls the drive never saw are 0 in it)"
    )
    lines.append(
        "echoes from a reflected path (phantom echoes), of all echoes: "
        + ", ".join(f"{r.world} {100 * r.phantom_echo_share:.1f} %" for r in results)
    )
    lines.append(
        "poses the maps were built from, against the true ones (mean / max): "
        + ", ".join(
            f"{r.world} {100 * e.mean_m:.1f} / {100 * e.max_m:.1f} cm, {e.heading_mean_deg:.2f} / "
            f"{e.heading_max_deg:.2f}°"
            for r in results
            for e in (r.pose_error,)
        )
    )
    return "\n".join(lines)


def sweep(results: Sequence[WorldEval], settings: EvalSettings) -> str:
    lines = [
        "Sensitivity to Eq. 2's threshold T (a result cell is 1 where its count > T; baseline at hits > "
        f"{_num(settings.baseline_threshold)})",
        f"{'world':<14}{'T':>5}{'raw %':>8}{'alg %':>8}{'raw % truth':>13}{'alg % truth':>13}"
        f"{'raw ph':>8}{'alg ph':>8}{'raw glass':>11}{'alg glass':>11}",
    ]
    for r in results:
        for i, p in enumerate(r.sweep):
            lines.append(
                f"{r.world if i == 0 else '':<14}{_num(p.threshold):>5}{_f(p.raw.error_rate, width=8)}"
                f"{_f(p.algorithm.error_rate, width=8)}{_f(p.raw.error_rate_truth, width=13)}"
                f"{_f(p.algorithm.error_rate_truth, width=13)}{p.raw.phantoms:>8}{p.algorithm.phantoms:>8}"
                f"{_f(p.raw.glass_recall, width=11)}{_f(p.algorithm.glass_recall, width=11)}"
            )
    lines.append("")
    lines.append(
        f"Sensitivity to the paper-style baseline's threshold Tb (baseline = hits > Tb; results at T = "
        f"{_num(settings.threshold)})"
    )
    lines.append(f"{'world':<14}{'Tb':>5}{'raw %':>8}{'alg %':>8}")
    for r in results:
        for i, p in enumerate(r.baseline_sweep):
            lines.append(
                f"{r.world if i == 0 else '':<14}{_num(p.threshold):>5}{_f(p.raw.error_rate, width=8)}"
                f"{_f(p.algorithm.error_rate, width=8)}"
            )
    return "\n".join(lines)


def readings_table(effects: Sequence[ReadingEffect], results: Sequence[WorldEval]) -> str:
    worlds = [r.world for r in results]
    width = 30
    lines = [
        "How the readings change the result: the algorithm's map with each MapperConfig reading flipped "
        "alone (docs/algorithm.md, Readings #)",
        "per world: Eq. 2 % against the paper-style baseline / against the truth, phantoms (change against "
        "the raw map), glass recall",
        f"{'reading':<34}" + "".join(f"{w:<{width}}" for w in worlds),
        f"{'raw LRF map (unchanged)':<34}" + "".join(f"{_cell(r.raw, math.nan):<{width}}" for r in results),
    ]
    for e in effects:
        lines.append(
            f"{e.label:<34}"
            + "".join(f"{_cell(e.scores[w], e.phantom_reduction[w]):<{width}}" for w in worlds)
        )
    lines.append("")
    lines.extend(f"#{e.reading.entry} {e.reading.field}: {e.value} — {e.what}" for e in effects if e.reading)
    return "\n".join(lines)


def _cell(s: MapScore, reduction: float) -> str:
    # The change in phantoms: −76% = the algorithm has 76 % fewer than the raw map.
    red = "" if not math.isfinite(reduction) else f" ({-100 * reduction:+.0f}%)"
    g = "—" if not math.isfinite(s.glass_recall) else f"{s.glass_recall:.2f}"
    return f"{s.error_rate:5.2f}/{s.error_rate_truth:5.2f} {s.phantoms:>3}{red} {g}"


def alignment_table(results: Sequence[WorldEval]) -> str:
    rows = [r for r in results if r.alignment is not None]
    if not rows:
        return ""
    n = len(rows[0].alignment.offsets) if rows[0].alignment else 0
    lines = [
        f"Sensitivity to the grid's alignment: Eq. 2 over {n} grids shifted by 0, 1/3, 2/3 of a cell in x "
        "and y (min / mean / max)",
        f"{'world':<13}{'raw %':>20}{'alg %':>20}{'raw % truth':>20}{'alg % truth':>20}{'raw ph':>15}"
        f"{'alg ph':>15}{'finding':>10}",
    ]
    for r in rows:
        a = r.alignment
        assert a is not None
        lines.append(
            f"{r.world:<13}{_spread(a.raw_error):>20}{_spread(a.algorithm_error):>20}"
            f"{_spread(a.raw_error_truth):>20}{_spread(a.algorithm_error_truth):>20}"
            f"{_spread(a.raw_phantoms, 0):>15}{_spread(a.algorithm_phantoms, 0):>15}"
            f"{f'{a.finding_holds}/{len(a.offsets)}':>10}"
        )
    return "\n".join(lines)


def _spread(s: Spread, digits: int = 2) -> str:
    return f"{s.low:.{digits}f}/{s.mean:.{digits}f}/{s.high:.{digits}f}"


def text(
    settings: EvalSettings, results: Sequence[WorldEval], readings: Sequence[ReadingEffect] | None
) -> str:
    parts = [header(settings), table3(results), safety(results), sweep(results, settings)]
    align = alignment_table(results)
    if align:
        parts.append(align)
    if readings is not None:
        parts.append(readings_table(readings, results))
    return "\n".join(line.rstrip() for line in "\n\n".join(parts).splitlines()) + "\n"
