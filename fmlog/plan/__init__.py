"""The planning room, and the one-call API: `fmlog.plan(...)` plans one problem.

`fmlog.plan` is both things at once. As a package it holds the pipeline of one plan: `plan`
(perceive, seed and optimize, each stage's result handed to the recorder), `pose_goal`, `run_dir`
(the run folder), `plan_run` (a plan into a folder), `replay`, `rows`, `payloads`, `rng`, `limits`,
and the public API `api` (`Plan`, `replay`, `load_problem`) with `sensor` (`Perception` from one's
own points or depth). Called, it is `fmlog.plan.api.plan`:

    import fmlog
    result = fmlog.plan(fmlog.load_problem("problem.json"), init="fm-2")   # -> fmlog.Plan

The call is the package's own (its module class has a `__call__`), so `fmlog.plan.run_dir` and the
other submodules stay reachable as attributes whatever was imported first.
"""

from __future__ import annotations

import sys
import types


class _PlanPackage(types.ModuleType):
    """The module type of `fmlog.plan`: a package that can be called (PEP 549's pattern: a module
    whose `__class__` is a ModuleType subclass)."""

    def __call__(self, *args, **kwargs):
        """`fmlog.plan.api.plan(*args, **kwargs)`; see its docstring (`help(fmlog.plan.api.plan)`)."""
        from fmlog.plan.api import plan

        return plan(*args, **kwargs)

    @property
    def __signature__(self):
        """`inspect.signature(fmlog.plan)` is the call's own (loaded on first use)."""
        import inspect

        from fmlog.plan.api import plan

        return inspect.signature(plan)


sys.modules[__name__].__class__ = _PlanPackage
