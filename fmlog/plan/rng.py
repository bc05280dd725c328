"""Per-stage random streams derived from one run seed (recorded with the run)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

STREAMS = ("render", "segment", "seed", "optimize", "ik")  # appended streams leave the earlier ones unchanged


@dataclass(frozen=True)
class StageSeeds:
    """Integer seeds for each stage's generator, derived from `run_seed` by numpy's SeedSequence."""

    run_seed: int
    render: int
    segment: int
    seed: int
    optimize: int
    ik: int

    @classmethod
    def derive(cls, run_seed: int) -> "StageSeeds":
        children = np.random.SeedSequence(int(run_seed)).spawn(len(STREAMS))
        ints = [int(c.generate_state(1, dtype=np.uint32)[0]) for c in children]
        return cls(int(run_seed), *ints)

    def numpy(self, stream: str) -> np.random.Generator:
        return np.random.default_rng(getattr(self, stream))

    def torch(self, stream: str) -> torch.Generator:
        return torch.Generator().manual_seed(getattr(self, stream))

    def as_dict(self) -> dict[str, int]:
        return {"run_seed": self.run_seed, **{s: getattr(self, s) for s in STREAMS}}
