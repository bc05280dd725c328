"""`OptimizeConfig.compile`: the optimizer's fixed-shape tensor work through `torch.compile` (inductor),
eager where it cannot run.

Two functions compile: the cost (`TrajectoryCost._evaluate`, with and without its hand-derived
gradient, ~250 small ops per call) and the whole-segment bounds of the feasibility estimate
(`fmlog.optimize.feasibility.segment_bounds`). On CPU the dispatch of small ops, not their arithmetic,
takes most of the time, and inductor fuses them into a few C++ loops (about 2x per cost call for 10
seeds at 128 waypoints). What compiles is the eager code itself, so both paths run the same formulas;
results agree within float tolerance, not bit for bit (fused loops sum in another order).

Warm-up: the first call of each variant (with / without gradient, each collision stride; the seed
axis is dynamic, so the seed count does not add variants) compiles: 45-60 s for a plan's variants
in a fresh process on 2 cores, 10-15 s once inductor's on-disk cache (`TORCHINDUCTOR_CACHE_DIR`,
default under the temp dir) holds them. Worth it for many plans of one length in one process (`eval`,
benchmarks), not for one `fmlog plan`; hence off by default. Not for sessions either: their plans
change length every tick, and each new length can fail a shape guard and recompile. Compiled results
are bit-identical from process to process at the same thread count, as eager ones are, so replays
stay exact.

Without a C++ compiler (inductor's `cpp.cxx`, default g++), or for a function that fails to compile,
the optimizer runs eager, with one warning that says why.
"""

from __future__ import annotations

import shutil
import warnings

import torch

_STATE: dict = {"fns": {}, "broken": {}, "machine": ()}  # compiled per eager function; why one cannot compile; the
# machine's reason (() = not looked at yet, None = it can compile)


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

        # The variants (gradient or not, two strides, the seed count of 1, the unknown-space terms on or off)
        # can outnumber dynamo's default of 8 compiled versions per function.
        torch._dynamo.config.cache_size_limit = max(torch._dynamo.config.cache_size_limit, 64)
        _STATE["fns"][eager] = torch.compile(eager, dynamic=None, fullgraph=True)
    return _STATE["fns"][eager]


def call(eager, *args, batch: torch.Tensor, seed_axes: tuple = ()):
    """`eager(*args)` through torch.compile, `batch` (an argument) dynamic in its first axis (the seed count,
    so it adds no variants), and so is every (tensor, axis) of `seed_axes` (the other arguments that carry
    the seed axis: dynamo needs all of them marked, or it finds the count constrained); eager, with one
    warning that says why, where compiling cannot work."""
    if _STATE["machine"] == ():
        _STATE["machine"] = compiler_problem()
        if _STATE["machine"] is not None:
            _warn(_STATE["machine"])
    if _STATE["machine"] is not None or eager in _STATE["broken"]:
        return eager(*args)
    try:
        fn = _compiled(eager)
        if batch.shape[0] > 1:  # dynamo specializes a count of 1 anyway
            torch._dynamo.mark_dynamic(batch, 0)
            for t, axis in seed_axes:
                torch._dynamo.mark_dynamic(t, axis)
        return fn(*args)
    except Exception as e:  # noqa: BLE001 - compiling failed, or the function itself raised: eager tells which
        out = eager(*args)  # an error of the function itself raises here, as it does without compile
        why = f"{type(e).__name__}: {str(e).splitlines()[0] if str(e) else ''}"
        _STATE["broken"][eager] = why
        _warn(f"{eager.__qualname__}: {why}")
        return out


def _warn(why: str) -> None:
    warnings.warn(f"OptimizeConfig.compile: the optimizer runs eager ({why})", RuntimeWarning, stacklevel=3)
