"""Depth rendering (`render`): random depth cameras of a problem's scene, via pybullet TinyRenderer.

Data flow: scene -> **render** -> segment. `render(problem, RenderConfig(), rng)` returns a
`RenderResult` with one `CameraView` per camera (depth_m, segmentation classes, K, T_base_cam).
pybullet is imported only inside this package.
"""

from fmlog.render.bullet import CLASS_BACKGROUND, CLASS_OBSTACLE, CLASS_ROBOT, BulletScene  # noqa: F401
from fmlog.render.camera import intrinsics, linearize_depth, look_at  # noqa: F401
from fmlog.render.config import RenderConfig  # noqa: F401
from fmlog.render.render import CameraView, RenderResult, render  # noqa: F401
