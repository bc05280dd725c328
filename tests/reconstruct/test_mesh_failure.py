"""A view that sees no obstacle, and a mesh that cannot be built, never stop perception (issue 30).

The views are hand-made or rendered from the module's box scene; the mesh failures are open3d's own
(a view whose every obstacle pixel lies beyond the TSDF's depth_max)."""

import dataclasses
import sys
from pathlib import Path

import numpy as np
import pytest

from fmlog.errors import PerceptionError
from fmlog.reconstruct import ObservedView, ReconstructConfig, reconstruct
from fmlog.reconstruct.carve import free_along_view, voxel_centres
from fmlog.render import intrinsics, look_at

sys.path.insert(0, str(Path(__file__).parent))
from test_reconstruct import BOX, EYE, FOV, H, TABLE, W, observe  # noqa: E402

SIDE_EYE = np.array([0.6, 1.3, 0.5])  # looks at the box from +y


@pytest.fixture(scope="module")
def box_view():
    return observe([TABLE, BOX], EYE, BOX.position_m)


def looking_past(eye, target, name="camera past") -> ObservedView:
    """A hand-made view with no return at any pixel (it looks past everything): no obstacle point,
    and every ray proves its whole length free."""
    T = look_at(np.asarray(eye, float), np.asarray(target, float))
    return ObservedView(np.full((H, W), np.inf, np.float32), intrinsics(W, H, FOV), T, np.zeros((0, 3)), name=name)


def _faces(mesh) -> np.ndarray:
    """The mesh as sorted rows of its triangles' corner coordinates (order-free comparison)."""
    tri = np.sort(np.asarray(mesh.vertices)[np.asarray(mesh.faces)].reshape(len(mesh.faces), 9), axis=0)
    return tri


def test_an_empty_view_fused_with_one_that_sees_the_box(box_view):
    """The empty view adds nothing to the mesh and removes from the occupancy exactly what its rays
    prove free; no warning, no error."""
    cfg = ReconstructConfig()
    past = looking_past(SIDE_EYE, BOX.position_m)
    alone = reconstruct([box_view], cfg)
    fused = reconstruct([box_view, past], cfg)
    assert fused.warnings == () and fused.summary()["views_without_obstacles"] == 1
    assert len(fused.mesh.faces) == len(alone.mesh.faces) > 100
    np.testing.assert_array_equal(_faces(fused.mesh), _faces(alone.mesh))
    centres = voxel_centres(tuple(cfg.origin_m), cfg.voxel_m, tuple(cfg.shape))
    proved_free = free_along_view(past, centres, cfg.voxel_m).reshape(cfg.shape)
    assert (alone.occupancy & proved_free).sum() > 50  # the side view's rays cross the seen box's band
    np.testing.assert_array_equal(fused.occupancy, alone.occupancy & ~proved_free)
    assert fused.carved_voxels == alone.carved_voxels + int((alone.occupancy & proved_free).sum())


@pytest.mark.parametrize("mesh_method", ["tsdf", "voxels", "none"])
def test_an_empty_view_alone_is_a_clean_refusal(mesh_method):
    past = looking_past(SIDE_EYE, BOX.position_m)
    with pytest.raises(PerceptionError, match="0 finite obstacle points over 1 view.*min_points=1"):
        reconstruct([past], ReconstructConfig(mesh_method=mesh_method))


def test_a_view_open3d_refuses_is_left_out_of_the_mesh_and_named(box_view):
    """A far camera (every obstacle pixel beyond depth_max) is left out of the mesh with a warning
    naming it; the mesh is the near view's, the field is the one without any mesh."""
    far_eye = BOX.position_m + 3.0 * (EYE - BOX.position_m)  # ~3.4 m from the box
    far = dataclasses.replace(observe([TABLE, BOX], far_eye, BOX.position_m), name="camera far")
    near = dataclasses.replace(box_view, name="camera near")
    assert len(far.obstacle_xyz_m) > 0
    cfg = ReconstructConfig(mesh_depth_max_m=2.0)
    r = reconstruct([near, far], cfg)
    (warning,) = r.warnings
    assert warning.startswith("reconstruct(camera far): mesh:") and "No block is touched" in warning
    np.testing.assert_array_equal(_faces(r.mesh), _faces(reconstruct([near], cfg).mesh))
    plain = reconstruct([near, far], dataclasses.replace(cfg, mesh_method="none"))
    np.testing.assert_array_equal(r.sdf.sdf_m, plain.sdf.sdf_m)


