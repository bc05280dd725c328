"""The one-call API on real components: own point clouds and depth images, errors, save and replay.

The independent answer for one's own perception is the ground-truth checker on the true obstacles
the points were sampled from (the planner never sees them).
"""

import numpy as np
import pytest
import trimesh

import fmlog
from fmlog.check import check
from fmlog.record import topics as tp
from fmlog.scene.types import rotation_from_quat_wxyz

@pytest.fixture(scope="module")
def problem():
    from importlib.resources import files

    return fmlog.load_problem(files("fmlog") / "scene/builtin/demo_problem.json")


def _surface_points(obstacles, n_per: int) -> np.ndarray:
    out = []
    for o in obstacles:
        if o.kind == "box":
            m = trimesh.creation.box(extents=o.size_m)
        elif o.kind == "cylinder":
            m = trimesh.creation.cylinder(radius=o.size_m[0], height=o.size_m[1])
        else:
            m = trimesh.creation.icosphere(radius=o.size_m[0])
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = rotation_from_quat_wxyz(np.asarray(o.quat_wxyz)), o.position_m
        out.append(trimesh.sample.sample_surface(m.apply_transform(T), n_per, seed=0)[0])
    return np.concatenate(out)


def test_own_points_plan_avoids_the_obstacles_they_came_from(problem):
    lin = np.linspace(problem.start_rad, problem.goal_rad, 128)
    assert not check(problem, lin).collision_free  # the straight line hits the shelf: the test can fail
    xyz = _surface_points(problem.obstacles, 20_000)
    perception = fmlog.Perception.from_points(xyz, np.full(len(xyz), 2))
    plan = fmlog.plan(problem.start_rad, problem.goal_rad, perception=perception, init="linear-batch", record=False)
    assert plan.ground_truth is False and "no ground truth" in plan.verdict
    assert plan.success and plan.trajectory_rad.shape == (128, 6) and plan.dt_s == 0.05
    assert check(problem, plan.trajectory_rad).feasible  # judged on the true primitives it never saw
    assert len(plan.seed_outcomes) == 10 and plan.seed_outcomes[plan.best_seed].feasible


def test_own_depth_image_plans_with_the_self_filter(problem, tmp_path):
    from fmlog.record.read import read_arrays
    from fmlog.render import RenderConfig, render

    v = render(problem, RenderConfig(num_cameras=1), np.random.default_rng(0)).views[0]
    plan = fmlog.plan(problem.start_rad, problem.goal_rad, perception=fmlog.Perception.from_depth(v.depth_m, v.K, v.T_base_cam),
                      init="linear-batch")
    assert plan.ground_truth is False and plan.times_s["render"] == 0.0
    out = plan.save(tmp_path / "run")
    (seg,) = read_arrays(out / "run.mcap", tp.camera_topic(0, "segmentation"))  # the recorded view
    robot_mask, recorded = v.segmentation == 1, seg.arrays["image"] == 1
    assert (robot_mask == recorded)[np.isfinite(v.depth_m)].mean() > 0.97  # self-filter vs the renderer's mask
    assert fmlog.replay(out).identical


def test_bad_calls_say_what_is_wrong(problem):
    perception = fmlog.Perception.from_points(np.zeros((10, 3)))
    with pytest.raises(fmlog.ProblemError, match="start_rad.*6 finite"):
        fmlog.plan([0.0] * 5, [0.0] * 6, perception=perception)
    with pytest.raises(fmlog.ProblemError, match="goal_rad\\[2\\] = 4 rad is outside"):
        fmlog.plan([0.0] * 6, [0, 0, 4.0, 0, 0, 0], perception=perception)
    with pytest.raises(fmlog.ProblemError, match="perception="):
        fmlog.plan([0.0] * 6, [0.0] * 6)
    with pytest.raises(fmlog.PerceptionError, match="class ids \\[7\\]"):
        fmlog.Perception.from_points(np.zeros((3, 3)), [1, 2, 7])
    with pytest.raises(fmlog.PerceptionError, match="2 labels for 3 points"):
        fmlog.Perception.from_points(np.zeros((3, 3)), [1, 2])
    with pytest.raises(fmlog.ConfigError, match="PlanConfig.init"):
        fmlog.plan(problem, init="fm-zero")


def test_load_problem_checks_collisions_by_default(tmp_path, problem):
    import dataclasses

    from fmlog.check import configs_in_collision
    from fmlog.scene import save_problem

    q = np.random.default_rng(0).uniform(-3.0, 3.0, (64, 6))
    hit = q[np.flatnonzero(configs_in_collision(problem.obstacles, q))[0]]  # a start in contact, by fcl
    inside = dataclasses.replace(problem, start_rad=hit)
    path = save_problem(inside, tmp_path / "p.json")
    with pytest.raises(fmlog.ProblemError, match="start_rad"):
        fmlog.load_problem(path)
    assert fmlog.load_problem(path, check_collisions=False).problem_id == problem.problem_id


def test_import_fmlog_is_light():
    import subprocess
    import sys

    code = "import sys, fmlog; dir(fmlog); print(sorted(m for m in ('torch', 'rerun', 'mcap', 'open3d') if m in sys.modules))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert out.stdout.strip() == "[]", out.stderr


def test_fmlog_plan_is_the_call_and_the_room_whatever_was_imported_first():
    """`fmlog.plan` is the planning package and the one call at once: importing a submodule first (or
    after) leaves both working, in a fresh interpreter each way."""
    import subprocess
    import sys

    for first in ("import fmlog.plan.run_dir, fmlog", "import fmlog; fmlog.plan; import fmlog.plan.replay"):
        code = (f"{first}\nimport fmlog.plan.plan_run, fmlog.plan.api\n"
                "print(callable(fmlog.plan), fmlog.plan.run_dir.RUN_KIND, fmlog.plan.api.plan.__name__, "
                "type(fmlog.plan.plan).__name__)")
        out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
        assert out.stdout.split() == ["True", "plan", "plan", "module"], out.stdout + out.stderr
    with pytest.raises(fmlog.ProblemError):
        fmlog.plan(12345)  # the call reaches fmlog.plan.api.plan, which says what a problem is
    import inspect

    assert inspect.signature(fmlog.plan) == inspect.signature(fmlog.plan.api.plan)  # not (*args, **kwargs)
    assert "init" in inspect.signature(fmlog.plan).parameters
