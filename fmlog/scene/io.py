"""Problem files: one JSON format for planning problems, written and validated here.

Sits at the start of the data flow: `fmlog scene` writes these files, every later stage reads
them through `load_problem`. A file is one JSON object with exactly these fields::

    {
      "format_version": 1,                 # int, must equal fmlog.scene.types.FORMAT_VERSION
      "env": 3,                            # int, scene family, one of ENV_IDS (7 = held out, "unseen")
      "seed": 42,                          # int >= 0, the sampling seed
      "start_rad": [q1, ..., q6],          # 6 finite numbers [rad], inside the joint limits
      "goal_rad":  [q1, ..., q6],          # 6 finite numbers [rad], inside the joint limits
                                           # (may be left out when goal_pose is given)
      "goal_pose": {                       # optional: the goal is this tool0 pose
         "position_m": [x, y, z],          # [m], base frame
         "quat_wxyz": [w, x, y, z]},       # unit quaternion (as for obstacles), wxyz
      "obstacles": [                       # at most 1,000 primitives, poses in the robot base frame
        {"name": "table",                  # str, unique in the file
         "kind": "box",                    # "box" | "cylinder" | "sphere"
         "size_m": [sx, sy, sz],           # box: full extents; cylinder: [radius, height, 0]
                                           # (axis = local z); sphere: [radius, 0, 0]; used
                                           # entries > 0 and <= 100 m, unused entries 0
         "position_m": [x, y, z],          # centre [m], each |coordinate| <= 100 m
         "quat_wxyz": [w, x, y, z]}        # unit quaternion (|q| within UNIT_QUATERNION_TOL = 1e-6 of 1), wxyz
      ],
      "motions": {                         # optional: a dynamic scenario's moving obstacles (fmlog.scene.motions)
        "scenario": "human-reach",         # str, the scenario's name (the problem id ends in "-<scenario>")
        "duration_s": 12.0,                # > 0, how long a session of this problem may last [s]
        "moving": [                        # moving obstacles, besides the static "obstacles" above
          {"name": "arm",                  # a chain of capsules through P points (a human arm)
           "kind": "capsule_chain",
           "interpolation": "min_jerk",    # "linear" | "min_jerk" (zero velocity/acceleration at waypoints)
           "segments": ["upper_arm", "forearm", "hand"],  # P - 1 capsule names; obstacles "arm/<segment>"
           "radii_m": [0.05, 0.04, 0.045], # one radius per capsule, in (0, 1] m
           "waypoints": [{"t_s": 0.0, "points_m": [[x, y, z], ...]}, ...]},  # P points, times increasing
          {"name": "box", "kind": "rigid", # one primitive on pose waypoints
           "shape": {"kind": "box", "size_m": [sx, sy, sz]},  # as for obstacles
           "interpolation": "linear",
           "appear_s": null,               # optional: absent before this time [s]
           "waypoints": [{"t_s": 0.0, "position_m": [x, y, z], "quat_wxyz": [w, x, y, z]}, ...]},
          {"name": "drop", "kind": "drop_on_plan",  # appears on the robot's current plan mid-motion
           "shape": {"kind": "box", "size_m": [sx, sy, sz]},
           "at_s": 2.0,                    # when it appears [s]
           "lead_s": 1.2,                  # it lands where the current plan's tool0 is at at_s + lead_s
           "fall_s": 0.3, "fall_height_m": 0.3}  # appears that far above, falls onto the spot (min-jerk)
        ]
      }
    }

Units are metres and radians; the base frame is `base_link` (z up, table top at z = 0). Start
and goal must also be free of obstacle and self contact, by the collision predicate the caller
passes (the commands pass `fmlog.check.configs_in_collision`; `in_collision=None` checks the
structure only). Any
violation raises `ProblemError` naming the file and the field. Floats are written with Python's
shortest round-trip repr, keys in the order above, so the same problem gives byte-identical files.

With a `goal_pose` the planner solves IK for it (`fmlog.robot.ik`) and plans to the nearest
distinct collision-free solutions; a `goal_rad` beside it is the configuration the scene sampler
picked for that pose (the expert's goal), which the evaluation compares the reached one with.
On the command line, `fmlog plan --goal-pose x,y,z,qw,qx,qy,qz` sets or replaces it.

A moving obstacle's pose is a function of time: before its first waypoint it rests at the first,
after its last at the last; between waypoints every coordinate follows the segment's time scaling
(quaternions are slerped). A capsule chain's capsule i spans points i and i+1; as primitives it is a
cylinder and two end spheres (`fmlog.scene.motions`). Names are unique among static and moving
obstacles. `fmlog scene --scenario NAME --seed S` writes a dynamic scenario (`fmlog.scene.scenarios`);
`fmlog session` runs one closed loop on it (docs/sessions.md). Commands that plan once (`fmlog plan`)
plan in the static obstacles and ignore `motions`.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np

from fmlog.errors import ProblemError
from fmlog.robot import load_ur5e
from fmlog.scene.types import (
    ENV_IDS,
    FORMAT_VERSION,
    OBSTACLE_KINDS,
    CollisionPredicate,
    Obstacle,
    Problem,
    ToolPose,
)
from fmlog.rotations import UNIT_QUATERNION_TOL, is_unit_quaternion

_FIELDS = ("format_version", "env", "seed", "start_rad", "goal_rad", "goal_pose", "obstacles", "motions")
_OPTIONAL = ("goal_rad", "goal_pose")  # at least one of the two
_NOT_REQUIRED = _OPTIONAL + ("motions",)
_POSE_FIELDS = ("position_m", "quat_wxyz")
_OBSTACLE_FIELDS = ("name", "kind", "size_m", "position_m", "quat_wxyz")
_USED_SIZES = {"box": 3, "cylinder": 2, "sphere": 1}
MAX_COORDINATE_M = 100.0  # |x|, |y|, |z| of an obstacle centre (the arm reaches 0.85 m)
MAX_SIZE_M = 100.0  # any extent or radius
MAX_OBSTACLES = 1_000  # the families hold < 40; 100,000 took 7 GB and minutes to check


def problem_to_dict(problem: Problem) -> dict:
    """The problem as the JSON-ready dict of the format above."""
    d = {
        "format_version": int(problem.version),
        "env": int(problem.env),
        "seed": int(problem.seed),
        "start_rad": [float(v) for v in problem.start_rad],
    }
    if problem.goal_rad is not None:
        d["goal_rad"] = [float(v) for v in problem.goal_rad]
    if problem.goal_pose is not None:
        d["goal_pose"] = {"position_m": [float(v) for v in problem.goal_pose.position_m],
                          "quat_wxyz": [float(v) for v in problem.goal_pose.quat_wxyz]}
    return {
        **d,
        "obstacles": [
            {
                "name": o.name,
                "kind": o.kind,
                "size_m": [float(v) for v in o.size_m],
                "position_m": [float(v) for v in o.position_m],
                "quat_wxyz": [float(v) for v in o.quat_wxyz],
            }
            for o in problem.obstacles
        ],
        **({} if problem.motions is None else {"motions": _motions_dict(problem.motions)}),
    }


def _motions_dict(motions) -> dict:
    from fmlog.scene.motions import motions_to_dict

    return motions_to_dict(motions)


def save_problem(problem: Problem, path) -> Path:
    """Write `problem` to `path` (JSON, deterministic bytes), whole or not at all: an existing file is
    replaced by one rename once the new one is written (a full disk leaves it as it was). Returns the path."""
    from fmlog.outputs import write_text

    return write_text(Path(path), json.dumps(problem_to_dict(problem), indent=1) + "\n")


def _err(where: str, field: str, msg: str) -> ProblemError:
    from fmlog.outputs import shown

    return ProblemError(f'{where}: field "{shown(field)}": {msg}')


def _q(value) -> str:
    """A bad value as JSON for a message, at most ~200 characters of it."""
    from fmlog.outputs import shown

    return shown(json.dumps(value, ensure_ascii=False))


def _is_int(v) -> bool:
    return isinstance(v, int) and not isinstance(v, bool)


def _vector(where: str, field: str, v, n: int) -> np.ndarray:
    if not isinstance(v, list) or len(v) != n:
        raise _err(where, field, f"must be a list of {n} numbers, got {json.dumps(v)[:80]}")
    for i, x in enumerate(v):
        if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
            raise _err(where, field, f"entry {i} = {_q(x)} is not a finite number")
    return np.array(v, dtype=np.float64)


def _joints(where: str, field: str, v) -> np.ndarray:
    q = _vector(where, field, v, 6)
    robot = load_ur5e()
    for j in range(6):
        lo, hi = robot.joint_limits[j]
        if not lo <= q[j] <= hi:
            raise _err(where, field, f"joint {j + 1} ({robot.joint_names[j]}) = {q[j]:.4g} rad is outside [{lo:.4f}, {hi:.4f}]")
    return q


def _unit_quaternion(where: str, field: str, v) -> np.ndarray:
    quat = _vector(where, field, v, 4)
    if not is_unit_quaternion(quat):
        raise _err(where, field, f"norm {np.linalg.norm(quat):.6g} is not 1 (unit quaternion, wxyz)")
    return quat


def _goal_pose(where: str, d) -> ToolPose:
    if not isinstance(d, dict) or sorted(d) != sorted(_POSE_FIELDS):
        raise _err(where, "goal_pose", f"must be an object with exactly {', '.join(_POSE_FIELDS)}, got {json.dumps(d)[:80]}")
    pos = _vector(where, "goal_pose.position_m", d["position_m"], 3)
    quat = _unit_quaternion(where, "goal_pose.quat_wxyz", d["quat_wxyz"])
    return ToolPose(tuple(pos.tolist()), tuple(quat.tolist()))


def tool_pose_from_text(text: str, where: str = "--goal-pose") -> ToolPose:
    """"x,y,z,qw,qx,qy,qz" (metres, unit quaternion wxyz) -> ToolPose; ProblemError naming `where` otherwise."""
    parts = [p.strip() for p in str(text).split(",")]
    try:
        values = [float(p) for p in parts]
    except ValueError:
        raise ProblemError(f"{where} {text!r}: expected 7 comma-separated numbers x,y,z,qw,qx,qy,qz") from None
    if len(values) != 7 or not all(math.isfinite(v) for v in values):
        raise ProblemError(f"{where} {text!r}: expected 7 finite comma-separated numbers x,y,z,qw,qx,qy,qz, "
                           f"got {len(values)}")
    if not is_unit_quaternion(values[3:]):
        raise ProblemError(f"{where} {text!r}: quaternion (qw, qx, qy, qz) has norm {np.linalg.norm(values[3:]):.6g}; "
                           f"it must be a unit quaternion (norm within {UNIT_QUATERNION_TOL:g} of 1), wxyz")
    return ToolPose(tuple(values[:3]), tuple(values[3:]))


def _obstacle(where: str, i: int, d) -> Obstacle:
    field = f"obstacles[{i}]"
    if not isinstance(d, dict):
        raise _err(where, field, "must be an object")
    unknown = sorted(set(d) - set(_OBSTACLE_FIELDS))
    if unknown:
        raise _err(where, f"{field}.{unknown[0]}", f"unknown field; allowed: {', '.join(_OBSTACLE_FIELDS)}")
    for k in _OBSTACLE_FIELDS:
        if k not in d:
            raise _err(where, f"{field}.{k}", "missing")
    if not isinstance(d["name"], str):
        raise _err(where, f"{field}.name", f"must be a string, got {_q(d['name'])}")
    if d["kind"] not in OBSTACLE_KINDS:
        raise _err(where, f"{field}.kind", f"{_q(d['kind'])} is not one of {', '.join(OBSTACLE_KINDS)}")
    size = _vector(where, f"{field}.size_m", d["size_m"], 3)
    used = _USED_SIZES[d["kind"]]
    if np.any(size[:used] <= 0) or np.any(size[used:] != 0):
        raise _err(where, f"{field}.size_m", f"{d['kind']} needs {used} positive entries then zeros, got {size.tolist()}")
    if np.any(size > MAX_SIZE_M):
        raise _err(where, f"{field}.size_m", f"{size.tolist()}: entries must be <= {MAX_SIZE_M:g} m")
    pos = _vector(where, f"{field}.position_m", d["position_m"], 3)
    if np.any(np.abs(pos) > MAX_COORDINATE_M):
        raise _err(where, f"{field}.position_m", f"{pos.tolist()}: each |coordinate| must be <= {MAX_COORDINATE_M:g} m")
    quat = _unit_quaternion(where, f"{field}.quat_wxyz", d["quat_wxyz"])
    return Obstacle(d["kind"], tuple(size.tolist()), tuple(pos.tolist()), tuple(quat.tolist()), d["name"])


def problem_from_dict(d, where: str = "problem", *, in_collision: CollisionPredicate | None) -> Problem:
    """Validate a parsed problem dict; `where` names the source in error messages.

    in_collision: (obstacles, q (M, 6) [rad]) -> (M,) bool, asked about start and goal; None: structure only.
    """
    if not isinstance(d, dict):
        raise ProblemError(f"{where}: top level must be a JSON object with fields {', '.join(_FIELDS)}")
    unknown = sorted(set(d) - set(_FIELDS))
    if unknown:
        raise _err(where, unknown[0], f"unknown field; allowed: {', '.join(_FIELDS)}")
    for k in _FIELDS:
        if k not in d and k not in _NOT_REQUIRED:
            raise _err(where, k, "missing")
    if not any(k in d for k in _OPTIONAL):
        raise _err(where, "goal_rad", "missing (give goal_rad, goal_pose or both)")
    if d["format_version"] != FORMAT_VERSION or not _is_int(d["format_version"]):
        raise _err(where, "format_version", f"{_q(d['format_version'])} is not supported (expected {FORMAT_VERSION})")
    if not _is_int(d["env"]) or d["env"] not in ENV_IDS:
        raise _err(where, "env", f"{_q(d['env'])} must be an integer {ENV_IDS[0]}..{ENV_IDS[-1]}")
    if not _is_int(d["seed"]) or d["seed"] < 0:
        raise _err(where, "seed", f"{_q(d['seed'])} must be an integer >= 0")
    start = _joints(where, "start_rad", d["start_rad"])
    goal = _joints(where, "goal_rad", d["goal_rad"]) if "goal_rad" in d else None
    goal_pose = _goal_pose(where, d["goal_pose"]) if "goal_pose" in d else None
    if not isinstance(d["obstacles"], list):
        raise _err(where, "obstacles", "must be a list of obstacle objects")
    if len(d["obstacles"]) > MAX_OBSTACLES:
        raise _err(where, "obstacles", f"{len(d['obstacles'])} obstacles; at most {MAX_OBSTACLES:,} are allowed")
    obstacles = tuple(_obstacle(where, i, o) for i, o in enumerate(d["obstacles"]))
    names = [o.name for o in obstacles]
    dup = next((n for n in names if names.count(n) > 1), None)
    if dup is not None:
        raise _err(where, "obstacles", f"name {_q(dup)} is used twice; names must be unique")
    motions = None
    if "motions" in d:
        from fmlog.scene.motions import motions_from_dict

        motions = motions_from_dict(d["motions"], where, static_names=names)
    problem = Problem(d["env"], d["seed"], obstacles, start, goal, d["format_version"], goal_pose, motions)
    if in_collision is not None:
        named = [(f, q) for f, q in (("start_rad", start), ("goal_rad", goal)) if q is not None]
        hit = np.asarray(in_collision(obstacles, np.stack([q for _, q in named])), dtype=bool)  # (1 or 2,)
        for (field, _), bad in zip(named, hit):
            if bad:
                raise _err(where, field, "configuration is in collision (obstacle or self contact)")
    return problem


def load_problem(path, *, in_collision: CollisionPredicate | None) -> Problem:
    """Read and validate a problem file; any defect raises ProblemError naming the file and field.

    in_collision: see `problem_from_dict` (None: structure only)."""
    from fmlog.inputs import parse_json, read_file

    path = Path(path)
    where = path.name
    data = read_file(path, "problem .json file", ProblemError)  # a regular file of at most 16 MiB
    try:
        data.decode("utf-8")
    except UnicodeDecodeError as e:
        raise ProblemError(f"{path}: not UTF-8 text (byte {e.object[e.start:e.start + 1]!r} at offset {e.start}); "
                           f"a problem file is UTF-8 JSON") from None
    d = parse_json(data, where, ProblemError, "problem .json file")  # depth, numbers, duplicate keys, text
    return problem_from_dict(d, where, in_collision=in_collision)
