"""The UR5e chain built from the shipped URDF with pytorch-kinematics: the kinematics reference.

The URDF (`ur5e.urdf`, written by `fmlog.robot.urdf`) is the arm's source of truth; the
hand-written DH kernel in `kinematics.py` is the fast path every stage uses, and the tests hold it
to this chain (tool0 and every DH link frame, 10,000 configurations, float64). The IK solver can
also run on this chain's Jacobians (`IkConfig(kinematics="urdf")`).

URDF link i (the child of joint i) is the frame F_{i-1} Rz(q_i); the DH frame F_i that carries
the capsules and spheres is URDF link i times the origin of the next joint (for F_6 = tool0, the
fixed tool joint). Both offsets are read from the parsed chain, not from the DH table.

pytorch-kinematics is imported here only (it pulls in matplotlib): `import fmlog.robot` stays light.
"""

from __future__ import annotations

import functools

import pytorch_kinematics as pk
import torch

from fmlog.robot.geometry import JOINT_NAMES, LINK_NAMES, TOOL_FRAME
from fmlog.robot.model import load_ur5e


@functools.cache
def _chain(dtype: torch.dtype, device: str) -> pk.SerialChain:
    text = load_ur5e().urdf_path.read_text()
    chain = pk.SerialChain(pk.build_chain_from_urdf(text), TOOL_FRAME, LINK_NAMES[0])
    return chain.to(dtype=dtype, device=device)


def urdf_chain(dtype: torch.dtype = torch.float64, device: str = "cpu") -> pk.SerialChain:
    """The shipped URDF as a pytorch-kinematics serial chain base_link -> tool0 (cached; don't `.to()` it).

    Its joint order is checked against `fmlog.robot.geometry.JOINT_NAMES`."""
    chain = _chain(dtype, str(device))
    names = tuple(chain.get_joint_parameter_names())
    assert names == JOINT_NAMES, f"URDF joint order {names} != {JOINT_NAMES}"
    return chain


@functools.cache
def _dh_in_urdf_link(dtype: torch.dtype, device: str) -> torch.Tensor:
    """(7, 4, 4): the DH frame F_i in URDF link i (identity for base_link; the next joint's origin)."""
    chain = _chain(dtype, device)
    children = (*LINK_NAMES[1:], TOOL_FRAME)
    offsets = [torch.eye(4, dtype=dtype, device=device)]
    offsets += [chain.find_frame(child).joint.offset.get_matrix()[0] for child in children[1:]]
    return torch.stack(offsets)


def urdf_link_poses(q: torch.Tensor) -> torch.Tensor:
    """T_base_link of the DH frames F_0..F_6, computed by pytorch-kinematics from the URDF.

    q: (..., 6) [rad] torch  ->  (..., 7, 4, 4), on q's device and dtype; index 6 is tool0.
    Same layout as `UR5e.link_poses`, so the two can be compared entry by entry.
    """
    chain = urdf_chain(q.dtype, str(q.device))
    flat = q.reshape(-1, 6)  # (M, 6)
    T = chain.forward_kinematics_tensor(flat)  # (8 frames, M, 4, 4): base_link, 6 URDF links, tool0
    idx = [chain.frame_to_idx[name] for name in LINK_NAMES]
    T_base_urdf = T[idx].transpose(0, 1)  # (M, 7, 4, 4)
    frames = T_base_urdf @ _dh_in_urdf_link(q.dtype, str(q.device))
    return frames.reshape(*q.shape[:-1], 7, 4, 4)


def urdf_jacobian(q: torch.Tensor) -> torch.Tensor:
    """Geometric Jacobian of tool0 in the base frame, by pytorch-kinematics from the URDF.

    q: (M, 6) [rad]  ->  (M, 6, 6): rows (v_x, v_y, v_z [m/rad], w_x, w_y, w_z [rad/rad])."""
    return urdf_chain(q.dtype, str(q.device)).jacobian_tensor(q)
