"""Path shortcutting for the expert: the planner's jagged joint path made shorter, deterministically.

Between RRT-Connect (`planner`) and B-spline smoothing (`smoothing`). Two passes, both through the
caller's edge validator (batched along the edge, so one call per tried shortcut): a greedy vertex
pass (from each kept vertex, jump to the farthest later vertex reachable in a straight line) and
`rounds` partial shortcuts between two random points of the path, drawn from the caller's
`np.random.Generator` (OMPL's partial shortcut, with a seeded generator and a fixed number of
tries instead of a time limit).
"""

from __future__ import annotations

from typing import Callable

import numpy as np

MotionValid = Callable[[np.ndarray, np.ndarray], bool]


def reduce_vertices(path_rad: np.ndarray, motion_valid: MotionValid) -> np.ndarray:
    """(P, D) -> (P', D), P' <= P: keep a vertex only where no straight edge skips it."""
    out, i, n = [path_rad[0]], 0, len(path_rad)
    while i < n - 1:
        j = n - 1
        while j > i + 1 and not motion_valid(path_rad[i], path_rad[j]):
            j -= 1
        out.append(path_rad[j])
        i = j
    return np.stack(out)


def _point_at(path_rad: np.ndarray, cum: np.ndarray, s: float) -> tuple[int, np.ndarray]:
    """The segment index k and the configuration at arc length s (cum: (P,) cumulative lengths)."""
    k = int(np.clip(np.searchsorted(cum, s, side="right") - 1, 0, len(path_rad) - 2))
    span = cum[k + 1] - cum[k]
    t = 0.0 if span <= 0 else (s - cum[k]) / span
    return k, path_rad[k] + t * (path_rad[k + 1] - path_rad[k])


def partial_shortcuts(path_rad: np.ndarray, motion_valid: MotionValid, rng: np.random.Generator,
                      rounds: int) -> np.ndarray:
    """`rounds` tries to replace the stretch between two random points of the path by a straight edge."""
    path = np.asarray(path_rad, dtype=float)
    for _ in range(rounds):
        cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(path, axis=0), axis=1))])
        if len(path) < 3 or cum[-1] <= 0:
            break
        a, b = np.sort(rng.uniform(0.0, cum[-1], 2))
        ka, qa = _point_at(path, cum, a)
        kb, qb = _point_at(path, cum, b)
        if kb <= ka:  # both on one segment: nothing to gain
            continue
        if motion_valid(qa, qb):
            path = np.concatenate([path[: ka + 1], qa[None], qb[None], path[kb + 1:]])
    keep = np.concatenate([[True], np.linalg.norm(np.diff(path, axis=0), axis=1) > 1e-9])
    return path[keep]


def shortcut_path(path_rad: np.ndarray, motion_valid: MotionValid, rng: np.random.Generator,
                  rounds: int = 30) -> np.ndarray:
    """(P, D) [rad] -> a shorter valid path with the same end points: vertices, partial, vertices."""
    path = reduce_vertices(np.asarray(path_rad, dtype=float), motion_valid)
    path = partial_shortcuts(path, motion_valid, rng, rounds)
    return reduce_vertices(path, motion_valid)
