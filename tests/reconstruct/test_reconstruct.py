"""Reconstruction against independent answers: the true box's faces, free space in front, thin boards,
the robot's goal volume, SDF signs against the true primitives, mesh closure and export, errors."""

import dataclasses
import math
import time

import numpy as np
import pytest
import torch
import trimesh

from fmlog.errors import ConfigError, PerceptionError
from fmlog.field import PrimitiveSdf
from fmlog.reconstruct import ObservedView, ReconstructConfig, export_mesh, load_mesh, reconstruct, score_reconstruction
from fmlog.reconstruct.voxels import edt_sdf, surface_mesh
from fmlog.render import BulletScene, intrinsics, look_at
from fmlog.robot import load_ur5e
from fmlog.scene.types import Obstacle
from fmlog.segment import SegmentConfig, segment

ARM_AWAY = np.array([math.pi, -1.0, 1.0, -1.0, -1.57, 0.0])  # arm towards +x, tool above the box (self-filtered)
TABLE = Obstacle("box", (2.0, 2.0, 0.05), (0.0, 0.0, -0.025), name="table")
BOX = Obstacle("box", (0.27, 0.3, 0.32), (0.6, 0.05, 0.16), name="box")  # +x face at x = 0.735
EYE = np.array([1.5, 0.25, 1.0])  # 36 degrees above the box top: front and top faces both in view
W, H, FOV = 160, 120, 60.0


def observe(obstacles, eye, target, q=ARM_AWAY, size=(W, H)) -> ObservedView:
    """Render one camera at eye looking at target, segment it, and wrap it as reconstruction input."""
    T = look_at(np.asarray(eye, float), np.asarray(target, float))
    with BulletScene(obstacles, q) as scene:
        depth, seg = scene.capture(T, size[0], size[1], FOV, 0.05, 5.0)
    K = intrinsics(size[0], size[1], FOV)
    s = segment(depth, seg, K, T, q, SegmentConfig(), np.random.default_rng(0))
    return ObservedView(depth, K, T, s.obstacle_xyz_m)


@pytest.fixture(scope="module")
def seen():
    view = observe([TABLE, BOX], EYE, BOX.position_m, size=(320, 240))
    return view, reconstruct([view], ReconstructConfig())


def _box_faces(step_m=0.01, inset_m=0.04):
    """Points (P, 3) on a 1 cm lattice of the box's camera-facing faces (+x side and top), inset_m
    inside their edges (a TSDF surface stops about a truncation distance short of an occluding edge)."""
    cx, cy, cz = BOX.position_m
    sx, sy, sz = BOX.size_m

    def span(c, s):
        return np.arange(c - s / 2 + inset_m, c + s / 2 - inset_m + 1e-9, step_m)

    y, z = np.meshgrid(span(cy, sy), span(cz, sz))
    front = np.stack([np.full(y.size, cx + sx / 2), y.ravel(), z.ravel()], 1)
    x, y = np.meshgrid(span(cx, sx), span(cy, sy))
    top = np.stack([x.ravel(), y.ravel(), np.full(x.size, cz + sz / 2)], 1)
    return np.concatenate([front, top])


def _distance_to_mesh(mesh: trimesh.Trimesh, points: np.ndarray) -> np.ndarray:
    """Unsigned distance (P,) [m] of points to the mesh's triangles (open3d RaycastingScene)."""
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(o3d.core.Tensor(mesh.vertices.astype(np.float32)), o3d.core.Tensor(mesh.faces.astype(np.uint32)))
    return scene.compute_distance(o3d.core.Tensor(points.astype(np.float32))).numpy()


def test_mesh_lies_on_the_visible_box_faces(seen):
    """Mesh near the box lies within 1 cm of the true surface; the visible faces are covered within 1 cm."""
    _, r = seen
    mesh = r.mesh
    assert isinstance(mesh, trimesh.Trimesh) and len(mesh.faces) > 100
    pts, _ = trimesh.sample.sample_surface(mesh, 20000, seed=0)
    truth = PrimitiveSdf([TABLE, BOX])
    near_box = np.all(np.abs(pts - BOX.position_m) <= np.asarray(BOX.size_m) / 2 + 0.05, axis=1)
    d = truth.query(torch.as_tensor(pts[near_box])).abs().numpy()
    assert near_box.sum() > 1000
    assert np.quantile(d, 0.95) <= 0.01
    gap = _distance_to_mesh(mesh, _box_faces())
    assert np.mean(gap <= 0.01) >= 0.8  # measured 0.87 at 320 x 240 (the top face is seen at 36 degrees)


