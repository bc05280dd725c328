"""The pybullet side of rendering: one DIRECT client holding the robot and the obstacle primitives.

This is the only module in fmlog that imports pybullet. Body uids are mapped to classes here:
0 background, 1 robot, 2 obstacle (the table included).
"""

from __future__ import annotations

import os

import numpy as np


def _import_quietly():
    """pybullet prints a "build time" banner from C on import; keep the commands' output to their own lines."""
    saved = [os.dup(1), os.dup(2)]
    null = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(null, 1)
        os.dup2(null, 2)
        import pybullet

        return pybullet
    finally:
        os.dup2(saved[0], 1)
        os.dup2(saved[1], 2)
        for fd in (*saved, null):
            os.close(fd)


pb = _import_quietly()

from fmlog.errors import PerceptionError  # noqa: E402
from fmlog.render.camera import gl_view_matrix, linearize_depth  # noqa: E402
from fmlog.robot import load_ur5e  # noqa: E402
from fmlog.scene.types import Obstacle  # noqa: E402

CLASS_BACKGROUND, CLASS_ROBOT, CLASS_OBSTACLE = 0, 1, 2


def _shape_args(ob: Obstacle) -> tuple[dict, dict]:
    if ob.kind == "box":
        half = [s / 2 for s in ob.size_m]
        return dict(shapeType=pb.GEOM_BOX, halfExtents=half), dict(shapeType=pb.GEOM_BOX, halfExtents=half)
    if ob.kind == "cylinder":
        r, h = ob.size_m[0], ob.size_m[1]
        return (dict(shapeType=pb.GEOM_CYLINDER, radius=r, height=h),
                dict(shapeType=pb.GEOM_CYLINDER, radius=r, length=h))
    if ob.kind == "sphere":
        r = ob.size_m[0]
        return dict(shapeType=pb.GEOM_SPHERE, radius=r), dict(shapeType=pb.GEOM_SPHERE, radius=r)
    raise PerceptionError(f"obstacle {ob.name!r}: kind={ob.kind!r} cannot be rendered; allowed box, cylinder, sphere")


class BulletScene:
    """Context manager: a pybullet DIRECT client with the UR5e at q_rad (6,) and the obstacles.

    `class_of_uid` maps body uid -> class (1 robot, 2 obstacle).
    """

    def __init__(self, obstacles, q_rad: np.ndarray):
        self._obstacles = tuple(obstacles)
        self._q = np.asarray(q_rad, dtype=float)
        if self._q.shape != (6,):
            raise PerceptionError(f"start configuration shape {self._q.shape}: expected (6,)")
        self.client = -1
        self.class_of_uid: dict[int, int] = {}

    def __enter__(self) -> "BulletScene":
        self.client = pb.connect(pb.DIRECT)
        try:
            robot = pb.loadURDF(str(load_ur5e().urdf_path), useFixedBase=True, physicsClientId=self.client)
            for j in range(6):
                pb.resetJointState(robot, j, float(self._q[j]), physicsClientId=self.client)
            self.class_of_uid[robot] = CLASS_ROBOT
            for ob in self._obstacles:
                col, vis = _shape_args(ob)
                w, x, y, z = ob.quat_wxyz
                uid = pb.createMultiBody(
                    baseMass=0.0,
                    baseCollisionShapeIndex=pb.createCollisionShape(**col, physicsClientId=self.client),
                    baseVisualShapeIndex=pb.createVisualShape(**vis, rgbaColor=[0.8, 0.6, 0.4, 1], physicsClientId=self.client),
                    basePosition=list(ob.position_m), baseOrientation=[x, y, z, w], physicsClientId=self.client,
                )
                self.class_of_uid[uid] = CLASS_OBSTACLE
        except Exception:
            pb.disconnect(self.client)
            raise
        return self

    def __exit__(self, *exc) -> None:
        if self.client >= 0:
            pb.disconnect(self.client)
            self.client = -1

    def capture(self, T_base_cam: np.ndarray, width: int, height: int, fov_deg: float, near_m: float, far_m: float):
        """Render one view with TinyRenderer.

        Returns depth_m (H, W) float32 [m] (+inf where nothing is hit) and segmentation (H, W) int32 classes.
        """
        proj = pb.computeProjectionMatrixFOV(fov_deg, width / height, near_m, far_m)
        _, _, _, depth, seg = pb.getCameraImage(
            width, height, viewMatrix=gl_view_matrix(T_base_cam), projectionMatrix=proj, shadow=0,
            renderer=pb.ER_TINY_RENDERER, physicsClientId=self.client,
        )
        depth = np.asarray(depth, dtype=np.float64).reshape(height, width)
        uids = np.asarray(seg, dtype=np.int64).reshape(height, width)
        lut_keys = np.array(sorted(self.class_of_uid), dtype=np.int64)
        classes = np.zeros((height, width), dtype=np.int32)
        hit = uids >= 0
        idx = np.searchsorted(lut_keys, uids[hit])
        classes[hit] = np.array([self.class_of_uid[int(k)] for k in lut_keys], dtype=np.int32)[idx]
        return linearize_depth(depth, near_m, far_m), classes
