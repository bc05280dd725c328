"""Typed payloads of the planner's array messages: one definition shared by the writer and the reader.

The plan-inputs message (`tp.PLAN_INPUTS`, an fmlog.ArrayBundle) holds what `fmlog replay` needs to re-run
seeding and optimization. `plan.seed_and_optimize` builds a `PlanInputs` and records
`rec.arrays(tp.PLAN_INPUTS, inputs.attrs(), **inputs.arrays())`; `replay` reads it back with
`PlanInputs.from_bundle(attrs, arrays, num_seeds)`, which also reads recordings written before the
pose-goal fields existed (one goal, every seed aimed at it, `num_seeds` seeds). Built like
`fmlog.plan.rows`: light (numpy only), frozen dataclasses, shapes and units in the field comments.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from fmlog.errors import RecordingError
from fmlog.record import topics as tp


@dataclass(frozen=True)
class PlanInputs:
    """What replay needs of one plan: start, goals, the conditioning cloud, the seeds and their RNG streams."""

    init: str  # the initializer's name
    stage_seeds: dict  # {stage: int} of `StageSeeds.as_dict()`
    seed_counts: tuple[int, ...] | None  # seeds per goal (a pose goal's IK solutions), None: one goal
    start_rad: np.ndarray  # (6,) [rad]
    goals_rad: np.ndarray  # (G, 6) [rad] the goal configurations (G = 1: a joint goal)
    seed_goal: np.ndarray  # (S,) int, the goal each seed aims at
    points: np.ndarray  # (N, 4) float32: xyz [m] in base_link + label, the seeds' condition
    seeds_rad: np.ndarray  # (S, T, D) float32 [rad], the seeds handed to the optimizer

    def attrs(self) -> dict:
        return {"init": self.init, "stage_seeds": dict(self.stage_seeds),
                "seed_counts": list(self.seed_counts) if self.seed_counts is not None else None}

    def arrays(self) -> dict[str, np.ndarray]:
        """The recorded arrays; `goal_rad` (= goals_rad[0]) too, for readers older than `goals_rad`."""
        return {"start_rad": np.asarray(self.start_rad), "goal_rad": self.goals_rad[0], "goals_rad": self.goals_rad,
                "seed_goal": self.seed_goal, "points": self.points, "seeds_rad": self.seeds_rad}

    def counts(self, num_seeds: int) -> list[int]:
        """Seeds per goal: `seed_counts`, or all `num_seeds` at the one goal."""
        return list(self.seed_counts) if self.seed_counts else [int(num_seeds)]

    @classmethod
    def from_bundle(cls, attrs: dict, arrays: dict, where: str = "recording") -> PlanInputs:
        """The payload of a recorded plan-inputs message (attrs, arrays of its bundle). A recording from
        before pose goals has no goals_rad / seed_goal / seed_counts: one goal, every seed aimed at it."""
        missing = [k for k in ("start_rad", "goal_rad", "points", "seeds_rad") if k not in arrays]
        missing += [k for k in ("init", "stage_seeds") if k not in attrs]
        if missing:
            raise RecordingError(f"{where}: the {tp.PLAN_INPUTS} message lacks {missing}; it holds arrays "
                                 f"{sorted(arrays)} and attrs {sorted(attrs)}")
        seeds = arrays["seeds_rad"]
        counts = attrs.get("seed_counts")
        return cls(init=str(attrs["init"]), stage_seeds=dict(attrs["stage_seeds"]),
                   seed_counts=tuple(int(c) for c in counts) if counts else None,
                   start_rad=arrays["start_rad"],
                   goals_rad=arrays["goals_rad"] if "goals_rad" in arrays else arrays["goal_rad"][None],
                   seed_goal=arrays["seed_goal"] if "seed_goal" in arrays else np.zeros(len(seeds), dtype=np.int64),
                   points=arrays["points"], seeds_rad=seeds)
