"""Batched trajectory optimization: seeds (S, T, D) from an initializer -> optimized trajectories.

Between `seed` and `check` in the data flow. A cuRobo-like cost (goal, smoothness, sphere-model
collision against a `fmlog.field` SDF, self-collision, limits) is minimized per seed by a few
MPPI particle steps followed by a batched L-BFGS with a per-seed line search, on CPU or CUDA.
"""

from fmlog.optimize.config import OptimizeConfig  # noqa: F401
from fmlog.optimize.cost import TrajectoryCost  # noqa: F401
from fmlog.optimize.optimize import optimize  # noqa: F401
from fmlog.optimize.result import IterRecord, OptimizeResult, Snapshot  # noqa: F401
