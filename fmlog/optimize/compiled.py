"""`OptimizeConfig.compile`: the trajectory cost through `torch.compile` (inductor), eager where it cannot run.

The cost (`TrajectoryCost.evaluate`, with and without its hand-derived gradient) is ~250 small ops
per call; on CPU their dispatch, not their arithmetic, takes most of the time, and inductor fuses
them into a few C++ loops (about 2x per call for 10 seeds at 128 waypoints). What compiles is the
eager method itself, so both paths run the same formulas; results agree within float tolerance,
not bit for bit (fused loops sum in another order).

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

_STATE: dict = {"fn": None, "failed": None}


def compiler_problem() -> str | None:
    """Why inductor cannot compile on this machine (None when it can)."""
    from torch._inductor import config

    names = [c for c in config.cpp.cxx if c]
    if not any(shutil.which(c) for c in names):
        return f"no C++ compiler found (torch._inductor.config.cpp.cxx = {names}); install g++ or set CXX"
    return None


def _compiled(eager):
    if _STATE["fn"] is None:
        import torch._dynamo

        # The variants (gradient or not, two strides, static then dynamic seed count, two field kinds)
        # outnumber dynamo's default of 8 compiled versions per function.
        torch._dynamo.config.cache_size_limit = max(torch._dynamo.config.cache_size_limit, 64)
        _STATE["fn"] = torch.compile(eager, dynamic=None, fullgraph=True)
    return _STATE["fn"]


def evaluate(cost, eager, q: torch.Tensor, time_stride: int, with_grad: bool):
    """`eager(cost, q, time_stride, with_grad)` through torch.compile, or eager after a warned failure."""
    if _STATE["failed"] is None:  # not known yet whether this machine compiles
        problem = compiler_problem()
        if problem is not None:
            _fail(problem)
    if _STATE["failed"]:
        return eager(cost, q, time_stride, with_grad)
    try:
        fn = _compiled(eager)
        if q.shape[0] > 1:  # one kernel for every seed count (dynamo specializes a count of 1 anyway)
            torch._dynamo.mark_dynamic(q, 0)
        out = fn(cost, q, time_stride, with_grad)
    except Exception as e:  # noqa: BLE001 - a compiler failure falls back to the same eager formulas
        if _STATE["failed"] is False:  # it compiled before: an error of the cost itself, not of the compiler
            raise
        _fail(f"{type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}")
        return eager(cost, q, time_stride, with_grad)
    _STATE["failed"] = False
    return out


def _fail(why: str) -> None:
    _STATE["failed"] = why
    warnings.warn(f"OptimizeConfig.compile: the cost runs eager ({why})", RuntimeWarning, stacklevel=3)