def test_space_between_camera_and_box_is_free(seen):
    view, r = seen
    faces = _box_faces(0.03)
    for frac in (0.2, 0.5, 0.8, 0.9):
        q = view.eye_m + frac * (faces - view.eye_m)
        d = r.sdf.query(torch.as_tensor(q)).numpy()
        assert np.all(d > 0.0), f"occupied at {frac:.0%} of the way to the box"
    # and just behind the seen faces it is occupied
    ray = faces - view.eye_m
    behind = faces + 0.05 * ray / np.linalg.norm(ray, axis=1, keepdims=True)
    assert np.mean(r.sdf.query(torch.as_tensor(behind)).numpy() < 0.0) >= 0.9


def test_volume_scores(seen):
    _, r = seen
    sc = score_reconstruction(r.occupancy, [TABLE, BOX], ReconstructConfig())
    assert sc["false_volume"] <= 0.05  # almost nothing reconstructed where no obstacle touches a voxel
    assert sc["coverage"] >= 0.3  # one view: back sides and the table under the box stay unseen


BOARD = Obstacle("box", (0.02, 0.5, 0.4), (0.55, 0.0, 0.3), name="board")  # 2 cm thick, faces +-x


def _occupied_thickness_m(result, x_from_m: float, x_to_m: float) -> float:
    """Length [m] of the line y = 0, z = 0.3 between the two x values where the perceived field is negative."""
    x = np.arange(x_from_m, x_to_m, 0.005)
    line = np.stack([x, np.zeros_like(x), np.full_like(x, 0.3)], 1)
    return float((result.sdf.query(torch.as_tensor(line)).numpy() < 0.0).sum() * 0.005)


def test_thin_board_is_not_a_wall():
    """One view: occupancy stops band_m behind the 2 cm board. A second view from behind carves it thinner."""
    cfg = ReconstructConfig()
    front = observe([TABLE, BOARD], (1.7, 0.1, 0.6), BOARD.position_m)
    x_face = BOARD.position_m[0] + 0.01
    one = reconstruct([front], cfg)
    thick_one = _occupied_thickness_m(one, -0.9, 0.9)
    assert 0.02 <= thick_one <= cfg.band_m + 2 * cfg.voxel_m  # not a wall to the grid edge
    far_behind = torch.as_tensor(np.array([[x_face - cfg.band_m - 0.1, 0.0, 0.3]]))
    assert one.sdf.query(far_behind).item() > 0.0
    back = observe([TABLE, BOARD], (-0.3, -0.2, 0.7), BOARD.position_m)
    both = reconstruct([front, back], cfg)
    assert both.carved_voxels > 0
    thick_both = _occupied_thickness_m(both, -0.9, 0.9)
    assert 0.02 <= thick_both <= thick_one - 0.03  # the back view proves space behind the board empty
    centre = torch.as_tensor(np.array([[BOARD.position_m[0], 0.0, 0.3]]))
    assert both.sdf.query(centre).item() < 0.0  # the board itself stays


def _goal_behind_board():
    """A goal configuration whose wrist sphere sits 5 cm behind a thin board (as seen from the camera),
    inside the occupancy band the board's seen face casts."""
    robot = load_ur5e()
    goal = np.array([0.0, -1.2, 1.3, -1.6, -1.57, 0.0])
    sph = robot.spheres(goal)
    tool = sph[-1]
    eye = tool[:3] + np.array([0.0, -1.3, 0.5])  # from the side of the arm, which lies along x
    n = (eye - tool[:3]) / np.linalg.norm(eye - tool[:3])
    yaw = math.atan2(n[1], n[0])
    pitch = -math.asin(n[2])
    quat = tuple(trimesh.transformations.quaternion_from_euler(0.0, pitch, yaw, "sxyz"))  # wxyz
    for offset in np.arange(tool[3] + 0.06, 0.5, 0.005):  # the nearest board that every goal sphere clears by 5 cm
        board = Obstacle("box", (0.02, 0.25, 0.25), tuple(tool[:3] + n * offset), quat, name="board")
        gap = PrimitiveSdf([board]).query(torch.as_tensor(sph[:, :3])).numpy() - sph[:, 3]
        if gap.min() >= 0.05:
            break
    return goal, board, eye, sph


