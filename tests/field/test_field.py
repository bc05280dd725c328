import numpy as np
import pytest
import torch

from fmlog.errors import ConfigError
from fmlog.field import FREE_DISTANCE_M, PrimitiveSdf, VoxelSdf, from_primitives_grid
from fmlog.scene.types import Obstacle

S2 = 0.5 ** 0.5
OBSTACLES = (
    Obstacle("box", (0.2, 0.4, 0.3), (0.5, 0.0, 0.3), (np.cos(0.3), 0.0, 0.0, np.sin(0.3)), "box"),
    Obstacle("cylinder", (0.08, 0.5, 0.0), (0.0, 0.5, 0.25), (S2, S2, 0.0, 0.0), "cyl"),
    Obstacle("sphere", (0.1, 0.0, 0.0), (-0.4, -0.3, 0.4), name="ball"),
)


def _brute_box(p, ob):
    """numpy reference: inside -> minus the nearest face gap, outside -> distance to the clamped point."""
    T = ob.T_base_obstacle()
    pl = (p - T[:3, 3]) @ T[:3, :3]
    h = np.asarray(ob.size_m) / 2
    inside = np.all(np.abs(pl) <= h, axis=-1)
    outside_d = np.linalg.norm(np.maximum(np.abs(pl) - h, 0), axis=-1)
    inside_d = -np.min(h - np.abs(pl), axis=-1)
    return np.where(inside, inside_d, outside_d)


def test_primitive_values_known_points():
    f = PrimitiveSdf([Obstacle("box", (0.2, 0.2, 0.2), (0, 0, 0)), Obstacle("sphere", (0.1, 0, 0), (1, 0, 0))])
    pts = torch.tensor([[0.0, 0, 0], [0.3, 0, 0], [0.2, 0.2, 0.0], [1.0, 0, 0.0], [1.0, 0.5, 0.0]], dtype=torch.float64)
    expect = [-0.1, 0.2, np.hypot(0.1, 0.1), -0.1, 0.4]
    np.testing.assert_allclose(f.query(pts).numpy(), expect, atol=1e-12)


def test_rotated_box_matches_brute_force():
    rng = np.random.default_rng(0)
    p = rng.uniform(-0.2, 1.0, size=(2000, 3))
    f = PrimitiveSdf([OBSTACLES[0]])
    np.testing.assert_allclose(f.query(torch.as_tensor(p)).numpy(), _brute_box(p, OBSTACLES[0]), atol=1e-9)


def test_cylinder_axis_is_local_z():
    # Rotated 90 deg about x: the axis lies along world -y, half height 0.25 around y = 0.5.
    f = PrimitiveSdf([OBSTACLES[1]])
    pts = torch.tensor([[0.0, 0.5, 0.25], [0.0, 0.5 + 0.35, 0.25], [0.0, 0.5, 0.25 + 0.18]], dtype=torch.float64)
    np.testing.assert_allclose(f.query(pts).numpy(), [-0.08, 0.1, 0.1], atol=1e-12)


def test_primitive_gradient_finite_differences():
    f = PrimitiveSdf(OBSTACLES)
    rng = np.random.default_rng(1)
    p = torch.as_tensor(rng.uniform(-0.6, 0.8, size=(16, 3)), dtype=torch.float64).requires_grad_(True)
    assert torch.autograd.gradcheck(f.query, (p,), eps=1e-7, atol=1e-5)


def test_voxel_matches_primitive_away_from_edges():
    voxel = 0.02
    vf = from_primitives_grid(OBSTACLES, (-0.8, -0.8, -0.2), voxel, (80, 80, 50))
    pf = PrimitiveSdf(OBSTACLES)
    rng = np.random.default_rng(2)
    p = torch.as_tensor(rng.uniform([-0.7, -0.7, -0.1], [0.75, 0.75, 0.75], size=(5000, 3)), dtype=torch.float32)
    err = (vf.query(p) - pf.query(p)).abs()
    # Trilinear interpolation of a 1-Lipschitz field is within a voxel of the truth everywhere.
    assert err.max() < voxel
    assert err.median() < 0.1 * voxel


def test_voxel_gradient_matches_finite_differences_and_outside_is_free():
    vf = from_primitives_grid(OBSTACLES, (-0.8, -0.8, -0.2), 0.05, (32, 32, 20))
    p = torch.tensor([[0.31, 0.07, 0.33], [-0.21, 0.11, 0.52]], dtype=torch.float64, requires_grad=True)
    assert torch.autograd.gradcheck(vf.query, (p,), eps=1e-6, atol=1e-6)
    far = torch.tensor([[5.0, 0.0, 0.0], [-0.8 - 1e-3, 0.0, 0.3]], requires_grad=True)
    d = vf.query(far)
    d.sum().backward()
    assert torch.all(d == FREE_DISTANCE_M)
    assert torch.all(far.grad == 0)


def test_voxel_query_caches_per_dtype_and_checks_input():
    vf = VoxelSdf((0, 0, 0), 0.1, np.zeros((4, 4, 4), np.float32))
    vf.query(torch.zeros(2, 3))
    vf.query(torch.zeros(2, 3, dtype=torch.float64))
    assert len(vf._cache) == 2
    with pytest.raises(ConfigError, match="sdf_m"):
        VoxelSdf((0, 0, 0), 0.1, np.zeros((4, 1, 4), np.float32))
    with pytest.raises(ConfigError, match="voxel_m"):
        VoxelSdf((0, 0, 0), -0.1, np.zeros((4, 4, 4), np.float32))
    with pytest.raises(ConfigError, match="kind"):
        PrimitiveSdf([Obstacle("cone", (1, 1, 1), (0, 0, 0))])


@pytest.mark.cuda
@pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device")
def test_fields_on_cuda_match_cpu():
    vf = from_primitives_grid(OBSTACLES, (-0.8, -0.8, -0.2), 0.05, (32, 32, 20))
    pf = PrimitiveSdf(OBSTACLES)
    p = torch.rand(100, 3) - 0.3
    for f in (vf, pf):
        torch.testing.assert_close(f.query(p.cuda()).cpu(), f.query(p), atol=1e-5, rtol=1e-5)
