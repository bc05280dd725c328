"""`OptimizeConfig.compile`: the optimizer's fixed-shape tensor work through `torch.compile` (inductor),
eager where it cannot run.

Two functions compile: the cost (`TrajectoryCost._evaluate`, with and without its hand-derived
gradient, ~250 small ops per call) and the whole-segment bounds of the feasibility estimate
(`fmlog.optimize.feasibility.segment_bounds`). On CPU the dispatch of small ops, not their arithmetic,
takes most of the time, and inductor fuses them into a few C++ loops (about 2x per cost call for 10
seeds at 128 waypoints). What compiles is the eager code itself, so both paths run the same formulas;
results agree within float tolerance, not bit for bit (fused loops sum in another order).

Warm-up: the first call of each variant (with / without gradient, each collision stride; the seed
axis is dynamic, so the seed count does not add variants) compiles, ~20-50 s
on 2 cores, cached on disk by inductor (`TORCHINDUCTOR_CACHE_DIR`, default under the temp dir), so
a later process takes a few seconds. Worth it for many plans in one process (`eval`, `generate`,
sessions, benchmarks), not for one `fmlog plan`; hence off by default.

Without a C++ compiler (inductor's `cpp.cxx`, default g++) or when compiling fails, the cost runs
eager, with one warning that says why.
"""

from __future__ import annotations

import shutil
import warnings

import torch

_STATE: dict = {"fns": {}, "failed": None}  # compiled function per eager one; why compiling fails (False: it works)


def compiler_problem() -> str | None:
    """Why inductor cannot compile on this machine (None when it can)."""
    from torch._inductor import config

    names = [c for c in config.cpp.cxx if c]
    if not any(shutil.which(c) for c in names):
        return f"no C++ compiler found (torch._inductor.config.cpp.cxx = {names}); install g++ or set CXX"
    return None


def _compiled(eager):
    if eager not in _STATE["fns"]:
        import torch._dynamo

        # The variants (gradient or not, two strides, two field kinds, the seed count of 1) outnumber
        # dynamo's default of 8 compiled versions per function.
        torch._dynamo.config.cache_size_limit = max(torch._dynamo.config.cache_size_limit, 64)
        _STATE["fns"][eager] = torch.compile(eager, dynamic=None, fullgraph=True)
    return _STATE["fns"][eager]


def call(eager, *args, batch: torch.Tensor):
    """`eager(*args)` through torch.compile, `batch` (an argument) dynamic in its first axis (the seed count,
    so it adds no variants); eager, with one warning that says why, where compiling cannot work."""
    if _STATE["failed"] is None:  # not known yet whether this machine compiles
        problem = compiler_problem()
        if problem is not None:
            _fail(problem)
    if _STATE["failed"]:
        return eager(*args)
    try:
        fn = _compiled(eager)
        if batch.shape[0] > 1:  # dynamo specializes a count of 1 anyway
            torch._dynamo.mark_dynamic(batch, 0)
        out = fn(*args)
    except Exception as e:  # noqa: BLE001 - a compiler failure falls back to the same eager formulas
        if _STATE["failed"] is False:  # it compiled before: an error of the function itself, not of the compiler
            raise
        _fail(f"{type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}")
        return eager(*args)
    _STATE["failed"] = False
    return out


def _fail(why: str) -> None:
    _STATE["failed"] = why
    warnings.warn(f"OptimizeConfig.compile: the optimizer runs eager ({why})", RuntimeWarning, stacklevel=3)