def test_goal_behind_a_surface_stays_free():
    goal, board, eye, sph = _goal_behind_board()
    view = observe([TABLE, board], eye, board.position_m)
    truth = PrimitiveSdf([TABLE, board])
    clear = (truth.query(torch.as_tensor(sph[:, :3])).numpy() - sph[:, 3]) > 0.01
    plain = reconstruct([view], ReconstructConfig())
    freed = reconstruct([view], ReconstructConfig(), robot_q_rad=np.stack([ARM_AWAY, goal]))
    pen_plain = (plain.sdf.query(torch.as_tensor(sph[:, :3])).numpy() - sph[:, 3] < 0.0) & clear
    pen_freed = (freed.sdf.query(torch.as_tensor(sph[:, :3])).numpy() - sph[:, 3] < 0.0) & clear
    assert pen_plain.any()  # the band behind the board swallows the wrist ...
    assert not pen_freed.any()  # ... unless the goal's own volume is free by definition
    assert freed.robot_voxels > 0
    centre = torch.as_tensor(np.asarray(board.position_m)[None])
    assert freed.sdf.query(centre).item() < 0.0  # the board is still there


def test_mesh_export_round_trip(seen, tmp_path):
    _, r = seen
    path = export_mesh(r.mesh, tmp_path / "mesh.ply")
    back = load_mesh(path)
    assert back.faces.shape == r.mesh.faces.shape
    np.testing.assert_array_equal(back.faces, r.mesh.faces)
    np.testing.assert_allclose(back.vertices, r.mesh.vertices, atol=1e-6)
    with pytest.raises(Exception, match="ply"):
        export_mesh(r.mesh, tmp_path / "mesh.obj")


def test_mesh_is_clean(seen):
    _, r = seen
    m = r.mesh
    assert len(m.vertices) == len(np.unique(np.round(m.vertices, 8), axis=0))  # merged
    assert m.nondegenerate_faces().all()
    assert r.mesh_components >= 1
    assert len(r.mesh_vertices_m) == len(m.vertices) and len(r.mesh_triangles) == len(m.faces)


def test_sdf_sign_against_true_primitives(seen):
    """Free points in front of seen surfaces are positive and within a voxel of the truth; points
    just behind them are negative."""
    view, r = seen
    truth = PrimitiveSdf([TABLE, BOX])
    xyz = view.obstacle_xyz_m
    pts = xyz[np.random.default_rng(0).choice(len(xyz), 400, replace=False)]
    pts = pts[np.all(np.abs(pts[:, :2]) < 0.9, axis=1)]
    ray = pts - view.eye_m
    ray /= np.linalg.norm(ray, axis=1, keepdims=True)
    for offset, sign in ((-0.15, 1.0), (-0.08, 1.0), (0.03, -1.0)):
        q = torch.as_tensor(pts + offset * ray)
        q = q[torch.all((q > torch.tensor([-0.95, -0.95, -0.05])) & (q < torch.tensor([0.95, 0.95, 1.1])), dim=1)]
        assert len(q) >= 100
        got, want = r.sdf.query(q), truth.query(q)
        clear = want * sign > 0.005
        assert clear.float().mean() >= 0.8
        got, want = got[clear], want[clear]
        assert (torch.sign(got) == sign).float().mean() >= 0.97
        if sign > 0:
            assert (got - want).abs().quantile(0.95) <= ReconstructConfig().voxel_m


def test_raycast_and_edt_agree(seen):
    view, _ = seen
    cfg = dict(shape=(32, 32, 20), voxel_m=0.06, mesh_method="none")
    a = reconstruct([view], ReconstructConfig(sdf_method="edt", **cfg))
    b = reconstruct([view], ReconstructConfig(sdf_method="raycast", **cfg))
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


DEPTH = np.ones((4, 4), np.float32)


@pytest.mark.parametrize(
    "make,match",
    [
        (lambda: ObservedView(DEPTH, np.eye(3), np.eye(4), np.zeros((50, 2))), r"obstacle_xyz_m shape \(50, 2\)"),
        (lambda: ObservedView(DEPTH, np.eye(3), np.eye(3), np.zeros((50, 3))), "T_base_cam"),
        (lambda: ObservedView(np.ones(4), np.eye(3), np.eye(4), np.zeros((50, 3))), "depth_m shape"),
        (lambda: reconstruct([ObservedView(DEPTH, np.eye(3), np.eye(4), np.full((50, 3), np.nan))], ReconstructConfig()),
         "0 finite"),
        (lambda: reconstruct([], ReconstructConfig()), "no views"),
        (lambda: reconstruct([ObservedView(DEPTH, np.eye(3), np.eye(4), np.zeros((5, 3)))], ReconstructConfig(min_points=10)),
         "min_points=10"),
    ],
)
def test_bad_inputs_raise(make, match):
    with pytest.raises(PerceptionError, match=match):
        make()


