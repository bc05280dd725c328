"""Configuration of the segmentation stage (`fmlog.segment`)."""

from __future__ import annotations

from dataclasses import dataclass

from fmlog.errors import ConfigError

LABEL_SOURCES = ("self_filter", "mask")


@dataclass(frozen=True)
class SegmentConfig:
    """Back-projection, labelling and sampling settings.

    Points outside the workspace box crop_min_m..crop_max_m [m] (base frame) are dropped.
    `label_source` picks the output labels: "self_filter" (robot capsules inflated by
    self_filter_margin_m, what a real camera must do) or "mask" (the renderer's ground truth).
    Fewer than `min_points` valid points is a PerceptionError; between min_points and num_points
    the sampled cloud repeats points (drawn with the rng) to keep its fixed size.
    """

    num_points: int = 1024
    self_filter_margin_m: float = 0.01
    min_points: int = 64
    label_source: str = "self_filter"
    crop_min_m: tuple[float, float, float] = (-1.0, -1.0, -0.06)
    crop_max_m: tuple[float, float, float] = (1.0, 1.0, 1.2)
    fps_bucket_height: int = 7  # fpsample bucket_fps_kdline_sampling h (bucket size 2**h)

    def __post_init__(self):
        if self.num_points < 1:
            raise ConfigError(f"SegmentConfig.num_points={self.num_points}: need >= 1")
        if not 1 <= self.min_points:
            raise ConfigError(f"SegmentConfig.min_points={self.min_points}: need >= 1")
        if not 0.0 <= self.self_filter_margin_m <= 0.2:
            raise ConfigError(f"SegmentConfig.self_filter_margin_m={self.self_filter_margin_m}: allowed [0, 0.2] m")
        if self.label_source not in LABEL_SOURCES:
            raise ConfigError(f"SegmentConfig.label_source={self.label_source!r}: allowed {LABEL_SOURCES}")
        if len(self.crop_min_m) != 3 or len(self.crop_max_m) != 3 or any(
            a >= b for a, b in zip(self.crop_min_m, self.crop_max_m)
        ):
            raise ConfigError(f"SegmentConfig crop_min_m={self.crop_min_m}, crop_max_m={self.crop_max_m}: need min < max per axis")
        if not 1 <= self.fps_bucket_height <= 12:
            raise ConfigError(f"SegmentConfig.fps_bucket_height={self.fps_bucket_height}: allowed 1..12")
