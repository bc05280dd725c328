"""Fit the optimizer's sphere model to the collision capsules.

For a capsule of radius r and axis length L, n spheres of radius R = r + delta centred evenly on
the axis (ends included) cover the capsule exactly when the spacing s = L / (n - 1) satisfies
(s / 2)^2 + r^2 <= R^2. We pick, per capsule, the smallest n for the overshoot budget delta; the
largest overshoot is then delta (at the axis ends, where a sphere of radius R caps a hemisphere
of radius r).
"""

from __future__ import annotations

import math

import numpy as np

from fmlog.robot.geometry import CAPSULES, SPHERE_MAX_OVERSHOOT_M, Capsule


def fit_capsule(c: Capsule, overshoot_m: float) -> tuple[np.ndarray, float]:
    """Centres (n, 3) [m] in the capsule's link frame and the common radius [m]."""
    p0, p1 = np.asarray(c.p0_m), np.asarray(c.p1_m)
    length = float(np.linalg.norm(p1 - p0))
    radius = c.radius_m + overshoot_m
    max_spacing = 2.0 * math.sqrt(radius**2 - c.radius_m**2)
    n = max(1, math.ceil(length / max_spacing - 1e-9) + 1) if length > 0 else 1
    t = np.linspace(0.0, 1.0, n) if n > 1 else np.array([0.5])
    return p0 + t[:, None] * (p1 - p0), radius


def fit_sphere_model(overshoot_m: float = SPHERE_MAX_OVERSHOOT_M) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The whole arm's sphere model.

    Returns link_index (K,) int64, centre_link_m (K, 3), radius_m (K,).
    """
    links, centres, radii = [], [], []
    for cap in CAPSULES:
        c, r = fit_capsule(cap, overshoot_m)
        links += [cap.link] * len(c)
        centres.append(c)
        radii += [r] * len(c)
    return np.array(links, dtype=np.int64), np.concatenate(centres), np.array(radii)
