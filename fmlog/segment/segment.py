"""The segment verb: one depth view -> labelled base-frame cloud, its FPS sample and obstacle points.

Third stage of the data flow (render -> segment -> reconstruct / seed). Points are labelled
robot/obstacle twice: from the renderer's mask (ground truth) and by self-filtering against the
robot's capsules at the known joint state; the output uses `config.label_source`.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import fpsample
import numpy as np

from fmlog.errors import PerceptionError
from fmlog.segment.config import SegmentConfig
from fmlog.segment.geometry import backproject, capsule_clearance, posed_capsules

MASK_ROBOT = 1  # class id of the robot in the renderer's segmentation (fmlog.render.CLASS_ROBOT)


@dataclass(frozen=True)
class SegmentResult:
    """xyz_m (M, 3) float32 [m] base frame (cropped valid pixels); label_mask / label_filter (M,) int8
    (1 robot, 0 obstacle; label_mask is None without a mask); labels (M,) the chosen ones;
    points (N, 4) float32 = xyz + label; obstacle_xyz_m (M_obs, 3) float32 full-resolution obstacle points."""

    xyz_m: np.ndarray
    label_mask: np.ndarray | None
    label_filter: np.ndarray
    labels: np.ndarray
    points: np.ndarray
    obstacle_xyz_m: np.ndarray
    agreement: float  # share of points where mask and self-filter agree (NaN without a mask)
    robot_iou: float  # IoU of the robot class, mask vs self-filter (NaN without a mask)
    num_valid_pixels: int
    time_s: float

    def summary(self) -> dict[str, float | int | bool | str]:
        return {
            "time_s": self.time_s,
            "valid_pixels": self.num_valid_pixels,
            "points": int(len(self.xyz_m)),
            "robot_points": int(self.labels.sum()),
            "obstacle_points": int(len(self.obstacle_xyz_m)),
            "agreement": self.agreement,
            "robot_iou": self.robot_iou,
        }


def _check_inputs(depth_m, segmentation, K, T_base_cam, q_rad, camera: str) -> None:
    def bad(what: str) -> PerceptionError:
        return PerceptionError(f"segment({camera}): {what}")

    if depth_m.ndim != 2 or depth_m.size == 0:
        raise bad(f"depth_m shape {depth_m.shape}: expected non-empty (H, W)")
    if segmentation is not None and segmentation.shape != depth_m.shape:
        raise bad(f"segmentation shape {segmentation.shape} != depth_m shape {depth_m.shape}")
    if K.shape != (3, 3) or not np.all(np.isfinite(K)) or K[0, 0] <= 0 or K[1, 1] <= 0:
        raise bad(f"K shape {K.shape}: expected finite (3, 3) intrinsics with fx, fy > 0")
    if T_base_cam.shape != (4, 4) or not np.all(np.isfinite(T_base_cam)):
        raise bad(f"T_base_cam shape {T_base_cam.shape}: expected finite (4, 4)")
    R = T_base_cam[:3, :3]
    if not np.allclose(R @ R.T, np.eye(3), atol=1e-5) or np.linalg.det(R) < 0:
        raise bad("T_base_cam rotation is not orthonormal and right-handed")
    if q_rad.shape != (6,) or not np.all(np.isfinite(q_rad)):
        raise bad(f"q_rad shape {q_rad.shape}: expected finite (6,)")


def _sample(xyz: np.ndarray, n: int, h: int, rng: np.random.Generator) -> np.ndarray:
    """Indices (n,) of a farthest-point sample of xyz (M, 3); repeats rng-drawn points when M < n."""
    m = len(xyz)
    if m <= n:
        extra = rng.choice(m, size=n - m, replace=True) if n > m else np.empty(0, np.int64)
        return np.concatenate([np.arange(m), extra]).astype(np.int64)
    start = int(rng.integers(m))
    return fpsample.bucket_fps_kdline_sampling(xyz, n, h=h, start_idx=start).astype(np.int64)


def segment(depth_m, segmentation, K, T_base_cam, q_rad, config: SegmentConfig, rng: np.random.Generator,
            *, camera: str = "camera") -> SegmentResult:
    """Label and sample one depth view.

    depth_m (H, W) [m] (inf/NaN/<=0 = no return); segmentation (H, W) int classes (1 robot) or None;
    K (3, 3) [px]; T_base_cam (4, 4) OpenCV; q_rad (6,) the robot's joint state. `camera` names the
    view in error messages.
    """
    t0 = time.perf_counter()
    depth_m, K, T_base_cam = np.asarray(depth_m), np.asarray(K, float), np.asarray(T_base_cam, float)
    q_rad = np.asarray(q_rad, float)
    segmentation = None if segmentation is None else np.asarray(segmentation)
    _check_inputs(depth_m, segmentation, K, T_base_cam, q_rad, camera)

    xyz, flat = backproject(depth_m, K, T_base_cam)
    n_valid = len(xyz)
    keep = np.all((xyz >= config.crop_min_m) & (xyz <= config.crop_max_m), axis=1)
    xyz, flat = xyz[keep], flat[keep]
    if len(xyz) < config.min_points:
        raise PerceptionError(
            f"segment({camera}): {len(xyz)} points inside the workspace crop ({n_valid} valid of "
            f"{depth_m.size} pixels, {int(np.isnan(depth_m).sum())} NaN); need min_points={config.min_points}"
        )
    p0, p1, r = posed_capsules(q_rad)
    label_filter = (capsule_clearance(xyz, p0, p1, r, config.self_filter_margin_m) <= config.self_filter_margin_m).astype(np.int8)
    label_mask, agreement, iou = None, float("nan"), float("nan")
    if segmentation is not None:
        label_mask = (segmentation.reshape(-1)[flat] == MASK_ROBOT).astype(np.int8)
        agreement = float(np.mean(label_mask == label_filter))
        union = int(np.sum((label_mask == 1) | (label_filter == 1)))
        iou = float(np.sum((label_mask == 1) & (label_filter == 1)) / union) if union else 1.0
    if config.label_source == "mask" and label_mask is None:
        raise PerceptionError(f"segment({camera}): label_source='mask' needs a segmentation image, got None")
    labels = label_mask if config.label_source == "mask" else label_filter

    xyz32 = xyz.astype(np.float32)
    idx = _sample(xyz32, config.num_points, config.fps_bucket_height, rng)
    points = np.concatenate([xyz32[idx], labels[idx, None].astype(np.float32)], axis=1)
    return SegmentResult(xyz32, label_mask, label_filter, labels, points, xyz32[labels == 0], agreement, iou,
                         n_valid, time.perf_counter() - t0)
