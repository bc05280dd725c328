"""The render verb: six random depth cameras around a problem's robot and obstacles.

Second stage of the data flow (scene -> render -> segment). Each view carries depth, a class mask,
intrinsics and the OpenCV extrinsics T_base_cam, all in the robot base frame.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field

import numpy as np

from fmlog.errors import PerceptionError
from fmlog.render.bullet import CLASS_ROBOT, BulletScene
from fmlog.render.camera import intrinsics, look_at, sample_eye_target
from fmlog.render.config import RenderConfig
from fmlog.scene.types import Obstacle, Problem


@dataclass(frozen=True)
class CameraView:
    """One rendered depth view.

    depth_m (H, W) float32 [m]: depth along the optical axis (OpenCV z), +inf where nothing was hit.
    segmentation (H, W) int32: 0 background, 1 robot, 2 obstacle (the table included).
    K (3, 3) [px]; T_base_cam (4, 4): OpenCV camera (x right, y down, z forward) in the base frame.
    """

    depth_m: np.ndarray
    segmentation: np.ndarray
    K: np.ndarray
    T_base_cam: np.ndarray
    robot_pixel_share: float
    tries: int


@dataclass(frozen=True)
class RenderResult:
    views: tuple[CameraView, ...]
    problem_id: str
    time_s: float
    setup_s: float
    image_s: list[float] = field(default_factory=list)  # seconds per rendered image, rejected ones included

    def summary(self) -> dict[str, float | int | bool | str]:
        return {
            "time_s": self.time_s,
            "setup_s": self.setup_s,
            "images": len(self.image_s),
            "image_mean_s": float(np.mean(self.image_s)) if self.image_s else 0.0,
            "cameras": len(self.views),
            "tries": int(sum(v.tries for v in self.views)),
            "robot_share_min": float(min(v.robot_pixel_share for v in self.views)),
        }


def _eye_inside(eye_m: np.ndarray, obstacles: tuple[Obstacle, ...], margin_m: float = 0.02) -> bool:
    """True if the point lies inside (or within margin_m of) any obstacle primitive."""
    for ob in obstacles:
        T = ob.T_base_obstacle()
        p = T[:3, :3].T @ (eye_m - T[:3, 3])
        if ob.kind == "box" and np.all(np.abs(p) <= np.asarray(ob.size_m) / 2 + margin_m):
            return True
        if ob.kind == "cylinder" and np.hypot(p[0], p[1]) <= ob.size_m[0] + margin_m and abs(p[2]) <= ob.size_m[1] / 2 + margin_m:
            return True
        if ob.kind == "sphere" and np.linalg.norm(p) <= ob.size_m[0] + margin_m:
            return True
    return False


def render(problem: Problem, config: RenderConfig, rng: np.random.Generator) -> RenderResult:
    """Render `config.num_cameras` random depth views of `problem` at its start configuration.

    Raises PerceptionError if a camera cannot see enough of the robot within `config.max_tries`.
    """
    t0 = time.perf_counter()
    K = intrinsics(config.width, config.height, config.fov_deg)
    views, image_s = [], []
    with BulletScene(problem.obstacles, problem.start_rad) as scene:
        setup_s = time.perf_counter() - t0
        for cam in range(config.num_cameras):
            best_share = 0.0
            for tries in range(1, config.max_tries + 1):
                eye, target = sample_eye_target(rng, config)
                if _eye_inside(eye, problem.obstacles):
                    continue
                T_base_cam = look_at(eye, target)
                t_img = time.perf_counter()
                depth, seg = scene.capture(T_base_cam, config.width, config.height, config.fov_deg, config.near_m, config.far_m)
                image_s.append(time.perf_counter() - t_img)
                share = float(np.mean(seg == CLASS_ROBOT))
                best_share = max(best_share, share)
                if share >= config.min_robot_pixel_share and share > 0:
                    views.append(CameraView(depth, seg, K.copy(), T_base_cam, share, tries))
                    break
            else:
                raise PerceptionError(
                    f"{problem.problem_id} camera {cam}: no view with robot pixel share >= "
                    f"{config.min_robot_pixel_share} in max_tries={config.max_tries} (best {best_share:.4f})"
                )
    return RenderResult(tuple(views), problem.problem_id, time.perf_counter() - t0, setup_s, image_s)
