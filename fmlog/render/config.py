"""Configuration of the depth renderer (`fmlog.render`).

Camera sampling ranges, stated once: every camera looks at a target drawn uniformly in the box
`target_centre_m +- target_jitter_m` (the robot's workspace above the table); its eye sits at a
distance in `distance_range_m` from the target, at an elevation (above the target's horizontal
plane) in `elevation_range_deg` and an azimuth (about base z, 0 = +x) in `azimuth_range_deg`.
A view is kept only if at least `min_robot_pixel_share` of its pixels show the robot and the eye
is not inside an obstacle; otherwise it is resampled, at most `max_tries` times per camera.
"""

from __future__ import annotations

from dataclasses import dataclass

from fmlog.errors import ConfigError


def _range(name: str, r: tuple[float, float], lo: float = -float("inf"), hi: float = float("inf")) -> None:
    if len(r) != 2 or not (lo <= r[0] <= r[1] <= hi):
        raise ConfigError(f"RenderConfig.{name}={r!r}: need (min, max) with {lo} <= min <= max <= {hi}")


@dataclass(frozen=True)
class RenderConfig:
    """Renderer settings. Image size in pixels; fov is the vertical field of view."""

    width: int = 320
    height: int = 240
    fov_deg: float = 60.0  # vertical; square pixels (fx = fy)
    near_m: float = 0.05
    far_m: float = 5.0
    num_cameras: int = 6
    distance_range_m: tuple[float, float] = (1.3, 2.0)
    elevation_range_deg: tuple[float, float] = (15.0, 60.0)
    azimuth_range_deg: tuple[float, float] = (0.0, 360.0)
    target_centre_m: tuple[float, float, float] = (0.0, 0.0, 0.35)
    target_jitter_m: tuple[float, float, float] = (0.15, 0.15, 0.1)
    min_robot_pixel_share: float = 0.01
    max_tries: int = 50

    def __post_init__(self):
        if self.width < 8 or self.height < 8:
            raise ConfigError(f"RenderConfig width/height=({self.width}, {self.height}): need >= 8 pixels each")
        if not 1.0 <= self.fov_deg <= 170.0:
            raise ConfigError(f"RenderConfig.fov_deg={self.fov_deg}: allowed 1..170")
        if not 0.0 < self.near_m < self.far_m:
            raise ConfigError(f"RenderConfig near_m={self.near_m}, far_m={self.far_m}: need 0 < near < far")
        if self.num_cameras < 1 or self.max_tries < 1:
            raise ConfigError(f"RenderConfig num_cameras={self.num_cameras}, max_tries={self.max_tries}: need >= 1")
        _range("distance_range_m", self.distance_range_m, lo=self.near_m)
        _range("elevation_range_deg", self.elevation_range_deg, -89.0, 89.0)
        _range("azimuth_range_deg", self.azimuth_range_deg)
        if not 0.0 <= self.min_robot_pixel_share < 1.0:
            raise ConfigError(f"RenderConfig.min_robot_pixel_share={self.min_robot_pixel_share}: allowed [0, 1)")
        if any(j < 0 for j in self.target_jitter_m):
            raise ConfigError(f"RenderConfig.target_jitter_m={self.target_jitter_m}: must be >= 0")
