"""Seed stage: initializers that turn (cloud, start, goal) into seed trajectories for the optimizer.

Data flow: reconstruct -> **seed** -> optimize. `make_initializer(name)` gives `linear`,
`linear-batch`, `transformer`, `transformer-batch` or `fm-K` (the names: `fmlog.seed.registry`);
`sample(cond, S, generator)` returns a `SeedResult` (S, T=128, D=6) [rad]. Networks, training and
checkpoints live in sibling modules. The names below are resolved on first use, so the registry
(`fmlog.seed.registry`) imports without torch.
"""

from __future__ import annotations

import importlib

_EXPORTS = {
    **{n: "fmlog.seed.interface" for n in ("CHECKPOINT_ROOT", "Initializer", "SeedCondition", "SeedResult",
                                           "make_initializer")},
    **{n: "fmlog.seed.registry" for n in ("INITIALIZERS", "INITIALIZER_NAMES", "InitializerSpec", "initializer_spec")},
}
__all__ = sorted(_EXPORTS)


def __getattr__(name: str):
    if name not in _EXPORTS:
        raise AttributeError(f"module 'fmlog.seed' has no attribute {name!r}")
    value = getattr(importlib.import_module(_EXPORTS[name]), name)
    globals()[name] = value
    return value


def __dir__():
    return __all__
