"""Seed stage: initializers that turn (cloud, start, goal) into seed trajectories for the optimizer.

Data flow: reconstruct -> **seed** -> optimize. `make_initializer(name)` gives `linear`,
`linear-batch`, `transformer`, `transformer-batch` or `fm-K` (the names: `fmlog.seed.registry`);
`sample(cond, S, generator)` returns a `SeedResult` (S, T=128, D=6) [rad]. Networks, training and
checkpoints live in sibling modules. The names below are resolved on first use, so the registry
(`fmlog.seed.registry`) imports without torch.
"""

from __future__ import annotations

from fmlog.lazy import lazy_exports

_EXPORTS = {
    **{n: "fmlog.seed.interface" for n in ("Initializer", "SeedCondition", "SeedResult")},
    **{n: "fmlog.seed.factory" for n in ("CHECKPOINT_ROOT", "checkpoint_folder", "make_initializer")},
    **{n: "fmlog.seed.registry" for n in ("INITIALIZERS", "INITIALIZER_NAMES", "InitializerSpec", "initializer_spec")},
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
