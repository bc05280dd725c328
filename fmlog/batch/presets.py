"""Named sizes of the pipelines: `smoke` (tests), `cpu` (this 2-core machine), `paper` (the paper's).

Dataset sizes count *kept* problems (expert solution feasible on the ground truth). Envs 1-6 are
split 80/20 into train/val by seed order per env; env 7 is held out entirely ("unseen").
"""

from __future__ import annotations

from dataclasses import dataclass

from fmlog.errors import ConfigError
from fmlog.expert import ExpertConfig
from fmlog.render import RenderConfig
from fmlog.scene.types import UNSEEN_ENVS


@dataclass(frozen=True)
class GeneratePreset:
    name: str
    seen_per_env: int  # kept problems per seen env (SEEN_ENVS; train + val)
    unseen: int  # kept problems per unseen env (UNSEEN_ENVS)
    render: RenderConfig
    expert: ExpertConfig
    # Refinement on the true obstacles: chunks of optimizer iterations, each continuing from the
    # last, stopping at the first chunk the ground-truth checker accepts.
    refine_schedule: tuple[int, ...] = (15, 35)
    refine_seeds: int = 2  # copies of the smoothed path optimized together (they differ by particle noise)
    val_fraction: float = 0.2
    record_images: bool = True
    max_attempts_factor: float = 4.0  # stop an env after this many attempts per wanted problem
    # The expert's sphere validity uses radius = capsule + 2 cm + this (spheres fitted with a 2 cm
    # overshoot; -0.015 leaves 5 mm). The ground-truth checker judges the result anyway.
    validity_margin_m: float = -0.015
    # Where the start or goal is closer than that to an obstacle, the margin shrinks to admit them,
    # down to this (the spheres then undercut the capsules by up to 2 cm; the refinement on the true
    # obstacles and the checker take it from there); below it the expert plans on fcl itself.
    min_validity_margin_m: float = -0.04
    motion_step_rad: float = 0.05  # edge check resolution of the expert (the checker then uses 0.01)
    # "pose": every goal is a tool pose in a target region (shelf cell, drawer, bin, ...), its goal_rad
    # the sampler's IK pick, which the expert plans to (`fmlog generate --goal-kind pose`)
    goal_kind: str = "joint"

    def __post_init__(self):
        from fmlog.scene.sampler import GOAL_KINDS

        if self.goal_kind not in GOAL_KINDS:
            raise ConfigError(f"GeneratePreset.goal_kind = {self.goal_kind!r}: allowed {GOAL_KINDS}",
                              field="GeneratePreset.goal_kind")
        if not self.refine_schedule or any(not isinstance(n, int) or n < 1 for n in self.refine_schedule):
            raise ConfigError(f"GeneratePreset {self.name!r}: refine_schedule={self.refine_schedule!r}; need "
                              "positive integers (iterations per chunk)")

    def wanted(self, env: int) -> int:
        return self.unseen if env in UNSEEN_ENVS else self.seen_per_env


GENERATE_PRESETS: dict[str, GeneratePreset] = {
    "smoke": GeneratePreset("smoke", seen_per_env=2, unseen=2,
                            render=RenderConfig(width=64, height=48, num_cameras=6, max_tries=100),
                            expert=ExpertConfig(),
                            refine_schedule=(5, 5), refine_seeds=2, val_fraction=0.5),
    "cpu": GeneratePreset("cpu", seen_per_env=70, unseen=35,
                          render=RenderConfig(width=160, height=120),
                          expert=ExpertConfig()),
    # paper: spheres 1 cm inside the capsules for the expert (measured side by side on 28 problems:
    # kept 75 % -> 89 %, expert 4.8 -> 2.1 s per kept problem; the refinement on the true obstacles
    # and the checker still decide). cpu keeps -0.015 so /work/data/cpu stays reproducible at HEAD.
    # Rendered at 160 x 120, the resolution `fmlog eval` and the planner's perception budget use, so the
    # networks train on clouds of the density they are evaluated on (issue 23; was 320 x 240).
    "paper": GeneratePreset("paper", seen_per_env=630, unseen=634,
                            render=RenderConfig(width=160, height=120),
                            expert=ExpertConfig(), validity_margin_m=-0.03),
}


def generate_preset(name: str) -> GeneratePreset:
    if name not in GENERATE_PRESETS:
        raise ConfigError(f"generate preset {name!r}: allowed {sorted(GENERATE_PRESETS)}", field="GeneratePreset.name")
    return GENERATE_PRESETS[name]
