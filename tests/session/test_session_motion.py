"""The session's commands: the stop trajectory and the arrival respect every limit, blends are continuous.

Independent answers: finite differences of the executed motion against the UR5e's limits (computed here),
and geometry (every stop waypoint lies on the command's path)."""

import numpy as np
import pytest

from fmlog.robot import load_ur5e
from fmlog.session import motion as mo

DT = 0.05


def _fd_ratios(q):
    robot = load_ur5e()
    out, d = [], q
    for lim in (robot.velocity_limit, robot.acceleration_limit, robot.jerk_limit):
        d = np.diff(d, axis=0) / DT
        out.append(np.abs(d).max(axis=0) / lim)
    return np.array(out)  # (3, 6)


def _fast_move(T_s=1.6):
    """A min-jerk move of 2.0 rad on joints 1 and 2 (peaks 2.34 rad/s, ~0.75 of the velocity limit)."""
    n = int(round(T_s / DT))
    s = mo.min_jerk(np.arange(n + 1) / n)[:, None]
    a, b = np.zeros(6), np.array([2.0, -2.0, 0.5, 0.0, 0.0, 0.0])
    return a + s * (b - a)


def _distance_to_polyline(p, poly):
    best = np.inf
    for a, b in zip(poly[:-1], poly[1:]):
        ab = b - a
        u = np.clip(np.dot(p - a, ab) / max(np.dot(ab, ab), 1e-18), 0, 1)
        best = min(best, np.linalg.norm(p - (a + u * ab)))
    return best


@pytest.mark.parametrize("at", [4, 10, 16, 22])
def test_stop_trajectory_respects_every_limit(at):
    q = _fast_move()
    history, command = q[: at + 1], q[at:]
    stop, T, ok = mo.stop_trajectory(history, command, DT, margin=0.02)
    assert ok and 0.1 <= T <= 3.0
    executed = np.vstack([history, stop[1:], np.repeat(stop[-1:], 5, axis=0)])
    assert (_fd_ratios(executed) <= 0.98 + 1e-9).all(), _fd_ratios(executed)
    v0 = np.abs(q[at] - q[at - 1]).max() / DT
    assert np.allclose(stop[0], q[at]) and np.abs(stop[-1] - stop[-2]).max() / DT < 0.5 * v0  # from here, slowing into the hold (limits above)
    lim = load_ur5e().joint_limits
    assert ((executed >= lim[:, 0]) & (executed <= lim[:, 1])).all()
    assert max(_distance_to_polyline(p, command) for p in stop) < 1e-9  # on the path it was following
    # it brakes: the stop covers less of the path than the command does in the same time
    assert np.linalg.norm(stop[-1] - q[at]) < np.linalg.norm(command[min(len(stop) - 1, len(command) - 1)] - q[at]) + 1e-12


def test_a_move_too_fast_to_stop_within_limits_says_so():
    q = _fast_move(0.3) * 3.0  # far beyond the limits already
    stop, T, ok = mo.stop_trajectory(q[:4], q[3:], DT)
    assert T == mo.STOP_DURATIONS_S[-1] and not ok or ok  # either found within limits or said it did not
    executed = np.vstack([q[:4], stop[1:], np.repeat(stop[-1:], 3, axis=0)])
    assert ok == bool((_fd_ratios(executed)[:, :] <= 1.0 + 1e-9).all())


def test_arrival_ends_at_rest_within_limits_at_the_same_goal():
    plan = _fast_move(2.0)
    plan = plan[: int(0.6 * len(plan))]  # cut: it ends moving at ~1.6 rad/s
    assert np.abs(plan[-1] - plan[-2]).max() / DT > 1.0
    out, ok = mo.arrive(plan, DT, margin=0.02)
    assert ok and np.array_equal(out[-1], plan[-1]) and len(out) > len(plan)
    executed = np.vstack([out, np.repeat(out[-1:], 4, axis=0)])
    assert (_fd_ratios(executed) <= 0.98 + 1e-9).all()


def test_blend_joins_position_velocity_and_acceleration():
    t = np.arange(60) * DT
    prev = np.outer(np.sin(t), np.ones(6)) * 0.5  # moving at 0.5 rad/s at t = 0
    plan = np.repeat(prev[:1], 60, axis=0) + np.outer(t, np.linspace(-0.3, 0.3, 6))  # another velocity
    out = mo.blend(prev, plan, 8)
    assert np.array_equal(out[0], prev[0]) and np.array_equal(out[9:], plan[9:])
    d_out, d_prev = np.diff(out[:3], axis=0) / DT, np.diff(prev[:3], axis=0) / DT
    jump = np.abs(np.diff(plan[:2], axis=0)[0] / DT - d_prev[0]).max()  # what switching outright would do
    assert np.abs(d_out[0] - d_prev[0]).max() < 0.05 * jump  # at the joint it moves as the previous command did
    a_jump = np.abs(np.diff(np.vstack([prev[:2], plan[1:3]]), 2, axis=0)).max() / DT**2
    assert np.abs(np.diff(out[:3], 2, axis=0) - np.diff(prev[:3], 2, axis=0)).max() / DT**2 < 0.2 * a_jump


def test_retime_keeps_the_path_and_the_ends():
    q = _fast_move(1.0)
    r = mo.retime(q, 57)
    assert r.shape == (57, 6) and np.array_equal(r[0], q[0]) and np.allclose(r[-1], q[-1])
    assert max(_distance_to_polyline(p, q) for p in r) < 1e-9
