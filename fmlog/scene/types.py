"""Scene data types: typed obstacle primitives and the planning problem.

Poses are T_base_obstacle: position [m] and a unit quaternion, wxyz, in the robot base frame.
Sizes: box `size_m` = full extents (x, y, z); cylinder `size_m` = (radius, height, 0) with its
axis along the obstacle's local z; sphere `size_m` = (radius, 0, 0). The table/floor is an ordinary
box obstacle whose top face is at z = 0 (named "table").
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Callable, Sequence

import numpy as np

from fmlog.rotations import rotation_from_quat_wxyz

if TYPE_CHECKING:
    from fmlog.scene.motions import Motions

FORMAT_VERSION = 1
OBSTACLE_KINDS = ("box", "cylinder", "sphere")
NUM_WAYPOINTS = 128  # T: waypoints of every project trajectory, start and goal included
TRAJECTORY_DT_S = 0.05  # time between waypoints [s]; a trajectory lasts (T - 1) * dt = 6.35 s
ENV_IDS = (1, 2, 3, 4, 5, 6, 7)  # scene families (names: fmlog.scene.families.FAMILY_NAMES)
UNSEEN_ENVS = (7,)  # held out of training entirely ("unseen"); the others are "seen"
SEEN_ENVS = tuple(e for e in ENV_IDS if e not in UNSEEN_ENVS)


@dataclass(frozen=True)
class Obstacle:
    """One primitive obstacle."""

    kind: str  # one of OBSTACLE_KINDS
    size_m: tuple[float, float, float]
    position_m: tuple[float, float, float]
    quat_wxyz: tuple[float, float, float, float] = (1.0, 0.0, 0.0, 0.0)
    name: str = ""

    def T_base_obstacle(self) -> np.ndarray:
        """(4, 4) pose of the obstacle in the base frame."""
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = rotation_from_quat_wxyz(self.quat_wxyz), self.position_m
        return T


@dataclass(frozen=True)
class ToolPose:
    """A goal for tool0: position [m] and unit quaternion (wxyz) in the base frame."""

    position_m: tuple[float, float, float]
    quat_wxyz: tuple[float, float, float, float]

    def T_base_tool(self) -> np.ndarray:
        """(4, 4) T_base_tool0 asked for."""
        T = np.eye(4)
        T[:3, :3], T[:3, 3] = rotation_from_quat_wxyz(self.quat_wxyz), self.position_m
        return T

    def as_list(self) -> list[float]:
        """[x, y, z, qw, qx, qy, qz], the command-line spelling."""
        return [float(v) for v in (*self.position_m, *self.quat_wxyz)]


@dataclass(frozen=True)
class Problem:
    """A planning problem: obstacles (true primitives), start and goal joint configurations.

    With `goal_pose`, the goal is that tool pose (any IK solution reaches it): the planner solves
    IK and plans to the solutions; `goal_rad` is then optional (None), and when present it is the
    configuration the scene sampler picked for that pose (the expert's goal, a reference)."""

    env: int  # scene family, one of ENV_IDS (UNSEEN_ENVS are held out)
    seed: int
    obstacles: tuple[Obstacle, ...]
    start_rad: np.ndarray = field(repr=False)  # (6,)
    goal_rad: np.ndarray | None = field(repr=False)  # (6,), or None with a goal_pose
    version: int = FORMAT_VERSION
    goal_pose: ToolPose | None = None
    motions: "Motions | None" = None  # moving obstacles of a dynamic scenario (fmlog.scene.motions); None: static

    @property
    def problem_id(self) -> str:
        """Stable identifier: env and seed (and "-pose" for a tool-pose goal, "-<scenario>" with motions)."""
        return (f"env{self.env}-seed{self.seed}" + ("-pose" if self.goal_pose is not None else "")
                + (f"-{self.motions.scenario}" if self.motions is not None else ""))


# The scene asks whether configurations are free through a predicate it is given (the pipeline and
# the commands pass `fmlog.check.configs_in_collision`, the ground truth), so `scene` never imports
# `check`: (obstacles, q_rad (M, 6) [rad]) -> (M,) bool, True = obstacle or self contact.
CollisionPredicate = Callable[[Sequence[Obstacle], np.ndarray], np.ndarray]
