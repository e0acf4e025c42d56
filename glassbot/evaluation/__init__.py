"""The paper's experiment in simulation: section 6.2's drives, Table 3's maps, Eq. 2 against two baselines.

`record_drive` casts the simulated LMS100 along a world's scripted drive; `build_map` feeds a recording
to a mapper the way the daemon does (sensor pose = robot ⊕ mount, `moved` from the `MotionGate`);
`evaluate_world` builds the raw-LRF map, the algorithm's map and the paper-style baseline and scores
them; `readings_effect` flips each debatable reading of the pseudo-code one at a time. Pure code:
`glassbot eval` (glassbot/commands/eval.py) only parses arguments and prints what these return.
"""

from glassbot.evaluation.evaluate import (
    PAPER_TABLE3,
    EvalSettings,
    GridMaps,
    WorldEval,
    WorldRuns,
    eval_grid,
    evaluate_runs,
    evaluate_world,
    room_window,
    simulate_world,
)
from glassbot.evaluation.readings import READINGS, Reading, readings_effect
from glassbot.evaluation.simulate import Recording, build_map, record_drive

__all__ = [
    "PAPER_TABLE3",
    "READINGS",
    "EvalSettings",
    "GridMaps",
    "Reading",
    "Recording",
    "WorldEval",
    "WorldRuns",
    "build_map",
    "eval_grid",
    "evaluate_runs",
    "evaluate_world",
    "readings_effect",
    "record_drive",
    "room_window",
    "simulate_world",
]
