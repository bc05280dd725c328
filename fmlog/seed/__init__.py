"""Seed stage: initializers that turn (cloud, start, goal) into seed trajectories for the optimizer.

Data flow: reconstruct -> **seed** -> optimize. `make_initializer(name)` gives `linear`,
`linear-batch`, `transformer`, `transformer-batch` or `fm-K`; `sample(cond, S, generator)` returns
a `SeedResult` (S, T=128, D=6) [rad]. Networks, training and checkpoints live in sibling modules
and are imported lazily (torch only when a learned initializer is built).
"""

from fmlog.seed.interface import (  # noqa: F401
    CHECKPOINT_ROOT,
    Initializer,
    SeedCondition,
    SeedResult,
    make_initializer,
)
