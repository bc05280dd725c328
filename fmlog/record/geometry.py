"""Robot geometry as the recorder draws it: posed capsules (quaternions: `fmlog.rotations`).

Pure numpy (plus `fmlog.robot`); shared by the MCAP and Rerun writers so both show the same robot.
"""

from __future__ import annotations

import numpy as np

from fmlog.robot import load_ur5e


def robot_capsules(q_rad: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[str]]:
    """Capsules of the UR5e at q (6,) [rad] -> (p0_m (C,3), p1_m (C,3), radius_m (C,), names)."""
    robot = load_ur5e()
    T = np.asarray(robot.link_poses(np.asarray(q_rad, dtype=np.float64)))  # (7, 4, 4)
    p0 = np.array([T[c.link, :3, :3] @ c.p0_m + T[c.link, :3, 3] for c in robot.capsules])
    p1 = np.array([T[c.link, :3, :3] @ c.p1_m + T[c.link, :3, 3] for c in robot.capsules])
    r = np.array([c.radius_m for c in robot.capsules])
    return p0, p1, r, [c.name for c in robot.capsules]


def urdf_frame_names() -> tuple[str, ...]:
    """The frames of the shipped URDF, root first: base_link, the six link frames, tool0."""
    from fmlog.robot.geometry import LINK_NAMES, TOOL_FRAME

    return (*LINK_NAMES, TOOL_FRAME)


def urdf_link_frames(q_rad: np.ndarray) -> np.ndarray:
    """T_base_link of every URDF frame (`urdf_frame_names`) at q (..., 6) [rad] -> (..., 8, 4, 4).

    URDF link i is the DH frame F_{i-1} rotated by Rz(q_i) (fmlog/robot/urdf.py); base_link is F_0
    and tool0 is F_6. These are the frames a URDF viewer poses the shipped URDF's links in."""
    q = np.asarray(q_rad, dtype=np.float64)
    T = np.asarray(load_ur5e().link_poses(q))  # (..., 7, 4, 4) DH frames F_0..F_6
    c, s = np.cos(q), np.sin(q)
    Rz = np.zeros(q.shape + (4, 4))
    Rz[..., 0, 0], Rz[..., 0, 1], Rz[..., 1, 0], Rz[..., 1, 1] = c, -s, s, c
    Rz[..., 2, 2] = Rz[..., 3, 3] = 1.0
    links = T[..., :6, :, :] @ Rz  # (..., 6, 4, 4): URDF links 1..6
    return np.concatenate([T[..., :1, :, :], links, T[..., 6:, :, :]], axis=-3)


def link_local_capsules() -> list[tuple[str, np.ndarray, np.ndarray, float, str]]:
    """The robot's capsules in the URDF frame of their link: [(frame, p0_m (3,), p1_m (3,), radius_m, name)].

    Constant (independent of q): a viewer that moves the link frames moves the capsules with them."""
    robot = load_ur5e()
    q0 = np.zeros(6)
    T_dh = np.asarray(robot.link_poses(q0))  # (7, 4, 4)
    T_urdf = urdf_link_frames(q0)  # (8, 4, 4)
    names = urdf_frame_names()
    out = []
    for cap in robot.capsules:
        T_link_dh = np.linalg.inv(T_urdf[cap.link]) @ T_dh[cap.link]
        p0 = T_link_dh[:3, :3] @ np.asarray(cap.p0_m) + T_link_dh[:3, 3]
        p1 = T_link_dh[:3, :3] @ np.asarray(cap.p1_m) + T_link_dh[:3, 3]
        out.append((names[cap.link], p0, p1, float(cap.radius_m), cap.name))
    return out
