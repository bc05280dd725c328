"""`fmlog check PROBLEM.json TRAJ.npy [--dt S]`: print the ground-truth verdict as JSON.

Exit 0 whenever the check ran, whatever the verdict; bad input (missing file, malformed JSON,
wrong trajectory shape) raises a `ProblemError`, which the CLI prints as one line with exit 2.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from fmlog.check.checker import check
from fmlog.check.config import DEFAULT_DT_S, CheckConfig
from fmlog.errors import ProblemError


def add_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("problem", type=Path, help="problem JSON (see docs/problem_format.md)")
    parser.add_argument("trajectory", type=Path, help="trajectory .npy, shape (T, 6) [rad]")
    parser.add_argument("--dt", type=float, default=DEFAULT_DT_S, help=f"time between waypoints [s] (default {DEFAULT_DT_S})")


MAX_WAYPOINTS = 100_000  # a trajectory longer than this is not one motion (and would take hours to check)


def load_trajectory(path: Path) -> np.ndarray:
    """A (T, 6) float trajectory from .npy; ProblemError naming the file otherwise."""
    try:
        arr = np.load(path, allow_pickle=False)
    except FileNotFoundError:
        raise ProblemError(f"{path}: no such file") from None
    except (ValueError, OSError) as e:
        raise ProblemError(f"{path}: not a readable .npy array ({str(e).splitlines()[0]})") from None
    if not isinstance(arr, np.ndarray):  # np.load returns an archive for .npz content, whatever the name
        kind = "an .npz archive" if isinstance(arr, np.lib.npyio.NpzFile) else type(arr).__name__
        raise ProblemError(f"{path}: holds {kind}, not one .npy array; save the (T, 6) trajectory with np.save")
    if arr.dtype.kind not in "iuf":
        raise ProblemError(f"{path}: dtype {arr.dtype}; a trajectory must be real numbers (int or float), "
                           f"not {'complex' if arr.dtype.kind == 'c' else arr.dtype.kind!r} values")
    if arr.ndim != 2 or arr.shape[1] != 6 or arr.shape[0] < 1 or arr.shape[0] > MAX_WAYPOINTS:
        raise ProblemError(f"{path}: shape {arr.shape}; expected (T, 6) [rad] with 1 <= T <= {MAX_WAYPOINTS}")
    if not np.all(np.isfinite(arr)):
        raise ProblemError(f"{path}: contains NaN or infinite values")
    return arr.astype(np.float64)


def run(args: argparse.Namespace) -> int:
    from fmlog.check import configs_in_collision
    from fmlog.scene.io import load_problem

    problem = load_problem(args.problem, in_collision=configs_in_collision)
    traj = load_trajectory(args.trajectory)
    from fmlog.errors import ConfigError

    try:
        config = CheckConfig(dt_s=args.dt)
    except ConfigError as e:
        raise ProblemError(f"--dt: {e}") from None
    print(check(problem, traj, config).to_json())
    return 0
