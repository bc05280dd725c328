"""A session's eyes: one fixed depth camera, rendered, segmented and reconstructed at every tick.

render -> segment -> reconstruct, as `fmlog.plan.plan.perceive` wires them for one plan, but on
the scene as it is at the tick (static obstacles + the moving ones now, the robot at its current
configuration) and through the camera drawn once at the session's start (`choose_camera`: the
renderer's own camera sampling, from the session's render stream), so successive views compare.
The reconstruction frees the robot's volume at its current configuration (its spheres grown by
`ReconstructConfig.robot_clearance_m`, which covers the robot points the self-filter leaves) and at
the goal (grown only by `goal_clearance_m`: the camera does not see the robot there, and a goal a
millimetre from an obstacle would otherwise free the obstacle's near face, hiding it from the final
approach).
"""

from __future__ import annotations

import dataclasses
import time
from dataclasses import dataclass

import numpy as np

from fmlog.reconstruct import ObservedView, reconstruct
from fmlog.render import BulletScene, render
from fmlog.scene.types import Obstacle, Problem
from fmlog.segment import segment


@dataclass(frozen=True)
class Camera:
    """The session's camera: K (3, 3) [px], T_base_cam (4, 4) OpenCV, image size and clipping of `RenderConfig`."""

    K: np.ndarray
    T_base_cam: np.ndarray
    width: int
    height: int
    fov_deg: float
    near_m: float
    far_m: float


@dataclass
class TickPerception:
    """One tick's view and what the planner makes of it.

    depth_m (H, W) float32, segmentation (H, W) int32; points (N, 4) float32 (the seeds' condition:
    xyz [m] + label); xyz_m / labels: the full labelled cloud; sdf: VoxelSdf; mesh_vertices_m (V, 3) /
    mesh_triangles (F, 3). times_s: render, segment, reconstruct [s]."""

    depth_m: np.ndarray
    segmentation: np.ndarray
    points: np.ndarray
    xyz_m: np.ndarray
    labels: np.ndarray
    sdf: object
    mesh_vertices_m: np.ndarray
    mesh_triangles: np.ndarray
    times_s: dict


def choose_camera(problem: Problem, obstacles: tuple[Obstacle, ...], render_config, rng: np.random.Generator) -> Camera:
    """The renderer's first acceptable camera of the scene at t = 0 (obstacles: static + moving then)."""
    view = render(dataclasses.replace(problem, obstacles=obstacles, motions=None),
                  dataclasses.replace(render_config, num_cameras=1), rng).views[0]
    c = render_config
    return Camera(view.K, view.T_base_cam, c.width, c.height, c.fov_deg, c.near_m, c.far_m)


def capture(obstacles: tuple[Obstacle, ...], q_rad: np.ndarray, camera: Camera) -> tuple[np.ndarray, np.ndarray, float]:
    """(depth_m (H, W) float32, segmentation (H, W) int32, seconds) of the scene from the camera."""
    t0 = time.perf_counter()
    with BulletScene(obstacles, np.asarray(q_rad, dtype=float)) as scene:
        depth, seg = scene.capture(camera.T_base_cam, camera.width, camera.height, camera.fov_deg, camera.near_m,
                                   camera.far_m)
    return depth.astype(np.float32), seg.astype(np.int32), time.perf_counter() - t0


@dataclass
class TickView:
    """One tick's rendered and segmented view, before any reconstruction: depth_m (H, W), segmentation
    (H, W), the segmentation result (`fmlog.segment`) and the render time [s]."""

    depth_m: np.ndarray
    segmentation: np.ndarray
    segmented: object
    render_s: float


def observe_tick(obstacles: tuple[Obstacle, ...], q_rad: np.ndarray, camera: Camera, segment_config,
                 rng: np.random.Generator) -> TickView:
    """Render the scene now and segment the view (the robot at q_rad)."""
    depth, seg, t_render = capture(obstacles, q_rad, camera)
    s = segment(depth, seg, camera.K, camera.T_base_cam, q_rad, segment_config, rng, camera="session camera")
    return TickView(depth, seg, s, t_render)


def reconstruct_tick(view: TickView, q_rad: np.ndarray, goal_rad: np.ndarray, camera: Camera, reconstruct_config,
                     goal_clearance_m: float | None = None) -> TickPerception:
    """The collision field of a view, the robot's volume freed at q_rad and goal_rad (goal_clearance_m [m]:
    beyond the goal's spheres, None: the reconstruction's robot_clearance_m). A view can be reconstructed
    again with another clearance without rendering or segmenting it again."""
    s = view.segmented
    if goal_clearance_m is not None:
        reconstruct_config = dataclasses.replace(reconstruct_config, goal_clearance_m=goal_clearance_m)
    rc = reconstruct([ObservedView(view.depth_m, camera.K, camera.T_base_cam, s.obstacle_xyz_m, name="session camera")],
                     reconstruct_config, robot_q_rad=np.stack([np.asarray(q_rad, float), np.asarray(goal_rad, float)]))
    return TickPerception(view.depth_m, view.segmentation, s.points.astype(np.float32), s.xyz_m, s.labels, rc.sdf,
                          np.asarray(rc.mesh_vertices_m), np.asarray(rc.mesh_triangles),
                          {"render": view.render_s, "segment": s.time_s, "reconstruct": rc.time_s})


def perceive_tick(obstacles: tuple[Obstacle, ...], q_rad: np.ndarray, goal_rad: np.ndarray, camera: Camera,
                  segment_config, reconstruct_config, rng: np.random.Generator,
                  goal_clearance_m: float | None = None) -> TickPerception:
    """Render the scene now, segment the view, reconstruct the collision field (`observe_tick`, then
    `reconstruct_tick`). Raises PerceptionError (from the stages) when the view holds too little."""
    view = observe_tick(obstacles, q_rad, camera, segment_config, rng)
    return reconstruct_tick(view, q_rad, goal_rad, camera, reconstruct_config, goal_clearance_m)