def test_bad_config_names_the_field():
    with pytest.raises(ConfigError, match="band_m"):
        ReconstructConfig(band_m=-1.0)
    with pytest.raises(ConfigError, match="mesh_method"):
        ReconstructConfig(mesh_method="poisson")


def test_edt_sdf_equals_the_whole_grid_transform_bit_for_bit():
    """The inside distances are taken on the occupied bounding box only; that must change nothing,
    also where occupancy touches the grid's faces, for sparse, dense and full grids."""
    from scipy.ndimage import distance_transform_edt

    def whole_grid(occ, voxel_m):
        inside = distance_transform_edt(occ) if not occ.all() else np.full(occ.shape, np.inf)
        return (np.where(occ, -(inside - 0.5), distance_transform_edt(~occ) - 0.5) * voxel_m).astype(np.float32)

    rng = np.random.default_rng(3)
    for k in range(120):
        shape = tuple(int(n) for n in rng.integers(2, 16, 3))
        occ = rng.random(shape) < rng.choice([0.02, 0.3, 0.9, 1.0])
        if k % 3 == 0:  # a slab against the grid's faces
            occ[:] = False
            occ[: rng.integers(1, shape[0] + 1), :, rng.integers(0, shape[2]):] = True
        if occ.any():
            assert np.array_equal(edt_sdf(occ, 0.03, 1.0), whole_grid(occ, 0.03)), (k, shape)


def _triangle_set(result) -> np.ndarray:
    """The mesh as a sorted array of triangles (F, 9) of vertex coordinates, each triangle's corners in
    a canonical order: open3d's block hashing may number vertices and faces differently run to run."""
    tri = result.mesh_vertices_m[result.mesh_triangles]  # (F, 3, 3)
    tri = np.sort(tri.view([("x", tri.dtype), ("y", tri.dtype), ("z", tri.dtype)]).reshape(len(tri), 3), axis=1)
    flat = tri.view(result.mesh_vertices_m.dtype).reshape(len(tri), 9)
    return flat[np.lexsort(flat.T[::-1])]


def test_the_mesh_thread_changes_nothing_but_the_clock(seen):
    """mesh_thread builds the same mesh and field as the serial path."""
    view, _ = seen
    a = reconstruct([view], ReconstructConfig(mesh_thread=True))
    b = reconstruct([view], ReconstructConfig(mesh_thread=False))
    assert len(a.mesh_triangles) > 0
    assert np.array_equal(_triangle_set(a), _triangle_set(b))
    assert np.array_equal(a.sdf.sdf_m, b.sdf.sdf_m) and np.array_equal(a.occupancy, b.occupancy)
    assert a.mesh_components == b.mesh_components


def _robot_in_front_of_a_wall():
    """A camera at the origin looking along +x at a wall 1.2 m away; a 'robot' patch (a return with no
    obstacle point: what the self-filter leaves) 0.6 m away covers the image's centre."""
    n, f = 40, 40.0
    K = np.array([[f, 0, n / 2], [0, f, n / 2], [0, 0, 1.0]])
    T = np.eye(4)
    T[:3, :3] = [[0, 0, 1], [-1, 0, 0], [0, -1, 0]]  # camera z -> base x, camera x -> base -y, camera y -> base -z
    depth = np.full((n, n), 1.2, np.float32)
    patch = (slice(14, 26), slice(14, 26))
    depth[patch] = 0.6
    v, u = np.mgrid[0:n, 0:n]
    wall = np.ones((n, n), bool)
    wall[patch] = False
    z = depth[wall].astype(np.float64)
    pts_cam = np.stack([(u[wall] - K[0, 2]) / f * z, (v[wall] - K[1, 2]) / f * z, z], -1)
    config = ReconstructConfig(origin_m=(0.0, -0.45, -0.45), shape=(50, 30, 30), mesh_method="none")
    return ObservedView(depth, K, T, pts_cam @ T[:3, :3].T), config


def _occupied_at(result, config, x_m: float, y_m: float = 0.0, z_m: float = 0.0) -> bool:
    i = [int((c - o) / config.voxel_m) for c, o in zip((x_m, y_m, z_m), config.origin_m)]
    return bool(result.occupancy[tuple(i)])


