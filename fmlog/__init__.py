"""fmlog: Flow-Matching-seeded, batched trajectory optimization for a UR5e, recorded end to end.

Data flow (one package per stage):

    scene -> render -> segment -> reconstruct -> seed -> optimize -> check
       \\______________ every result -> record -> analyze (Polars)

The public API is one call, `fmlog.plan(...)` (`fmlog.plan.api.plan`; the package `fmlog.plan` is callable)::

    import fmlog
    plan = fmlog.plan(fmlog.load_problem("problem.json"), init="fm-2")   # -> fmlog.Plan
    plan.save("recordings/run1"); fmlog.replay("recordings/run1")
    fmlog.plan(start_rad, goal_rad, perception=fmlog.Perception.from_points(xyz_m, labels))

`import fmlog` stays light: these names, and heavy libraries, load on first use.
"""

__version__ = "0.1.0"

from fmlog.errors import (  # noqa: F401
    CheckpointError,
    ConfigError,
    FmlogError,
    PerceptionError,
    PlanningError,
    ProblemError,
    RecordingError,
)
from fmlog.lazy import lazy_exports

_ERRORS = ("CheckpointError", "ConfigError", "FmlogError", "PerceptionError", "PlanningError", "ProblemError",
           "RecordingError")
_EXPORTS = {
    **{n: "fmlog.plan.api" for n in ("replay", "load_problem", "Plan", "SeedOutcome")},
    "Perception": "fmlog.plan.sensor",
    "PlanConfig": "fmlog.plan.plan",
    "Problem": "fmlog.scene.types",
}
__all__ = sorted([*_EXPORTS, *_ERRORS, "__version__", "plan"])
_lazy_getattr, _dir = lazy_exports(__name__, _EXPORTS)


def __getattr__(name: str):
    if name == "plan":  # the planning package, which is also the one call (`fmlog/plan/__init__.py`)
        import importlib

        return importlib.import_module("fmlog.plan")
    return _lazy_getattr(name)


def __dir__():
    return sorted({*_dir(), *_ERRORS, "__version__", "plan"})
