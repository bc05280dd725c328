"""The one naming scheme of a recording: MCAP topic == Rerun entity path, with schema and archetype.

Every stage result reaches disk through `fmlog.record.Recorder`, which writes each message to the
topics below. Analysis (`fmlog.record.read`, Polars) and the viewers (Foxglove for MCAP, Rerun for
.rrd) read the same names. `<i>` is a camera index.
"""

from __future__ import annotations

# The topic names, one constant each: code elsewhere in fmlog uses these, never a literal
# (tests/record/test_topics.py fails on a literal topic string outside this file).
RUN_METADATA = "/run/metadata"
SCENE = "/scene"  # entity root (Rerun views draw its subtree)
SCENE_PROBLEM = "/scene/problem"
SCENE_OBSTACLES = "/scene/obstacles"
SCENE_ROBOT = "/scene/robot"
SCENE_GOAL = "/scene/goal"
CAMERA = "/camera"  # entity root; camera_topic(i, kind) below
PERCEPTION = "/perception"  # entity root
PERCEPTION_POINTS = "/perception/points"
PERCEPTION_POINTS_FULL = "/perception/points_full"
PERCEPTION_MESH = "/perception/mesh"
PERCEPTION_SDF = "/perception/sdf"
SEED = "/seed"  # entity root
SEED_TRAJECTORIES = "/seed/trajectories"
OPTIMIZE = "/optimize"  # entity root
OPTIMIZE_ITERATE = "/optimize/iterate"
OPTIMIZE_RESULT = "/optimize/result"
ROBOT = "/robot"  # entity root: the robot moving along the best plan
ROBOT_FRAMES = "/robot/frames"
ROBOT_LINKS = "/robot/links"
ROBOT_JOINTS = "/robot/joints"
SEED_LINES = "/seed/lines"
OPTIMIZE_LINES = "/optimize/lines"
IK = "/ik"  # entity root
IK_SOLUTIONS = "/ik/solutions"
IK_RESULT = "/ik/result"
CHECK_VERDICT = "/check/verdict"
PLAN_INPUTS = "/plan/inputs"
EXPERT_REFINED = "/expert/refined"
DATASET_EXPERT = "/dataset/expert"
DATASET_FAILURE = "/dataset/failure"
EVAL_PROBLEM = "/eval/problem"
METRICS = "/metrics"
LOG = "/log"
PROBLEM = "/problem"  # a problem's window starts (problem_id set) or ends (problem_id "")
PROBLEMS_METADATA = "fmlog.problems"  # MCAP metadata record: every problem's time window(s), written on close
RRD_DIGEST_METADATA = "fmlog.rrd"  # MCAP metadata record: the finished .rrd beside it (file, bytes, sha256), on close
SESSION = "/session"  # entity root of a closed-loop session (fmlog.record.session_recorder)
SESSION_CONFIG = "/session/config"
SESSION_OBSTACLES = "/session/obstacles"
SESSION_ROBOT = "/session/robot"
SESSION_TICK = "/session/tick"
SESSION_SEEDS = "/session/seeds"
SESSION_PLAN = "/session/plan"
SESSION_EXECUTED = "/session/executed"
SESSION_EVENTS = "/session/events"
SESSION_LATENCY = "/session/latency"
SESSION_RESULT = "/session/result"

