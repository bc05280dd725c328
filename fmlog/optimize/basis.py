"""Time parametrisation of the optimized trajectories: clamped cubic B-spline control points.

q (T, D) = B (T, C) @ c (C, D). The spline is clamped, so q_0 = c_0 (held at the start) and
q_{T-1} = c_{C-1} (held at the goal by the optimizer). C = T gives the identity (every waypoint is a variable).
"""

from __future__ import annotations

import numpy as np
import torch
from scipy.interpolate import BSpline


def bspline_basis(num_waypoints: int, num_control_points: int) -> np.ndarray:
    """(T, C) float64 design matrix of a clamped uniform cubic B-spline sampled at T uniform times."""
    T, C = num_waypoints, num_control_points
    if C == 0 or C >= T:
        return np.eye(T)
    interior = np.linspace(0.0, 1.0, C - 2)[1:-1]
    knots = np.concatenate([np.zeros(4), interior, np.ones(4)])
    x = np.linspace(0.0, 1.0, T)
    B = BSpline.design_matrix(x, knots, 3).toarray()
    B[-1] = 0.0
    B[-1, -1] = 1.0  # the design matrix at x = 1 is exact up to round-off; make it exact
    return B


def fit_free_points(B: np.ndarray) -> np.ndarray:
    """(C-2, T) least-squares map from (q - B[:, 0] start - B[:, -1] goal) to the free points c_1..c_{C-2}."""
    return np.linalg.pinv(B[:, 1:-1])


def along_time(M: torch.Tensor, q: torch.Tensor) -> torch.Tensor:
    """A linear map of the time axis applied to every seed: M (R, T), q (S, T, D) -> (S, R, D), contiguous.

    The same as `M @ q`, as one (R, T) x (T, S*D) product: torch broadcasts a 2-D left operand by
    copying it once per seed and running S small products, ~5x slower for the cost's (378, 128)
    difference matrix and 10 seeds (`benchmarks/bench_optimize.py --only kernels`)."""
    S, T, D = q.shape
    return (M @ q.transpose(0, 1).reshape(T, S * D)).view(M.shape[0], S, D).transpose(0, 1).contiguous()
