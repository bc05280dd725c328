"""Renderer: metric depth, intrinsics/extrinsics conventions, robot visibility, errors."""

import math

import numpy as np
import pytest

from fmlog.errors import ConfigError, PerceptionError
from fmlog.render import CLASS_OBSTACLE, CLASS_ROBOT, BulletScene, RenderConfig, intrinsics, linearize_depth, look_at, render
from fmlog.scene.types import Obstacle, Problem

ARM_AWAY = np.array([math.pi, -1.2, 1.0, -1.0, -1.57, 0.0])  # arm reaching towards -x


def _backproject(depth, K, T):
    v, u = np.nonzero(np.isfinite(depth))
    z = depth[v, u].astype(np.float64)
    p = np.stack([(u - K[0, 2]) / K[0, 0] * z, (v - K[1, 2]) / K[1, 1] * z, z], axis=1)
    return p @ T[:3, :3].T + T[:3, 3]


@pytest.mark.parametrize("size", [(80, 60), (160, 120)])
@pytest.mark.parametrize("eye,target", [((0.0, 0.0, 0.5), (3.0, 0.2, 0.1)), ((0.5, -0.8, 1.2), (3.0, 0.9, 0.3))])
def test_plane_backprojection_within_1mm(size, eye, target):
    """A big box face rotated 30 deg about z, seen obliquely, back-projects onto its plane."""
    yaw = math.radians(30)
    wall = Obstacle("box", (0.2, 8.0, 8.0), (3.0, 0.0, 0.0), (math.cos(yaw / 2), 0, 0, math.sin(yaw / 2)), "wall")
    W, H = size
    T = look_at(np.array(eye), np.array(target))
    with BulletScene([wall], np.zeros(6)) as scene:
        depth, seg = scene.capture(T, W, H, 60.0, 0.05, 10.0)
    # TinyRenderer may leave a one-pixel border unrasterized; everything else sees the wall.
    assert np.isfinite(depth[1:-1, 1:-1]).all() and np.all(seg[np.isfinite(depth)] == CLASS_OBSTACLE)
    p = _backproject(depth, intrinsics(W, H, 60.0), T)
    Tw = wall.T_base_obstacle()
    local = (p - Tw[:3, 3]) @ Tw[:3, :3]
    # The face seen from the camera (at smaller x) is the -x face of the wall, at local x = -0.1.
    assert np.max(np.abs(local[:, 0] + 0.1)) <= 1e-3


def test_perpendicular_plane_depth_is_distance():
    wall = Obstacle("box", (0.2, 8.0, 8.0), (2.1, 0.0, 0.5), name="wall")
    T = look_at(np.array([0.0, 0.0, 0.5]), np.array([1.0, 0.0, 0.5]))
    with BulletScene([wall], np.zeros(6)) as scene:
        depth, _ = scene.capture(T, 80, 60, 50.0, 0.1, 4.0)
    np.testing.assert_allclose(depth, 2.0, atol=1e-3)


def test_linearize_depth_inverts_the_opengl_mapping():
    near, far = 0.05, 5.0
    z = np.array([[0.05, 0.3, 1.0, 4.9]])
    d = (far / (far - near)) * (1.0 - near / z)  # OpenGL window depth of metric z
    np.testing.assert_allclose(linearize_depth(d, near, far), z, rtol=1e-5)
    assert np.isinf(linearize_depth(np.ones((2, 2)), near, far)).all()


def test_look_at_is_opencv():
    T = look_at(np.array([1.0, 0.0, 0.0]), np.zeros(3))
    np.testing.assert_allclose(T[:3, 2], [-1, 0, 0], atol=1e-12)  # z forward, towards the target
    np.testing.assert_allclose(T[:3, 1], [0, 0, -1], atol=1e-12)  # y down
    np.testing.assert_allclose(np.linalg.det(T[:3, :3]), 1.0)


@pytest.fixture(scope="module")
def problem():
    obstacles = (
        Obstacle("box", (2.0, 2.0, 0.05), (0.0, 0.0, -0.025), name="table"),
        Obstacle("box", (0.2, 0.3, 0.4), (0.5, 0.3, 0.2), name="box"),
        Obstacle("cylinder", (0.06, 0.5, 0.0), (-0.3, 0.5, 0.25), name="can"),
    )
    q = np.array([0.3, -1.2, 1.4, -1.0, -1.57, 0.0])
    return Problem(1, 0, obstacles, q, q)


def test_every_view_contains_the_robot(problem):
    cfg = RenderConfig(width=80, height=60, num_cameras=6, min_robot_pixel_share=0.02)
    res = render(problem, cfg, np.random.default_rng(3))
    assert len(res.views) == 6
    for v in res.views:
        assert v.depth_m.shape == (60, 80) and v.depth_m.dtype == np.float32
        assert v.segmentation.dtype == np.int32 and set(np.unique(v.segmentation)) <= {0, 1, 2}
        assert np.mean(v.segmentation == CLASS_ROBOT) >= 0.02
        # the robot base (origin) projects into the image, in front of the camera
        p = np.linalg.inv(v.T_base_cam) @ np.array([0, 0, 0.3, 1.0])
        u, w = (v.K @ p[:3])[:2] / p[2]
        assert p[2] > 0 and 0 <= u < 80 and 0 <= w < 60
    s = res.summary()
    assert s["cameras"] == 6 and s["images"] >= 6


def test_render_is_deterministic(problem):
    cfg = RenderConfig(width=64, height=48, num_cameras=2)
    a = render(problem, cfg, np.random.default_rng(7))
    b = render(problem, cfg, np.random.default_rng(7))
    for va, vb in zip(a.views, b.views):
        np.testing.assert_array_equal(va.depth_m, vb.depth_m)
        np.testing.assert_array_equal(va.T_base_cam, vb.T_base_cam)


def test_unreachable_robot_share_raises(problem):
    cfg = RenderConfig(width=32, height=24, num_cameras=1, min_robot_pixel_share=0.9, max_tries=3)
    with pytest.raises(PerceptionError, match="camera 0"):
        render(problem, cfg, np.random.default_rng(0))


@pytest.mark.parametrize(
    "kwargs",
    [dict(near_m=0.0), dict(near_m=2.0, far_m=1.0), dict(width=4), dict(fov_deg=180.0),
     dict(distance_range_m=(2.0, 1.0)), dict(min_robot_pixel_share=1.5), dict(num_cameras=0)],
)
def test_bad_config(kwargs):
    with pytest.raises(ConfigError):
        RenderConfig(**kwargs)