# topic -> (MCAP schema, Rerun archetype(s), description)
TOPICS: dict[str, tuple[str, str, str]] = {
    RUN_METADATA: ("MCAP metadata record \"fmlog\"", "TextDocument", "run id, version, git revision, resolved config; static"),
    SCENE_PROBLEM: ("fmlog.ArrayBundle", "TextDocument", "start/goal [rad] + problem JSON (env, seed, obstacles); per problem"),
    SCENE_OBSTACLES: ("foxglove.SceneUpdate", "Boxes3D, Cylinders3D, Ellipsoids3D", "true obstacle primitives; per problem (Rerun: on the problem timeline)"),
    SCENE_ROBOT: ("foxglove.SceneUpdate", "Capsules3D", "robot collision capsules at the start configuration; per problem"),
    SCENE_GOAL: ("foxglove.SceneUpdate", "Capsules3D, Points3D", "robot at the goal configuration + end-effector marker; per problem"),
    CAMERA + "/<i>/depth": ("foxglove.RawImage (32FC1)", "DepthImage", "depth [m], (H, W) float32"),
    CAMERA + "/<i>/segmentation": ("foxglove.RawImage (8UC1)", "SegmentationImage", "class ids (H, W) uint8, see SEGMENTATION_CLASSES"),
    CAMERA + "/<i>/calibration": ("foxglove.CameraCalibration", "Pinhole", "intrinsics K (3, 3), image size"),
    CAMERA + "/<i>/pose": ("foxglove.FrameTransform", "Transform3D", "T_base_cam (4, 4)"),
    PERCEPTION_POINTS: ("foxglove.PointCloud", "Points3D", "the seed networks' cloud xyz [m] + class_id (SEGMENTATION_CLASSES: 1 robot, 2 obstacle)"),
    PERCEPTION_POINTS_FULL: ("foxglove.PointCloud", "Points3D", "the planning camera's whole cloud xyz [m] + class_id"),
    PERCEPTION_MESH: ("foxglove.SceneUpdate (TriangleListPrimitive)", "Mesh3D", "reconstructed obstacle mesh [m]"),
    PERCEPTION_SDF: ("fmlog.ArrayBundle", "-", "voxel signed distance field + origin/voxel size"),
    SEED_TRAJECTORIES: ("fmlog.ArrayBundle", "LineStrips3D per seed (<topic>/<s>)", "initializer seeds q (S, T, D) [rad] + end-effector paths"),
    OPTIMIZE_ITERATE: ("fmlog.ArrayBundle", "Scalars, LineStrips3D", "per-iteration cost (S,), cost terms, optional q; timeline opt_iter"),
    OPTIMIZE_RESULT: ("fmlog.ArrayBundle", "LineStrips3D per seed (<topic>/<s>)", "optimized trajectories q (S, T, D) [rad]"),
    SEED_LINES: ("foxglove.SceneUpdate (LinePrimitive)", "-", "a plan's seeds as end-effector line strips, entity /seed/lines/<s> per seed"),
    OPTIMIZE_LINES: ("foxglove.SceneUpdate (LinePrimitive)", "-", "a plan's optimized trajectories as line strips, entity per seed (the best thicker, feasible green)"),
    ROBOT_FRAMES: ("foxglove.FrameTransforms", "Transform3D (/robot/links/<link>)", "URDF link frames base_link -> tool0 at every waypoint of the best plan, dt apart (log time; Rerun: timeline trajectory_time)"),
    ROBOT_LINKS: ("foxglove.SceneUpdate (frame-locked)", "Capsules3D", "the robot's capsules in their link frames: they move with /robot/frames; the URDF rides along as the MCAP attachment ur5e.urdf"),
    ROBOT_JOINTS: ("-", "Scalars", "joint angles [rad] of the best plan on trajectory_time"),
    IK_SOLUTIONS: ("foxglove.SceneUpdate", "Capsules3D, Arrows3D", "robot at each distinct collision-free IK solution of a goal pose (goals opaque), the asked tool pose; per problem"),
    IK_RESULT: ("fmlog.ArrayBundle", "-", "goal pose T_base_tool (4, 4), solutions q (M, 6) [rad], errors, which are goals"),
    CHECK_VERDICT: ("fmlog.ArrayBundle", "-", "ground-truth feasibility per seed (+ budget, verdict details)"),
    PLAN_INPUTS: ("fmlog.ArrayBundle", "-", "what replay needs: start, goal, cloud (N, 4), seeds, stage seeds"),
    EXPERT_REFINED: ("fmlog.ArrayBundle", "LineStrips3D", "expert trajectories after refinement on the true obstacles"),
    DATASET_EXPERT: ("fmlog.ArrayBundle", "-", "one kept problem: expert trajectory (T, D), start, goal, 6 clouds (6, N, 4), K, T_base_cam"),
    DATASET_FAILURE: ("fmlog.ArrayBundle", "-", "one discarded problem and why (expert failed / infeasible)"),
    EVAL_PROBLEM: ("fmlog.ArrayBundle", "-", "an evaluated problem is complete (resume marker)"),
    METRICS: ("fmlog.Metrics", "Scalars", "one row per stage summary: run, stage, flat scalars"),
    LOG: ("foxglove.Log", "TextLog", "human-readable log lines"),
    PROBLEM: ("fmlog.Metrics", "-", "a problem's window opens (problem_id) or closes (\"\"): every message from its "
                                    "log time on belongs to it; the summary's \"fmlog.problems\" metadata lists the windows"),
    SESSION_CONFIG: ("fmlog.ArrayBundle", "TextDocument", "a session's config, problem (with motions) and camera; static"),
    SESSION_OBSTACLES: ("foxglove.SceneUpdate", "Boxes3D, Cylinders3D, Ellipsoids3D", "the true moving obstacles at every executed waypoint; session_time"),
    SESSION_ROBOT: ("foxglove.SceneUpdate", "Capsules3D", "the robot at every executed waypoint (20 Hz); session_time"),
    SESSION_TICK: ("fmlog.ArrayBundle", "-", "one tick: event, timings, q (6,), seeds (S, T, 6), plan (T, 6), command (N, 6) [rad]"),
    SESSION_SEEDS: ("fmlog.ArrayBundle", "LineStrips3D", "the tick's batch (remainder first): tool paths [m]"),
    SESSION_PLAN: ("fmlog.ArrayBundle", "LineStrips3D", "the command the robot executes from the tick on: q (N, 6) [rad] + tool path"),
    SESSION_EXECUTED: ("-", "LineStrips3D", "the tool path executed so far"),
    SESSION_EVENTS: ("foxglove.Log", "TextLog", "replan / keep / stop / hold per tick, contact, drop-in placed, goal reached"),
    SESSION_LATENCY: ("-", "Scalars", "per tick: perception, seeding, optimization, total [s] beside the tick period"),
    SESSION_RESULT: ("fmlog.ArrayBundle", "-", "the whole session: executed q (M, 6) [rad], times (M,) [s], resolved motions, row"),
}

