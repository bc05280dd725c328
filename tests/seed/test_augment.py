"""The rotation augmentation is exact: a scene turned about the base z axis with the turn added to
joint 0 is the same problem (same checker verdict, same sphere distances to the true obstacles)."""

import math

import numpy as np
import torch

from fmlog.check import check
from fmlog.field.primitive import PrimitiveSdf
from fmlog.optimize.sphere_fk import SphereKinematics
from fmlog.robot.model import load_ur5e
from fmlog.scene.io import load_problem
from fmlog.scene.types import Obstacle, Problem, rotation_from_quat_wxyz
from fmlog.seed.augment import rotate_points_z, sample_phi, shift_joint0
from fmlog.seed.initializers import linear_trajectory
from importlib.resources import files

DEMO = files("fmlog.scene") / "builtin" / "demo_problem.json"


def _turned(problem: Problem, phi: float) -> Problem:
    """The problem's obstacles turned by phi about the base z axis (independent of fmlog.seed.augment)."""
    c, s = math.cos(phi / 2), math.sin(phi / 2)
    rz = np.array([[math.cos(phi), -math.sin(phi), 0.0], [math.sin(phi), math.cos(phi), 0.0], [0.0, 0.0, 1.0]])
    obs = []
    for o in problem.obstacles:
        w, x, y, z = o.quat_wxyz  # q_z(phi) * q, Hamilton product, wxyz
        q = (c * w - s * z, c * x - s * y, c * y + s * x, c * z + s * w)
        obs.append(Obstacle(o.kind, o.size_m, tuple(rz @ np.asarray(o.position_m)), q, o.name))
    assert np.allclose(rotation_from_quat_wxyz(obs[0].quat_wxyz), rz @ rotation_from_quat_wxyz(problem.obstacles[0].quat_wxyz))
    return Problem(problem.env, problem.seed, tuple(obs), problem.start_rad.copy(), problem.goal_rad.copy())


def _sphere_distances(problem: Problem, q_rad: np.ndarray) -> np.ndarray:
    kin = SphereKinematics(load_ur5e())
    p, _ = kin.forward(torch.as_tensor(q_rad, dtype=torch.float64))  # (T, 3, K)
    d, _ = PrimitiveSdf(problem.obstacles).value_and_gradient(p.transpose(0, 1))  # (T, K)
    return d.numpy()


def test_turned_scene_with_shifted_joint0_is_the_same_problem():
    problem = load_problem(DEMO, in_collision=None)
    start, goal = torch.as_tensor(problem.start_rad), torch.as_tensor(problem.goal_rad)
    bent = linear_trajectory(start, goal).double()
    bent[:, 1] -= 0.6 * torch.sin(torch.linspace(0, math.pi, 128, dtype=torch.float64))  # through and around the clutter
    for traj in (linear_trajectory(start, goal).double(), bent):
        base = check(problem, traj.numpy())
        for phi in (0.7, -2.1, 3.0):
            turned = _turned(problem, phi)
            q = shift_joint0(traj.unsqueeze(0), torch.tensor([phi], dtype=torch.float64))[0].numpy()
            turned = Problem(turned.env, turned.seed, turned.obstacles, q[0].copy(), q[-1].copy())
            v = check(turned, q)
            same = ("feasible", "collision_free", "within_limits", "goal_reached", "first_bad_index", "link", "obstacle")
            assert {k: getattr(v, k) for k in same} == {k: getattr(base, k) for k in same}
            assert abs(v.max_jerk_rad_s3 - base.max_jerk_rad_s3) < 1e-6
            np.testing.assert_allclose(_sphere_distances(turned, q), _sphere_distances(problem, traj.numpy()), atol=1e-9)


def test_turned_cloud_and_phi_within_joint0_limits():
    gen = torch.Generator().manual_seed(0)
    q = torch.zeros(64, 128, 6)
    q[:, :, 0] = torch.linspace(-6.0, 6.0, 128)  # joint 0 nearly spans its +-2 pi: little room to turn
    phi = sample_phi(q, gen)
    shifted = shift_joint0(q, phi)
    assert bool((shifted[..., 0].abs() <= 2 * math.pi + 1e-6).all()) and float(phi.abs().max()) <= 2 * math.pi - 6.0 + 1e-6
    free = sample_phi(torch.zeros(256, 128, 6), gen)
    assert float(free.min()) < -2.5 and float(free.max()) > 2.5  # +-pi where the limits leave room
    pts = torch.tensor([[[1.0, 0.0, 0.3, 1.0], [0.0, 2.0, -0.1, 0.0]]])
    out = rotate_points_z(pts, torch.tensor([math.pi / 2]))
    np.testing.assert_allclose(out.numpy(), [[[0.0, 1.0, 0.3, 1.0], [-2.0, 0.0, -0.1, 0.0]]], atol=1e-6)