def test_what_the_robot_hides_is_occupied_up_to_the_shadow_depth():
    view, config = _robot_in_front_of_a_wall()
    plain = reconstruct([view], config)
    shadowed = reconstruct([view], dataclasses.replace(config, robot_shadow_m=0.3))
    for x in (0.70, 0.80, 0.88):  # behind the robot, within 0.3 m of it: unknown, so occupied
        assert not _occupied_at(plain, config, x) and _occupied_at(shadowed, config, x), x
    for x in (0.95, 1.05):  # farther behind the robot than the shadow reaches
        assert not _occupied_at(shadowed, config, x), x
    for x in (0.45, 0.55):  # between the camera and the robot: seen free
        assert not _occupied_at(shadowed, config, x), x
    assert not _occupied_at(shadowed, config, 0.80, y_m=0.25)  # beside the patch, in front of the wall: free
    assert _occupied_at(shadowed, config, 1.25, y_m=0.25) and _occupied_at(plain, config, 1.25, y_m=0.25)  # the wall
    assert plain.occupancy.sum() < shadowed.occupancy.sum()


def test_a_wall_seen_around_the_robot_continues_behind_it_with_shadow_fill():
    """shadow_fill_m: the wall, seen on every side of the robot's patch, grows into the shadow the robot casts
    on it and closes the hole there; space in the shadow farther than shadow_fill_m from any seen obstacle,
    and everything some ray proves free, stays free."""
    view, config = _robot_in_front_of_a_wall()
    plain = reconstruct([view], config)
    filled = reconstruct([view], dataclasses.replace(config, shadow_fill_m=0.24))
    for y in (0.0, 0.06, -0.09):  # the wall behind the patch (its edge is ~0.18 m from the centre)
        assert not _occupied_at(plain, config, 1.25, y_m=y) and _occupied_at(filled, config, 1.25, y_m=y), y
    for x in (0.70, 0.80, 0.88):  # in the shadow, more than 0.24 m in front of the wall: still free
        assert not _occupied_at(filled, config, x), x
    for x in (0.45, 0.55):  # between the camera and the robot: seen free
        assert not _occupied_at(filled, config, x), x
    assert not _occupied_at(filled, config, 1.05, y_m=0.25)  # beside the patch, in front of the wall: seen free
    assert np.all(filled.occupancy >= plain.occupancy)  # it only adds
    with pytest.raises(ConfigError, match="shadow_fill_m"):
        ReconstructConfig(shadow_fill_m=-0.1)


def test_a_forked_child_gets_its_own_mesh_thread(seen):
    """The parent's mesh thread does not exist in a forked child; its reconstruction must not wait for it."""
    import os

    view, _ = seen
    reconstruct([view], ReconstructConfig())  # the parent's pool and thread exist now
    pid = os.fork()
    if pid == 0:
        code = 1
        try:
            code = 0 if len(reconstruct([view], ReconstructConfig()).mesh_triangles) else 2
        finally:
            os._exit(code)
    for _ in range(600):
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            break
        time.sleep(0.05)
    else:
        os.kill(pid, 9)
        pytest.fail("the forked child's reconstruction hung on its parent's mesh thread")
    assert os.waitstatus_to_exitcode(status) == 0


def test_the_capsule_body_frees_the_checkers_capsules_and_less_than_the_spheres():
    """robot_body="capsules": the freed volume at clearance 0 holds every voxel centre inside a capsule (point to
    axis segment <= radius, computed here) and no centre outside one by more than the sampling's 0.2 mm; the
    sphere model frees more (it covers the capsules with overshoot)."""
    from fmlog.reconstruct.carve import robot_volume, voxel_centres
    from fmlog.reconstruct.reconstruct import _robot_spheres
    from fmlog.record.geometry import robot_capsules

    config = ReconstructConfig()
    q = np.array([[0.3, -1.2, 1.5, -1.8, -1.57, 0.0]])
    caps = robot_volume(_robot_spheres(q, "capsules"), 0.0, config.origin_m, config.voxel_m, config.shape).reshape(-1)
    spheres = robot_volume(_robot_spheres(q, "spheres"), 0.0, config.origin_m, config.voxel_m, config.shape).reshape(-1)
    centres = voxel_centres(tuple(config.origin_m), config.voxel_m, tuple(config.shape))
    p0, p1, r, _ = robot_capsules(q[0])
    d = np.full(len(centres), np.inf)
    for a, b, rad in zip(p0, p1, r):  # distance to each capsule's surface (negative inside)
        t = np.clip((centres - a) @ (b - a) / max(float((b - a) @ (b - a)), 1e-12), 0.0, 1.0)
        d = np.minimum(d, np.linalg.norm(centres - (a + t[:, None] * (b - a)), axis=1) - rad)
    assert caps[d <= -1e-3].all() and caps.sum() > 100
    assert (d[caps] <= 2e-4).all()
    assert spheres.sum() > caps.sum()
    with pytest.raises(ConfigError, match="robot_body"):
        ReconstructConfig(robot_body="boxes")
