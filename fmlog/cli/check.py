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
    parser.add_argument("problem", type=Path, metavar="PROBLEM", help="problem JSON (see docs/problem_format.md)")
    parser.add_argument("trajectory", type=Path, metavar="TRAJ", help="trajectory .npy, shape (T, 6) [rad]")
    parser.add_argument("--dt", type=float, default=DEFAULT_DT_S, help="time between waypoints [s]")


MAX_WAYPOINTS = 100_000  # a trajectory longer than this is not one motion (and would take hours to check)


def load_trajectory(path: Path) -> np.ndarray:
    """A (T, 6) float trajectory from .npy; ProblemError naming the file otherwise.

    Bounded before the data is read: a regular file of at most 16 MiB (`fmlog.inputs.read_file`), and
    the .npy header's dtype and shape checked first (a header may claim any shape)."""
    import io

    from fmlog.inputs import read_file
    from fmlog.outputs import shown

    data = read_file(path, "trajectory .npy file", ProblemError)
    if data[:4] == b"PK\x03\x04":  # np.load would return an archive for .npz content, whatever the name
        raise ProblemError(f"{shown(path)}: holds an .npz archive, not one .npy array; save the (T, 6) trajectory "
                           f"with np.save")
    buf = io.BytesIO(data)
    try:
        version = np.lib.format.read_magic(buf)
        read_header = {(1, 0): np.lib.format.read_array_header_1_0, (2, 0): np.lib.format.read_array_header_2_0}
        if version not in read_header:
            raise ValueError(f".npy format version {version[0]}.{version[1]}; np.save writes 1.0 or 2.0")
        shape, fortran, dtype = read_header[version](buf, max_header_size=10_000)
    except (ValueError, EOFError, SyntaxError, KeyError, TypeError) as e:
        why = "empty file" if not data else shown(str(e).splitlines()[0] if str(e) else type(e).__name__)
        raise ProblemError(f"{shown(path)}: not a readable .npy array ({why})") from None
    if dtype.hasobject or dtype.kind not in "iuf":
        raise ProblemError(f"{shown(path)}: dtype {shown(dtype)}; a trajectory must be real numbers (int or float), "
                           f"not {'complex' if dtype.kind == 'c' else shown(repr(dtype.kind))} values")
    if len(shape) != 2 or shape[1] != 6 or shape[0] < 1 or shape[0] > MAX_WAYPOINTS:
        raise ProblemError(f"{shown(path)}: shape {shown(shape)}; expected (T, 6) [rad] with 1 <= T <= {MAX_WAYPOINTS}")
    need = shape[0] * shape[1] * dtype.itemsize
    if len(data) - buf.tell() != need:
        raise ProblemError(f"{shown(path)}: its header says shape {shape} of {dtype} ({need:,} bytes of data), "
                           f"but {len(data) - buf.tell():,} bytes follow it")
    arr = np.frombuffer(data, dtype=dtype, count=shape[0] * shape[1], offset=buf.tell())
    arr = arr.reshape(shape, order="F" if fortran else "C")
    if not np.all(np.isfinite(arr)):
        raise ProblemError(f"{shown(path)}: contains NaN or infinite values")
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
