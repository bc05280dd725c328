"""Dynamic scenarios: a scene family's problem plus moving obstacles, deterministic in (scenario, seed).

Start of the data flow of a closed-loop session (`fmlog.session`): `sample_scenario(name, seed,
in_collision=...)` builds the static problem (`sample_problem` of the scenario's family for this seed)
and its `motions` section (`fmlog.scene.motions`). The moving obstacles aim at the robot's way from
start to goal, read off the straight-line plan (joint interpolation, `NUM_WAYPOINTS` waypoints of
`TRAJECTORY_DT_S`): the tool position at a fraction f of that plan, reached at f x 6.35 s.

- "human-reach": a human arm (upper arm 0.30 m, forearm 0.27 m, hand 0.18 m; capsule radii 5, 4 and
  4.5 cm) rests outside the workspace (hand tip 0.9-1.1 m from the base axis, shoulder 0.35-0.5 m above
  the table), reaches with its hand tip to a point of the robot's way (f in 0.35-0.75, inside the
  workspace: within 0.8 m of the base axis, 5-80 cm above the table, not inside a static obstacle),
  holds 0.3-1.5 s and withdraws to rest. The shoulder leans 0.15-0.35 m towards the target; the elbow
  bends downwards (two-link geometry, segment lengths exact at every waypoint). Reach and withdrawal
  are min-jerk with peak hand speeds drawn in 0.2-1.5 m/s (no point of the arm is faster). Shelves or
  tabletop scenes (by seed parity).
- "sliding-box": a box (10-18 cm) slides in a straight line at a constant 0.2-1.0 m/s, horizontally
  across the robot's way at f in 0.3-0.7, crossing it at about the time the straight-line plan is there
  (-1.0..+0.5 s), from 0.6 m on one side to 0.6 m on the other. Tabletop, pillars or bins scenes.
- "drop-in": a box (10-16 cm) appears at 1.0-2.5 s, 0.3 m above the spot the robot's current plan's
  tool reaches 0.8-1.4 s later, and falls onto it in 0.3 s (`DropOnPlan`, resolved by the session).
  Tabletop or bins scenes.
- "static": no moving obstacle (the control), families 1-6 by seed.

Every scenario's start is free at t = 0 and its goal at the end (the obstacles' last poses); a draw
that fails is redrawn from the same generator (50 times, then on the scenario's next family).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from fmlog.errors import ConfigError, ProblemError
from fmlog.robot import load_ur5e
from fmlog.scene.motions import CapsuleChain, DropOnPlan, Motions, RigidMotion, Shape
from fmlog.scene.sampler import sample_problem
from fmlog.scene.types import NUM_WAYPOINTS, TRAJECTORY_DT_S, CollisionPredicate, Problem

SCENARIOS = ("human-reach", "sliding-box", "drop-in", "static")
_ENVS = {"human-reach": (1, 2), "sliding-box": (2, 4, 6), "drop-in": (2, 6), "static": (1, 2, 3, 4, 5, 6)}
SESSION_DURATION_S = 12.0  # how long a session of a scenario may last (the straight-line plan takes 6.35 s)
PLAN_DURATION_S = (NUM_WAYPOINTS - 1) * TRAJECTORY_DT_S
ARM_SEGMENTS = ("upper_arm", "forearm", "hand")
ARM_LENGTHS_M = (0.30, 0.27, 0.18)
ARM_RADII_M = (0.05, 0.04, 0.045)
HUMAN_SPEED_M_S = (0.2, 1.5)
_ATTEMPTS = 50


MOVING_NAMES = ("arm", "sliding_box", "drop_box")  # the scenarios' moving obstacles (the arm's parts: "arm/...")


def is_moving_obstacle(name: str) -> bool:
    """Whether an obstacle name is one of the scenarios' moving obstacles (or a part of one)."""
    return name.split("/", 1)[0] in MOVING_NAMES


def straight_tool_path(problem: Problem) -> np.ndarray:
    """(T, 3) [m]: tool0 along the straight-line (joint-interpolated) plan from start to goal."""
    s = np.linspace(0.0, 1.0, NUM_WAYPOINTS)[:, None]
    q = np.asarray(problem.start_rad) + s * (np.asarray(problem.goal_rad) - np.asarray(problem.start_rad))
    return load_ur5e().tool_positions(q)


def _in_workspace(p: np.ndarray) -> bool:
    return bool(math.hypot(p[0], p[1]) <= 0.8 and 0.05 <= p[2] <= 0.8)


