"""The segment verb for a cloud that did not come from a rendered view: label it and sample it.

Beside `segment` (one depth image -> labelled cloud): a user's own point cloud (a lidar, a fused
map, another camera stack) arrives as xyz in the robot base frame, with or without robot labels.
Without labels the robot is found by the same self-filter `segment` uses (the robot's capsules at
its current joint state, inflated by `SegmentConfig.self_filter_margin_m`).
"""

from __future__ import annotations

import time

import numpy as np

from fmlog.errors import PerceptionError
from fmlog.segment.config import SegmentConfig
from fmlog.segment.geometry import capsule_clearance, posed_capsules
from fmlog.segment.segment import SegmentResult, _sample


def segment_points(xyz_m, robot_mask, q_rad, config: SegmentConfig, rng: np.random.Generator,
                   *, source: str = "points") -> SegmentResult:
    """Label and sample a base-frame cloud.

    xyz_m (M, 3) [m] base frame (non-finite rows and rows outside the workspace crop are dropped);
    robot_mask (M,) bool (True = a point on the robot) or None (the self-filter decides at q_rad);
    q_rad (6,) [rad] the robot's joint state. Returns the `SegmentResult` of `segment` (labels 1
    robot, 0 obstacle; `points` (N, 4) the farthest-point sample the seed networks read).
    """
    t0 = time.perf_counter()
    xyz = np.asarray(xyz_m, dtype=np.float64)
    if xyz.ndim != 2 or xyz.shape[1] != 3:
        raise PerceptionError(f"segment({source}): xyz_m shape {xyz.shape}: expected (M, 3) [m]")
    mask = None if robot_mask is None else np.asarray(robot_mask, dtype=bool).reshape(-1)
    if mask is not None and len(mask) != len(xyz):
        raise PerceptionError(f"segment({source}): {len(mask)} labels for {len(xyz)} points")
    keep = np.all(np.isfinite(xyz), axis=1)
    keep &= np.all((xyz >= config.crop_min_m) & (xyz <= config.crop_max_m), axis=1)
    n_valid = int(np.all(np.isfinite(xyz), axis=1).sum())
    xyz = xyz[keep]
    if len(xyz) < config.min_points:
        raise PerceptionError(f"segment({source}): {len(xyz)} finite points inside the workspace crop "
                              f"{config.crop_min_m}..{config.crop_max_m} m of {len(keep)}; need min_points={config.min_points}")
    p0, p1, r = posed_capsules(np.asarray(q_rad, dtype=np.float64))
    label_filter = (capsule_clearance(xyz, p0, p1, r, config.self_filter_margin_m)
                    <= config.self_filter_margin_m).astype(np.int8)
    label_mask, agreement, iou = None, float("nan"), float("nan")
    if mask is not None:
        label_mask = mask[keep].astype(np.int8)
        agreement = float(np.mean(label_mask == label_filter))
        union = int(np.sum((label_mask == 1) | (label_filter == 1)))
        iou = float(np.sum((label_mask == 1) & (label_filter == 1)) / union) if union else 1.0
    labels = label_filter if label_mask is None else label_mask
    xyz32 = xyz.astype(np.float32)
    idx = _sample(xyz32, config.num_points, config.fps_bucket_height, rng)
    points = np.concatenate([xyz32[idx], labels[idx, None].astype(np.float32)], axis=1)
    return SegmentResult(xyz32, label_mask, label_filter, labels, points, xyz32[labels == 0], agreement, iou,
                         n_valid, time.perf_counter() - t0)
