"""Commands the robot executes in a session: limits, the stop trajectory, blending and retiming.

Part of the closed loop (`fmlog.session.loop`): the robot follows a command, waypoints `dt_s` apart
starting at its current configuration. Everything here is numpy on (N, 6) [rad] arrays.

The stop trajectory (`stop_trajectory`) brakes along the current command's path: with C(s) the
command as a piecewise-linear path in time s [s] (held at its last waypoint), the robot follows
q(tau) = C(s(tau)) with s'(tau) = 1 - m(tau / T_stop), m(x) = 10x^3 - 15x^4 + 6x^5, so its speed along
the path falls from the command's to zero with zero path acceleration and jerk at both ends
(s(T_stop) = T_stop / 2: it covers the path the command would have covered in T_stop / 2). T_stop is
the shortest of 0.1, 0.15, ..., 3.0 s for which the joined motion (the executed history, the stop, the
hold) keeps every joint within (1 - margin) of its velocity, acceleration and jerk limits by finite
differences at dt_s (the checker's rule); when none does, the longest is used and `within_limits` says
so. It then holds still.

A replan's plan P starts at the robot's configuration but not at its velocity; the executed command
blends the previous command R into it, q_i = P_i + w_i (R_i - P_i), w_i = 1 - m(i / n_blend): at the
joint the robot moves as R did (position, velocity and acceleration continuous), after `blend_s`
exactly as P.
"""

from __future__ import annotations

import numpy as np

from fmlog.robot import load_ur5e

STOP_DURATIONS_S = tuple(np.round(np.arange(0.1, 3.0001, 0.05), 4))


def min_jerk(x):
    """m(x) = 10x^3 - 15x^4 + 6x^5 on [0, 1] (clipped)."""
    x = np.clip(np.asarray(x, dtype=np.float64), 0.0, 1.0)
    return x**3 * (10.0 + x * (-15.0 + 6.0 * x))


def _min_jerk_integral(x):
    """Integral of m from 0 to x: 2.5x^4 - 3x^5 + x^6 (x clipped to [0, 1]; + (x - 1) / 2 beyond 1)."""
    x = np.asarray(x, dtype=np.float64)
    c = np.clip(x, 0.0, 1.0)
    return c**4 * (2.5 + c * (-3.0 + c)) + np.maximum(x - 1.0, 0.0)


def limit_ratios(q_rad: np.ndarray, dt_s: float) -> np.ndarray:
    """(3,) the largest |finite-difference| velocity, acceleration and jerk of q (N, 6) over their limits."""
    robot = load_ur5e()
    out, d = [], np.asarray(q_rad, dtype=np.float64)
    for lim in (robot.velocity_limit, robot.acceleration_limit, robot.jerk_limit):
        d = np.diff(d, axis=0) / dt_s
        out.append(float(np.max(np.abs(d) / lim)) if len(d) else 0.0)
    return np.array(out)


def within_limits(history_rad: np.ndarray, command_rad: np.ndarray, dt_s: float, margin: float = 0.0) -> bool:
    """Whether history (H, 6) then command (N, 6) (command[0] == history[-1]) and a hold of 3 waypoints keep
    every finite-difference derivative within (1 - margin) of its limit, and positions within the joint limits."""
    q = joined(history_rad, command_rad)
    lim = load_ur5e().joint_limits
    inside = bool(np.all((command_rad >= lim[:, 0]) & (command_rad <= lim[:, 1])))
    return inside and bool(np.all(limit_ratios(q, dt_s) <= 1.0 - margin + 1e-9))


def joined(history_rad: np.ndarray, command_rad: np.ndarray, hold: int = 3) -> np.ndarray:
    """history (H, 6) + command[1:] + `hold` copies of its last waypoint: the motion as executed."""
    command_rad = np.asarray(command_rad, dtype=np.float64)
    return np.concatenate([np.asarray(history_rad, dtype=np.float64), command_rad[1:],
                           np.repeat(command_rad[-1:], hold, axis=0)])


def path_at(command_rad: np.ndarray, s_s: np.ndarray, dt_s: float) -> np.ndarray:
    """The command as a piecewise-linear path: configurations (M, 6) at path times s_s (M,) [s] (held past its end)."""
    c = np.asarray(command_rad, dtype=np.float64)
    x = np.clip(np.asarray(s_s, dtype=np.float64) / dt_s, 0.0, len(c) - 1)
    i = np.minimum(np.floor(x).astype(int), len(c) - 2) if len(c) > 1 else np.zeros(len(x), dtype=int)
    if len(c) == 1:
        return np.repeat(c, len(x), axis=0)
    f = (x - i)[:, None]
    return c[i] + f * (c[i + 1] - c[i])