def _inside_static(problem: Problem, p: np.ndarray, margin_m: float) -> bool:
    """p (3,) within margin_m of a static obstacle's box/cylinder/sphere (conservative box test)."""
    for o in problem.obstacles:
        T = o.T_base_obstacle()
        local = T[:3, :3].T @ (p - T[:3, 3])
        half = np.asarray(o.size_m) / 2 if o.kind == "box" else np.array([o.size_m[0], o.size_m[0],
                                                                             o.size_m[1] / 2 if o.kind == "cylinder" else o.size_m[0]])
        if np.all(np.abs(local) <= half + margin_m):
            return True
    return False


def _way_point(problem: Problem, rng: np.random.Generator, f_range) -> tuple[np.ndarray, float, np.ndarray] | None:
    """(point (3,), time [s], path tangent (3,)) at a random fraction f of the straight-line plan."""
    path = straight_tool_path(problem)
    for f in rng.permutation(np.linspace(*f_range, 9)):  # the first fraction (in a drawn order) that qualifies
        i = int(round(f * (NUM_WAYPOINTS - 1)))
        p = path[i] + rng.uniform(-0.05, 0.05, 3)
        tangent = path[min(i + 2, NUM_WAYPOINTS - 1)] - path[max(i - 2, 0)]
        if _in_workspace(p) and not _inside_static(problem, p, 0.06) and np.linalg.norm(tangent) > 1e-6:
            return p, i * TRAJECTORY_DT_S, tangent / np.linalg.norm(tangent)
    return None


def _elbow(S: np.ndarray, W: np.ndarray, a: float, b: float) -> np.ndarray:
    """The elbow (3,) of a two-link arm S -> E -> W (|SE| = a, |EW| = b), bent downwards."""
    axis = W - S
    D = float(np.linalg.norm(axis))
    u = axis / D
    x = (a * a - b * b + D * D) / (2 * D)
    h = math.sqrt(max(a * a - x * x, 0.0))
    down = np.array([0.0, 0.0, -1.0]) - u * (-u[2])  # -z without its component along the axis
    if np.linalg.norm(down) < 1e-6:
        down = np.array([1.0, 0.0, 0.0]) - u * u[0]
    return S + x * u + h * down / np.linalg.norm(down)


def _arm_pose(S: np.ndarray, tip: np.ndarray) -> np.ndarray:
    """(4, 3): shoulder, elbow, wrist, hand tip with the hand along S -> tip; S moves in until reachable."""
    a, b, c = ARM_LENGTHS_M
    u = (tip - S) / np.linalg.norm(tip - S)
    W = tip - c * u
    D = float(np.linalg.norm(W - S))
    if D > a + b - 0.02:  # out of reach: the person steps in
        S = W - (a + b - 0.02) * (W - S) / D
    return np.stack([S, _elbow(S, W, a, b), W, tip])


def _human_reach(problem: Problem, rng: np.random.Generator) -> Motions | None:
    way = _way_point(problem, rng, (0.35, 0.75))
    if way is None:
        return None
    target, t_way, _ = way
    az = math.atan2(target[1], target[0]) + rng.uniform(-0.4, 0.4)
    out = np.array([math.cos(az), math.sin(az), 0.0])  # from the base out towards the person
    z_s = rng.uniform(0.35, 0.5)
    tip_r = rng.uniform(0.9, 1.1)
    # rest: upper arm hanging, forearm and hand pointing in, hand tip tip_r from the base axis
    a, b, c = ARM_LENGTHS_M
    S_rest = np.array([*(out[:2] * (tip_r + b + c)), z_s])
    rest = np.stack([S_rest, S_rest + [0, 0, -a], S_rest + [0, 0, -a] - out * b, S_rest + [0, 0, -a] - out * (b + c)])
    lean = rng.uniform(0.15, 0.35)
    toward = target - S_rest
    toward[2] = 0.0
    S_reach = S_rest + lean * toward / np.linalg.norm(toward) + [0, 0, -0.05]
    reach = _arm_pose(S_reach, target)
    dist = float(np.linalg.norm(reach[3] - rest[3]))
    t_reach = 1.875 * dist / rng.uniform(*HUMAN_SPEED_M_S)
    t_back = 1.875 * dist / rng.uniform(*HUMAN_SPEED_M_S)
    t_arrive = max(t_way + rng.uniform(-1.5, 0.5), t_reach + 0.2)
    hold = rng.uniform(0.3, 1.5)
    times = (0.0, t_arrive - t_reach, t_arrive, t_arrive + hold, t_arrive + hold + t_back)
    pts = [rest, rest, reach, reach, rest]
    arm = CapsuleChain("arm", ARM_SEGMENTS, ARM_RADII_M, tuple(float(t) for t in times),
                       tuple(tuple(tuple(float(x) for x in p) for p in pose) for pose in pts), "min_jerk")
    if arm.max_speed_m_s() > HUMAN_SPEED_M_S[1] + 1e-9:
        return None
    return Motions("human-reach", SESSION_DURATION_S, (arm,))


