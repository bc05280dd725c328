"""Segmentation (`segment`): a depth view -> robot/obstacle-labelled cloud in the base frame.

Data flow: render -> **segment** -> reconstruct (obstacle points) and seed (the N-point cloud).
`segment(depth_m, segmentation, K, T_base_cam, q_rad, SegmentConfig(), rng)` -> `SegmentResult`.
"""

from fmlog.segment.config import LABEL_SOURCES, SegmentConfig  # noqa: F401
from fmlog.segment.geometry import backproject, capsule_clearance, posed_capsules  # noqa: F401
from fmlog.segment.segment import SegmentResult, segment  # noqa: F401