# Class ids of `/camera/<i>/segmentation` images (Rerun AnnotationContext at /camera).
SEGMENTATION_CLASSES: dict[int, tuple[str, tuple[int, int, int]]] = {
    0: ("background", (40, 40, 48)),
    1: ("robot", (255, 140, 0)),
    2: ("obstacle", (60, 160, 255)),
}
# Labels of `/perception/points*` clouds (Rerun AnnotationContext at /perception).
POINT_CLASSES: dict[int, tuple[str, tuple[int, int, int]]] = {
    0: ("obstacle", (60, 160, 255)),
    1: ("robot", (255, 140, 0)),
}

# Rerun timelines.
TIMELINE_STAGE = "stage"  # sequence, +1 per `Recorder.stage`
TIMELINE_OPT_ITER = "opt_iter"  # run-unique optimizer iteration counter
TIMELINE_OPT_ITER_LOCAL = "opt_iter_local"  # iteration within one optimization
TIMELINE_PROBLEM = "problem"  # +1 per `Recorder.set_problem`
TIMELINE_TRAJECTORY = "trajectory_time"  # duration [s] along the best plan (waypoint k at k * dt_s)
TIMELINE_SESSION = "session_time"  # a closed-loop session's clock [s] (duration timeline)

URDF_ATTACHMENT = "ur5e.urdf"  # the MCAP attachment holding the robot description


def camera_topic(i: int, kind: str) -> str:
    """`/camera/<i>/<kind>`, kind in depth, segmentation, calibration, pose."""
    return f"{CAMERA}/{int(i)}/{kind}"
