"""`sample_problem(env, seed)`: one planning problem of a scene family, deterministic in (env, seed).

Start of the data flow. A scene is built (`families.build_scene`), then a goal and a start
configuration are rejection-sampled so that tool0 lies in two different target regions of the
scene, both within joint limits and free of obstacle and self contact (by the collision predicate
the caller passes: the pipeline and the commands pass the ground truth,
`fmlog.check.configs_in_collision`; the scene never imports `check`). Sampling is batched: the
arm's pose with the pan joint at 0 is computed for a batch of random joint vectors, then the pan angle is chosen to turn tool0
towards a random point of the region (the pan joint turns everything about the base axis). With `SceneConfig(goal_kind="pose")` the
goal is a tool pose instead (`fmlog.scene.pose_goals`): the problem then carries `goal_pose` and,
as `goal_rad`, the IK solution the sampler picked (what the expert plans to).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from fmlog.errors import ConfigError, ProblemError
from fmlog.robot import load_ur5e
from fmlog.scene.families import BUILDERS, Region, build_scene
from fmlog.scene.types import CollisionPredicate, Problem, ToolPose

# Joint ranges sampled (a subset of the limits) [rad]: the shoulder lifts the arm above the table.
_SAMPLE_LOW = np.array([-math.pi, -math.pi, -math.pi, -math.pi, -math.pi, -math.pi])
_SAMPLE_HIGH = np.array([math.pi, 0.0, math.pi, math.pi, math.pi, math.pi])


GOAL_KINDS = ("joint", "pose")


@dataclass(frozen=True)
class SceneConfig:
    """Sampling effort. batch: joint vectors per round; rounds: rounds per region;
    scene_attempts: scenes drawn (from the same generator) before giving up.
    goal_kind "pose": the goal is a tool pose in the region along its approach (`pose_goals`), solved
    by IK with `pose_candidates` poses x `ik_restarts` restarts per round; goal_rad is the sampler's pick."""

    batch: int = 1024
    rounds: int = 6
    scene_attempts: int = 20
    goal_kind: str = "joint"
    pose_candidates: int = 8
    ik_restarts: int = 32

    def __post_init__(self):
        for name in ("batch", "rounds", "scene_attempts", "pose_candidates", "ik_restarts"):
            v = getattr(self, name)
            if not (isinstance(v, int) and v >= 1):
                raise ConfigError(f"SceneConfig.{name} = {v!r}: must be an integer >= 1")
        if self.goal_kind not in GOAL_KINDS:
            raise ConfigError(f"SceneConfig.goal_kind = {self.goal_kind!r}: allowed {GOAL_KINDS}")


def sample_in_region(obstacles, region: Region, rng: np.random.Generator, config: SceneConfig,
                     in_collision: CollisionPredicate) -> np.ndarray | None:
    """A free configuration (6,) [rad] with tool0 in `region`, or None after config.rounds rounds."""
    robot = load_ur5e()
    for _ in range(config.rounds):
        q = rng.uniform(_SAMPLE_LOW, _SAMPLE_HIGH, (config.batch, 6))
        q[:, 0] = 0.0
        p0 = robot.fk(q)[:, :3, 3]  # (batch, 3) tool0 with pan = 0
        target = region.sample(rng, config.batch)
        pan = np.arctan2(target[:, 1], target[:, 0]) - np.arctan2(p0[:, 1], p0[:, 0])
        q[:, 0] = (pan + math.pi) % (2 * math.pi) - math.pi
        c, s = np.cos(q[:, 0]), np.sin(q[:, 0])
        p = np.stack([c * p0[:, 0] - s * p0[:, 1], s * p0[:, 0] + c * p0[:, 1], p0[:, 2]], 1)
        cand = q[region.contains(p)]
        for lo in range(0, len(cand), 32):
            chunk = cand[lo : lo + 32]
            bad = np.asarray(in_collision(obstacles, chunk), dtype=bool)
            if not bad.all():
                return chunk[int(np.flatnonzero(~bad)[0])]
    return None


def _sample_goal(obstacles, region: Region, rng: np.random.Generator, config: SceneConfig,
                 in_collision: CollisionPredicate) -> tuple[np.ndarray, ToolPose | None] | None:
    """(goal_rad, goal_pose or None) in `region`, or None: a free configuration, or for goal_kind "pose"
    a reachable tool pose and the sampler's pick among its free IK solutions."""
    if config.goal_kind == "joint":
        q = sample_in_region(obstacles, region, rng, config, in_collision)
        return None if q is None else (q, None)
    from fmlog.robot.ik import IkConfig
    from fmlog.scene.pose_goals import sample_pose_goal

    for _ in range(config.rounds):
        out = sample_pose_goal(obstacles, region, rng, config.pose_candidates, IkConfig(num_restarts=config.ik_restarts),
                               in_collision)
        if out is not None:
            return out[1], out[0]
    return None


def sample_problem(env: int, seed: int, *, in_collision: CollisionPredicate,
                   config: SceneConfig = SceneConfig()) -> Problem:
    """One problem of family `env` (one of ENV_IDS), deterministic in (env, seed).

    in_collision: (obstacles, q (M, 6) [rad]) -> (M,) bool; start and goal are drawn where it is False.
    """
    if env not in BUILDERS:
        raise ConfigError(f"env = {env!r}: must be one of {sorted(BUILDERS)}")
    if not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigError(f"seed = {seed!r}: must be an integer >= 0")
    rng = np.random.default_rng(np.random.SeedSequence([int(env), int(seed)]))
    for _ in range(config.scene_attempts):
        obstacles, regions = build_scene(env, rng)
        order = rng.permutation(len(regions))
        goal = start = None
        for gi in order:
            goal = _sample_goal(obstacles, regions[gi], rng, config, in_collision)
            if goal is not None:
                break
        if goal is None:
            continue
        for si in order:
            if si != gi:
                start = sample_in_region(obstacles, regions[si], rng, config, in_collision)
                if start is not None:
                    break
        if start is not None:
            return Problem(int(env), int(seed), obstacles, start, goal[0], goal_pose=goal[1])
    raise ProblemError(f"env {env} seed {seed}: no free start and goal found in {config.scene_attempts} scenes")