def stop_profile(command_rad: np.ndarray, T_stop_s: float, dt_s: float) -> np.ndarray:
    """The braking motion (M, 6) along the command over T_stop_s, waypoints dt_s apart, from command[0] to rest."""
    n = int(np.ceil(T_stop_s / dt_s - 1e-9))
    tau = np.arange(n + 1) * dt_s
    s = tau - T_stop_s * _min_jerk_integral(tau / T_stop_s)
    return path_at(command_rad, s, dt_s)


def stop_trajectory(history_rad: np.ndarray, command_rad: np.ndarray, dt_s: float,
                    margin: float = 0.0) -> tuple[np.ndarray, float, bool]:
    """(stop (M, 6) from command[0] to rest, T_stop [s], within_limits): see the module docstring.

    history_rad (H, 6): executed waypoints ending at command[0] (H >= 1); command_rad (N, 6)."""
    history_rad = np.asarray(history_rad, dtype=np.float64)[-4:]
    for T in STOP_DURATIONS_S:
        stop = stop_profile(command_rad, float(T), dt_s)
        if within_limits(history_rad, stop, dt_s, margin):
            return stop, float(T), True
    return stop, float(STOP_DURATIONS_S[-1]), False


def arrive(plan_rad: np.ndarray, dt_s: float, margin: float = 0.0) -> tuple[np.ndarray, bool]:
    """The plan with a limit-respecting arrival: (M', 6), within_limits.

    An optimized plan ends exactly at the goal but not necessarily at rest (its spline's last velocity
    can be a large fraction of the limit). The arrival follows the plan at its own pace up to path time
    D - T/2 (D: the plan's duration) and then brakes along it over T exactly as `stop_trajectory`
    does, which covers the last T/2 of the path: it reaches the plan's last waypoint at rest, T/2 later
    than the plan. T is the shortest of STOP_DURATIONS_S within (1 - margin) of the limits. The loop
    plans the next replan for the plan's own arrival, not this later one (`loop.plan_waypoints`)."""
    plan = np.asarray(plan_rad, dtype=np.float64)
    if within_limits(plan[-5:-1], plan[-2:], dt_s, margin):  # it already comes to rest within the limits
        return plan, True
    D = (len(plan) - 1) * dt_s
    out, ok = plan, False
    for T in STOP_DURATIONS_S:
        if T / 2 > D:
            break
        i0 = int(round((D - T / 2) / dt_s))
        tail = stop_profile(plan[i0:], 2 * (D - i0 * dt_s), dt_s)  # brakes over twice the remaining path time
        out = np.vstack([plan[:i0], tail])
        lo = max(i0 - 4, 0)
        if within_limits(out[lo: i0 + 1], out[i0:], dt_s, margin):
            return out, True
    return out, ok


def blend(previous_rad: np.ndarray, plan_rad: np.ndarray, blend_steps: int) -> np.ndarray:
    """previous (N, 6), plan (M, 6), both from the robot's configuration -> (M, 6) (module docstring).

    previous is held at its last waypoint where it is shorter than the blend."""
    plan = np.asarray(plan_rad, dtype=np.float64)
    prev = np.asarray(previous_rad, dtype=np.float64)
    n = min(int(blend_steps), len(plan) - 1)
    if n <= 0:
        return plan.copy()
    idx = np.minimum(np.arange(n + 1), len(prev) - 1)
    w = (1.0 - min_jerk(np.arange(n + 1) / n))[:, None]
    out = plan.copy()
    out[: n + 1] = plan[: n + 1] + w * (prev[idx] - plan[: n + 1])
    return out


def retime(trajectory_rad: np.ndarray, num_waypoints: int) -> np.ndarray:
    """(..., T, 6) -> (..., num_waypoints, 6): the same path in another time, linear in normalized time."""
    q = np.asarray(trajectory_rad, dtype=np.float64)
    T = q.shape[-2]
    if T == num_waypoints:
        return q.copy()
    x = np.linspace(0.0, T - 1, num_waypoints)
    i = np.minimum(np.floor(x).astype(int), T - 2)
    f = (x - i)[:, None]
    return q[..., i, :] + f * (q[..., i + 1, :] - q[..., i, :])


def remainder(command_rad: np.ndarray, num_waypoints: int) -> np.ndarray:
    """The current command shifted to start now, cut or held at its end to num_waypoints (N', 6)."""
    c = np.asarray(command_rad, dtype=np.float64)
    if len(c) >= num_waypoints:
        return c[:num_waypoints].copy()
    return np.concatenate([c, np.repeat(c[-1:], num_waypoints - len(c), axis=0)])
