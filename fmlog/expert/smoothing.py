"""B-spline smoothing of a piecewise-linear joint path into a fixed-length, time-scaled trajectory.

The path is densified, fitted with a cubic smoothing B-spline (scipy.interpolate.splprep) in joint
space, parameterized by arc length, and resampled at T waypoints along a minimum-jerk time scaling
s(t) = 10 t^3 - 15 t^4 + 6 t^5, so the trajectory starts and ends at rest.
"""

from __future__ import annotations

import numpy as np
from scipy import interpolate

from fmlog.scene.types import NUM_WAYPOINTS


def _densify(path_rad: np.ndarray, step_rad: float) -> np.ndarray:
    out = [path_rad[:1]]
    for a, b in zip(path_rad[:-1], path_rad[1:]):
        n = max(1, int(np.ceil(np.max(np.abs(b - a)) / step_rad)))
        t = np.linspace(0.0, 1.0, n + 1)[1:, None]
        out.append(a + t * (b - a))
    return np.concatenate(out)


def min_jerk_profile(num_waypoints: int) -> np.ndarray:
    """(T,) phase in [0, 1] with zero velocity and acceleration at both ends."""
    t = np.linspace(0.0, 1.0, num_waypoints)
    return 10 * t**3 - 15 * t**4 + 6 * t**5


def smooth_path(
    path_rad: np.ndarray, num_waypoints: int = NUM_WAYPOINTS, smoothing: float = 1e-3, densify_step_rad: float = 0.05
) -> np.ndarray:
    """Smooth a waypoint path.

    path_rad: (P, D) [rad], P >= 2, first = start, last = goal  ->  (num_waypoints, D) [rad] with the
    exact start and goal at the ends.
    """
    path_rad = np.asarray(path_rad, dtype=np.float64)
    dense = _densify(path_rad, densify_step_rad)
    seg = np.linalg.norm(np.diff(dense, axis=0), axis=1)
    keep = np.concatenate([[True], seg > 1e-9])
    dense = dense[keep]
    phase = min_jerk_profile(num_waypoints)
    if len(dense) < 4:
        traj = path_rad[0] + phase[:, None] * (path_rad[-1] - path_rad[0])
    else:
        u = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(dense, axis=0), axis=1))])
        u /= u[-1]
        w = np.ones(len(dense))
        w[[0, -1]] = 1e3  # pin the ends
        tck, _ = interpolate.splprep(dense.T, u=u, w=w, k=3, s=smoothing * len(dense))
        # Re-parameterize by the arc length of the fitted spline, then apply the time scaling.
        fine = np.linspace(0.0, 1.0, 2048)
        pts = np.stack(interpolate.splev(fine, tck), axis=1)
        arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
        arc /= arc[-1]
        u_of_phase = np.interp(phase, arc, fine)
        traj = np.stack(interpolate.splev(u_of_phase, tck), axis=1)
    traj[0], traj[-1] = path_rad[0], path_rad[-1]
    return traj
