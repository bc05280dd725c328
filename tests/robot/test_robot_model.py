"""UR5e model against independent answers: the DH formula, finite differences, pybullet."""

import math

import numpy as np
import pytest
import torch

from fmlog.robot import load_ur5e
from fmlog.robot.urdf import urdf_text

# Public UR5e DH table, written out again here on purpose (independent of fmlog.robot.geometry).
D = [0.1625, 0, 0, 0.1333, 0.0997, 0.0996]
A = [0, -0.425, -0.3922, 0, 0, 0]
ALPHA = [math.pi / 2, 0, 0, math.pi / 2, -math.pi / 2, 0]


def dh_fk(q):
    T = np.eye(4)
    for i in range(6):
        ct, st, ca, sa = math.cos(q[i]), math.sin(q[i]), math.cos(ALPHA[i]), math.sin(ALPHA[i])
        Rz = np.array([[ct, -st, 0, 0], [st, ct, 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
        Tz = np.eye(4)
        Tz[2, 3] = D[i]
        Tx = np.eye(4)
        Tx[0, 3] = A[i]
        Rx = np.array([[1, 0, 0, 0], [0, ca, -sa, 0], [0, sa, ca, 0], [0, 0, 0, 1]])
        T = T @ Rz @ Tz @ Tx @ Rx
    return T


def random_q(rng, n):
    lim = load_ur5e().joint_limits
    return rng.uniform(lim[:, 0], lim[:, 1], (n, 6))


def test_fk_matches_dh_formula():
    q = random_q(np.random.default_rng(0), 200)
    ours = load_ur5e().fk(q)
    ref = np.stack([dh_fk(x) for x in q])
    assert ours.shape == (200, 4, 4)
    assert np.abs(ours - ref).max() <= 1e-5


def test_torch_fk_differentiable_gradcheck():
    robot = load_ur5e()
    q = torch.tensor(random_q(np.random.default_rng(1), 3), dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(lambda x: robot.fk(x)[..., :3, :], (q,), eps=1e-6, atol=1e-6)
    assert torch.autograd.gradcheck(lambda x: robot.spheres(x), (q,), eps=1e-6, atol=1e-6)


def _segment_distance(p, a, b):
    """Distance of points p (..., 3) to segment a-b."""
    ab = b - a
    t = np.clip(((p - a) @ ab) / (ab @ ab), 0, 1)
    return np.linalg.norm(p - (a + t[..., None] * ab), axis=-1)


def _capsule_surface(rng, a, b, r, n):
    """n points on the surface of capsule (a, b, r): cylinder side plus both hemispherical caps."""
    axis = (b - a) / np.linalg.norm(b - a)
    u = rng.normal(size=(n, 3))
    u /= np.linalg.norm(u, axis=1, keepdims=True)
    side = u - (u @ axis)[:, None] * axis
    side /= np.linalg.norm(side, axis=1, keepdims=True)
    t = rng.uniform(0, 1, n)[:, None]
    pts_side = a + t * (b - a) + r * side
    cap = np.where((u @ axis)[:, None] < 0, a + r * u, b + r * u)
    return np.concatenate([pts_side, cap])


def test_sphere_model_covers_capsules_with_bounded_overshoot():
    robot = load_ur5e()
    rng = np.random.default_rng(2)
    assert 25 <= robot.num_spheres <= 60  # the issue asks for about 25-60 spheres
    qs = random_q(rng, 4)
    overshoot = 0.0
    for q in qs:
        T = robot.link_poses(q)  # (7, 4, 4)
        sph = robot.spheres(q)  # (K, 4)
        for link in range(7):
            caps = [c for c in robot.capsules if c.link == link]
            if not caps:
                continue
            S = sph[robot.sphere_link_index == link]
            ends = [(T[link, :3, :3] @ np.array(c.p0_m) + T[link, :3, 3], T[link, :3, :3] @ np.array(c.p1_m) + T[link, :3, 3], c.radius_m) for c in caps]
            # every capsule surface point lies inside some sphere of the same link
            for a, b, r in ends:
                pts = _capsule_surface(rng, a, b, r, 2000)
                inside = (np.linalg.norm(pts[:, None] - S[None, :, :3], axis=-1) - S[None, :, 3]).min(axis=1)
                assert inside.max() <= 1e-9
            # overshoot: boundary points of the sphere union, distance beyond the link's capsules
            u = rng.normal(size=(400, 3))
            u /= np.linalg.norm(u, axis=1, keepdims=True)
            pts = (S[:, None, :3] + S[:, None, 3:] * u[None]).reshape(-1, 3)
            depth = (np.linalg.norm(pts[:, None] - S[None, :, :3], axis=-1) - S[None, :, 3]).min(axis=1)
            pts = pts[depth >= -1e-9]  # on the union's boundary
            beyond = np.min([_segment_distance(pts, a, b) - r for a, b, r in ends], axis=0)
            overshoot = max(overshoot, float(beyond.max()))
    print(f"spheres {robot.num_spheres}, largest overshoot {overshoot:.5f} m")
    assert 0.0 < overshoot <= 0.02 + 1e-6


def test_shipped_urdf_is_generated_text():
    robot = load_ur5e()
    assert robot.urdf_path.read_text() == urdf_text()


def test_pybullet_fk_matches():
    p = pytest.importorskip("pybullet")
    robot = load_ur5e()
    cid = p.connect(p.DIRECT)
    try:
        body = p.loadURDF(str(robot.urdf_path), useFixedBase=True, physicsClientId=cid)
        joints = {p.getJointInfo(body, j, physicsClientId=cid)[1].decode(): j for j in range(p.getNumJoints(body, physicsClientId=cid))}
        links = {p.getJointInfo(body, j, physicsClientId=cid)[12].decode(): j for j in joints.values()}
        tool = links["tool0"]
        for q in random_q(np.random.default_rng(3), 20):
            for name, v in zip(robot.joint_names, q):
                p.resetJointState(body, joints[name], float(v), physicsClientId=cid)
            state = p.getLinkState(body, tool, computeForwardKinematics=True, physicsClientId=cid)
            pos, quat_xyzw = np.array(state[4]), state[5]
            R = np.array(p.getMatrixFromQuaternion(quat_xyzw)).reshape(3, 3)
            T = robot.fk(q)
            assert np.abs(pos - T[:3, 3]).max() <= 1e-5
            assert np.abs(R - T[:3, :3]).max() <= 1e-5
    finally:
        p.disconnect(cid)
