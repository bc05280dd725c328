"""Reconstruction: visible-face coverage, SDF against the true primitives, mesh closure, errors."""

import math

import numpy as np
import pytest
import torch

from fmlog.errors import ConfigError, PerceptionError
from fmlog.field import PrimitiveSdf
from fmlog.reconstruct import ReconstructConfig, reconstruct, score_reconstruction
from fmlog.reconstruct.voxels import edt_sdf, surface_mesh
from fmlog.render import BulletScene, intrinsics, look_at
from fmlog.scene.types import Obstacle
from fmlog.segment import SegmentConfig, segment

ARM_AWAY = np.array([math.pi, -1.0, 1.0, -1.0, -1.57, 0.0])  # arm towards -x, out of the camera's way
TABLE = Obstacle("box", (2.0, 2.0, 0.05), (0.0, 0.0, -0.025), name="table")
BOX = Obstacle("box", (0.27, 0.3, 0.32), (0.6, 0.05, 0.16), name="box")  # +x face at x = 0.735
EYE = np.array([1.65, 0.25, 0.55])
W, H, FOV = 160, 120, 60.0


@pytest.fixture(scope="module")
def seen():
    T = look_at(EYE, np.array(BOX.position_m))
    with BulletScene([TABLE, BOX], ARM_AWAY) as scene:
        depth, seg = scene.capture(T, W, H, FOV, 0.05, 5.0)
    s = segment(depth, seg, intrinsics(W, H, FOV), T, ARM_AWAY, SegmentConfig(), np.random.default_rng(0))
    return T, s, reconstruct(s.obstacle_xyz_m, T, ReconstructConfig())


def test_box_visible_faces_are_covered(seen):
    """>= 90 % of the box's camera-facing faces (+x side and top) lie in occupied voxels."""
    _, _, r = seen
    cfg = ReconstructConfig()
    g = np.linspace(-0.45, 0.45, 15)
    a, b = np.meshgrid(g, g)
    cx, cy, cz = BOX.position_m
    sx, sy, sz = BOX.size_m
    front = np.stack([np.full(a.size, cx + sx / 2 - 0.002), cy + a.ravel() * sy, cz + b.ravel() * sz], 1)
    top = np.stack([cx + a.ravel() * sx, cy + b.ravel() * sy, np.full(a.size, cz + sz / 2 - 0.002)], 1)
    for face in (front, top):
        ijk = np.floor((face - np.asarray(cfg.origin_m)) / cfg.voxel_m).astype(int)
        assert r.occupancy[ijk[:, 0], ijk[:, 1], ijk[:, 2]].mean() >= 0.9


def test_volume_scores(seen):
    _, _, r = seen
    sc = score_reconstruction(r.occupancy, [TABLE, BOX], ReconstructConfig())
    assert sc["false_volume"] <= 0.05  # almost nothing reconstructed where no obstacle touches a voxel
    assert sc["coverage"] >= 0.3  # one view: back sides and the table under the box stay unseen
    assert 0.0 < sc["object_coverage"] <= 1.0


def test_sdf_matches_true_primitives_on_the_seen_side(seen):
    """Free points between the camera and seen surfaces, and points just behind them: the voxel SDF
    has the true sign and is within one voxel of the true distance."""
    T, s, r = seen
    truth = PrimitiveSdf([TABLE, BOX])
    pts = s.obstacle_xyz_m[np.random.default_rng(0).choice(len(s.obstacle_xyz_m), 400, replace=False)].astype(np.float64)
    pts = pts[np.all(np.abs(pts[:, :2]) < 0.9, axis=1)]
    ray = pts - T[:3, 3]
    ray /= np.linalg.norm(ray, axis=1, keepdims=True)
    for offset, sign in ((-0.15, 1.0), (-0.08, 1.0), (0.03, -1.0)):
        q = torch.as_tensor(pts + offset * ray)
        inside_grid = torch.all((q > torch.tensor([-0.95, -0.95, -0.05])) & (q < torch.tensor([0.95, 0.95, 1.1])), dim=1)
        assert inside_grid.sum() >= 100
        got, want = r.sdf.query(q)[inside_grid], truth.query(q)[inside_grid]
        clear = want * sign > 0.005  # skip points that a grazing ray carried out of the obstacle again
        assert clear.float().mean() >= 0.8
        got, want = got[clear], want[clear]
        assert (torch.sign(got) == sign).float().mean() >= 0.97
        if sign > 0:
            assert (got - want).abs().quantile(0.95) <= ReconstructConfig().voxel_m


def test_raycast_and_edt_agree(seen):
    T, s, _ = seen
    a = reconstruct(s.obstacle_xyz_m, T, ReconstructConfig(shape=(32, 32, 20), voxel_m=0.06, sdf_method="edt"))
    b = reconstruct(s.obstacle_xyz_m, T, ReconstructConfig(shape=(32, 32, 20), voxel_m=0.06, sdf_method="raycast"))
    assert np.mean(np.sign(a.sdf.sdf_m) == np.sign(b.sdf.sdf_m)) >= 0.99
    assert np.median(np.abs(a.sdf.sdf_m - b.sdf.sdf_m)) <= 0.06


def test_surface_mesh_is_closed_with_the_voxel_volume():
    occ = np.zeros((6, 5, 4), bool)
    occ[1:4, 1:3, 1:3] = True
    occ[3, 3, 2] = True
    occ[4, 4, 3] = True  # touches the L only at a corner
    verts, tris = surface_mesh(occ, (0.0, 0.0, 0.0), 0.1)
    edges = np.sort(np.concatenate([tris[:, [0, 1]], tris[:, [1, 2]], tris[:, [2, 0]]]), axis=1)
    _, counts = np.unique(edges, axis=0, return_counts=True)
    assert np.all(counts % 2 == 0)  # every edge shared by an even number of faces: closed
    v = verts[tris].astype(np.float64)
    volume = np.einsum("ij,ij->i", v[:, 0], np.cross(v[:, 1], v[:, 2])).sum() / 6.0  # divergence theorem
    assert volume == pytest.approx(occ.sum() * 0.1**3, rel=1e-6)


def test_edt_sdf_of_one_voxel():
    occ = np.zeros((9, 9, 9), bool)
    occ[4, 4, 4] = True
    sdf = edt_sdf(occ, 0.1, 1.0)
    assert sdf[4, 4, 4] == pytest.approx(-0.05)
    assert sdf[4, 4, 7] == pytest.approx(0.25)  # 3 voxels away, minus the half voxel to the face


@pytest.mark.parametrize(
    "xyz,T,match",
    [
        (np.zeros((0, 3)), np.eye(4), "0 finite"),
        (np.full((50, 3), np.nan), np.eye(4), "0 finite"),
        (np.zeros((50, 2)), np.eye(4), r"shape \(50, 2\)"),
        (np.zeros((50, 3)), np.eye(3), "T_base_cam"),
    ],
)
def test_bad_inputs_raise(xyz, T, match):
    with pytest.raises(PerceptionError, match=match):
        reconstruct(xyz, T, ReconstructConfig())


def test_too_few_points_raise():
    with pytest.raises(PerceptionError, match="min_points=10"):
        reconstruct(np.zeros((5, 3)), np.eye(4), ReconstructConfig(min_points=10))


@pytest.mark.parametrize("kwargs", [dict(voxel_m=0.0), dict(shape=(1, 4, 4)), dict(method="x"), dict(sdf_method="x"),
                                    dict(extrude_m=-0.1)])
def test_bad_config(kwargs):
    with pytest.raises(ConfigError):
        ReconstructConfig(**kwargs)
