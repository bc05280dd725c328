"""The DH fast path against pytorch-kinematics on the shipped URDF (the reference), float64."""

import numpy as np
import torch

from fmlog.robot import load_ur5e
from fmlog.robot.kinematics import dh_frames, tool_jacobian
from fmlog.robot.reference import urdf_chain, urdf_jacobian, urdf_link_poses


def _random_q(n: int, seed: int) -> torch.Tensor:
    lim = load_ur5e().joint_limits
    return torch.from_numpy(np.random.default_rng(seed).uniform(lim[:, 0], lim[:, 1], (n, 6)))


def _rotation_angle_rad(Ra: torch.Tensor, Rb: torch.Tensor) -> torch.Tensor:
    """Angle of Ra^T Rb, accurate near zero (atan2 of the skew part's norm and the cosine)."""
    M = Ra.transpose(-1, -2) @ Rb
    cos = (M.diagonal(dim1=-2, dim2=-1).sum(-1) - 1.0) / 2.0
    sin = torch.stack([M[..., 2, 1] - M[..., 1, 2], M[..., 0, 2] - M[..., 2, 0], M[..., 1, 0] - M[..., 0, 1]], -1)
    return torch.atan2(sin.norm(dim=-1) / 2.0, cos)


def test_dh_kernel_matches_urdf_chain_on_10000_configurations():
    q = _random_q(10_000, 0)
    ours = load_ur5e().link_poses(q)  # (M, 7, 4, 4): base_link .. tool0, the capsules' and spheres' frames
    ref = urdf_link_poses(q)
    assert ours.dtype == ref.dtype == torch.float64 and ref.shape == (10_000, 7, 4, 4)
    pos_err_m = (ours[..., :3, 3] - ref[..., :3, 3]).norm(dim=-1)  # (M, 7)
    rot_err_rad = _rotation_angle_rad(ours[..., :3, :3], ref[..., :3, :3])
    assert pos_err_m.max() <= 1e-6, pos_err_m.max()
    assert rot_err_rad.max() <= 1e-6, rot_err_rad.max()
    # the sphere centres follow from the frames; check them too (they are what the optimizer sees)
    robot = load_ur5e()
    idx = torch.as_tensor(robot.sphere_link_index)
    c = torch.as_tensor(robot.sphere_centre_link_m)
    ref_centres = (ref[:, idx, :3, :3] @ c.unsqueeze(-1)).squeeze(-1) + ref[:, idx, :3, 3]
    assert (robot.spheres(q)[..., :3] - ref_centres).norm(dim=-1).max() <= 1e-6


def test_urdf_chain_has_the_joint_order_and_limits():
    chain = urdf_chain()
    assert tuple(chain.get_joint_parameter_names()) == load_ur5e().joint_names
    low, high = chain.get_joint_limits()
    np.testing.assert_allclose(np.stack([low, high], 1), load_ur5e().joint_limits, atol=1e-6)


def test_dh_jacobian_matches_urdf_chain_and_finite_differences():
    q = _random_q(500, 1)
    J = tool_jacobian(dh_frames(q))
    assert (J - urdf_jacobian(q)).abs().max() <= 1e-6
    # linear rows against central differences of the tool position
    eps = 1e-6
    for j in range(6):
        dq = torch.zeros(6, dtype=torch.float64)
        dq[j] = eps
        dp = (dh_frames(q + dq)[:, 6, :3, 3] - dh_frames(q - dq)[:, 6, :3, 3]) / (2 * eps)
        assert (dp - J[:, :3, j]).abs().max() <= 1e-7