def _sliding_box(problem: Problem, rng: np.random.Generator) -> Motions | None:
    way = _way_point(problem, rng, (0.3, 0.7))
    if way is None:
        return None
    X, t_way, tangent = way
    side = np.cross(tangent, [0.0, 0.0, 1.0])
    if np.linalg.norm(side) < 0.2:  # the way is near vertical here: slide along x
        side = np.array([1.0, 0.0, 0.0])
    side = side / np.linalg.norm(side) * rng.choice([-1.0, 1.0])
    v = rng.uniform(0.2, 1.0)
    t_cross = max(t_way + rng.uniform(-1.0, 0.5), 0.0)
    size = tuple(float(s) for s in rng.uniform(0.10, 0.18, 3))
    t0, t1 = t_cross - 0.6 / v, t_cross + 0.6 / v
    p0, p1 = X - 0.6 * side, X + 0.6 * side
    if t0 < 0.0:  # already on its way at t = 0
        p0, t0 = X - side * v * t_cross, 0.0
    ident = (1.0, 0.0, 0.0, 0.0)
    box = RigidMotion("sliding_box", Shape("box", size), (float(t0), float(t1)),
                      (tuple(float(x) for x in p0), tuple(float(x) for x in p1)), (ident, ident), "linear")
    return Motions("sliding-box", SESSION_DURATION_S, (box,))


def _drop_in(problem: Problem, rng: np.random.Generator) -> Motions:
    size = tuple(float(s) for s in rng.uniform(0.10, 0.16, 3))
    drop = DropOnPlan("drop_box", Shape("box", size), float(rng.uniform(1.0, 2.5)), float(rng.uniform(0.8, 1.4)),
                      0.3, 0.3)
    return Motions("drop-in", SESSION_DURATION_S, (drop,))


def _free_at_ends(problem: Problem, motions: Motions, in_collision: CollisionPredicate) -> bool:
    q = np.stack([problem.start_rad, problem.goal_rad])
    start_bad = in_collision(problem.obstacles + motions.obstacles_at(0.0), q[:1])[0]
    goal_bad = in_collision(problem.obstacles + motions.obstacles_at(motions.duration_s), q[1:])[0]
    return not (start_bad or goal_bad)


def sample_scenario(name: str, seed: int, *, in_collision: CollisionPredicate) -> Problem:
    """The problem of scenario `name` (one of SCENARIOS) for `seed`, with its `motions`; deterministic."""
    if name not in SCENARIOS:
        raise ConfigError(f"scenario {name!r}: allowed {', '.join(SCENARIOS)}", field="scenario")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)) or seed < 0:
        raise ConfigError(f"seed = {seed!r}: must be an integer >= 0", field="seed")
    envs = _ENVS[name]
    rng = np.random.default_rng(np.random.SeedSequence([SCENARIOS.index(name) + 1000, int(seed)]))
    build = {"human-reach": _human_reach, "sliding-box": _sliding_box, "drop-in": _drop_in,
             "static": lambda p, r: Motions("static", SESSION_DURATION_S, ())}[name]
    tried = []
    for k in range(len(envs)):  # the seed's family first, then the scenario's others
        problem = sample_problem(envs[(int(seed) + k) % len(envs)], int(seed), in_collision=in_collision)
        tried.append(problem.problem_id)
        for _ in range(_ATTEMPTS):
            motions = build(problem, rng)
            if motions is not None and _free_at_ends(problem, motions, in_collision):
                return dataclasses.replace(problem, motions=motions)
    raise ProblemError(f"scenario {name} seed {seed}: no draw in {_ATTEMPTS} tries per scene kept the start free at "
                       f"t = 0 and the goal free at the end ({', '.join(tried)})")