@pytest.mark.parametrize("thread", [True, False])
def test_no_mesh_at_all_leaves_the_field_unaffected(box_view, thread):
    """Every view refused: an empty mesh, one warning per view, triangles 0 on the row, the same field."""
    cfg = ReconstructConfig(mesh_depth_max_m=0.5, mesh_thread=thread)  # the box is ~1.1 m from the camera
    views = [box_view, dataclasses.replace(box_view, name="camera twin")]
    r = reconstruct(views, cfg)
    assert [w.split(":")[0] for w in r.warnings] == ["reconstruct(camera)", "reconstruct(camera twin)"]
    assert len(r.mesh.faces) == 0 and len(r.mesh_triangles) == 0
    s = r.summary()
    assert s["triangles"] == 0 and s["mesh_components"] == 0 and s["mesh_warnings"] == 2
    plain = reconstruct(views, dataclasses.replace(cfg, mesh_method="none"))
    np.testing.assert_array_equal(r.occupancy, plain.occupancy)
    np.testing.assert_array_equal(r.sdf.sdf_m, plain.sdf.sdf_m)


def test_perceive_records_the_mesh_warning_on_log_and_goes_on(tmp_path):
    """Through the pipeline: the warning naming the view reaches /log, the reconstruct row says no
    mesh, and the field is the one perceive builds without a mesh."""
    from fmlog.plan.plan import PlanConfig, perceive
    from fmlog.plan.rng import StageSeeds
    from fmlog.record import Recorder
    from fmlog.record.read import read_arrays, read_metrics
    from fmlog.render import RenderConfig
    from fmlog.check import configs_in_collision
    from fmlog.scene import sample_problem

    problem = sample_problem(1, 0, in_collision=configs_in_collision)
    cfg = PlanConfig(render=RenderConfig(width=80, height=60, num_cameras=1),
                     reconstruct=ReconstructConfig(mesh_depth_max_m=0.1))
    with Recorder(tmp_path, rerun=False) as rec, rec.set_problem(problem.problem_id):
        perception = perceive(problem, cfg, rec, StageSeeds.derive(0))
    assert perception.mesh is not None and len(perception.mesh.faces) == 0
    (log,) = read_arrays(tmp_path, "/log")
    assert log.attrs["level"] == "WARNING" and log.attrs["text"].startswith("reconstruct(camera 0): mesh:")
    row = read_metrics(tmp_path).filter(stage="reconstruct").row(0, named=True)
    assert row["triangles"] == 0 and row["mesh_warnings"] == 1
    from fmlog.record import NullRecorder

    plain = perceive(problem, dataclasses.replace(cfg, reconstruct=ReconstructConfig(mesh_method="none")),
                     NullRecorder(), StageSeeds.derive(0))
    np.testing.assert_array_equal(perception.sdf.sdf_m, plain.sdf.sdf_m)


@pytest.mark.parametrize("env,seed,cameras,size", [(3, 700, 6, "160x120"), (6, 701, 3, "160x120"),
                                                    (4, 702, 2, "320x240")])
def test_sweep_cases_perceive_without_raising(env, seed, cameras, size):
    """A few cases of benchmarks/bench_perception_sweep.py (which runs >= 200 problems x 1-6 views x two sizes)."""
    sys.path.insert(0, str(Path(__file__).parents[2] / "benchmarks"))
    from bench_perception_sweep import sweep_case

    row = sweep_case(env, seed, cameras, size)
    assert row["outcome"] == "ok", row.get("error")
    assert row["mesh_faces"] > 0 and row["mesh_warnings"] == []
