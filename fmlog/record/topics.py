"""The one naming scheme of a recording: MCAP topic == Rerun entity path, with schema and archetype.

Every stage result reaches disk through `fmlog.record.Recorder`, which writes each message to the
topics below. Analysis (`fmlog.record.read`, Polars) and the viewers (Foxglove for MCAP, Rerun for
.rrd) read the same names. `<i>` is a camera index.
"""

from __future__ import annotations

# topic -> (MCAP schema, Rerun archetype(s), description)
TOPICS: dict[str, tuple[str, str, str]] = {
    "/scene/problem": ("fmlog.ArrayBundle", "TextDocument", "start/goal [rad] + problem JSON (env, seed, obstacles); static"),
    "/scene/obstacles": ("foxglove.SceneUpdate", "Boxes3D, Cylinders3D, Ellipsoids3D", "true obstacle primitives; static"),
    "/scene/robot": ("foxglove.SceneUpdate", "Capsules3D", "robot collision capsules at the start configuration; static"),
    "/scene/goal": ("foxglove.SceneUpdate", "Capsules3D, Points3D", "robot at the goal configuration + end-effector marker; static"),
    "/camera/<i>/depth": ("foxglove.RawImage (32FC1)", "DepthImage", "depth [m], (H, W) float32"),
    "/camera/<i>/segmentation": ("foxglove.RawImage (32SC1)", "SegmentationImage", "class ids (H, W) int32, see SEGMENTATION_CLASSES"),
    "/camera/<i>/calibration": ("foxglove.CameraCalibration", "Pinhole", "intrinsics K (3, 3), image size"),
    "/camera/<i>/pose": ("foxglove.FrameTransform", "Transform3D", "T_base_cam (4, 4)"),
    "/perception/points": ("foxglove.PointCloud", "Points3D", "segmented cloud xyz [m] + label (1 robot, 0 obstacle)"),
    "/perception/points_full": ("foxglove.PointCloud", "Points3D", "full fused cloud xyz [m] + label"),
    "/perception/mesh": ("foxglove.SceneUpdate (TriangleListPrimitive)", "Mesh3D", "reconstructed obstacle mesh [m]"),
    "/perception/sdf": ("fmlog.ArrayBundle", "-", "voxel signed distance field + origin/voxel size"),
    "/seed/trajectories": ("fmlog.ArrayBundle", "LineStrips3D", "initializer seeds q (S, T, D) [rad] + end-effector paths"),
    "/optimize/iterate": ("fmlog.ArrayBundle", "Scalars, LineStrips3D", "per-iteration cost (S,), cost terms, optional q; timeline opt_iter"),
    "/optimize/result": ("fmlog.ArrayBundle", "LineStrips3D", "optimized trajectories q (S, T, D) [rad]"),
    "/check/verdict": ("fmlog.ArrayBundle", "-", "ground-truth feasibility per seed (+ budget, verdict details)"),
    "/plan/inputs": ("fmlog.ArrayBundle", "-", "what replay needs: start, goal, cloud (N, 4), seeds, stage seeds"),
    "/expert/refined": ("fmlog.ArrayBundle", "LineStrips3D", "expert trajectories after refinement on the true obstacles"),
    "/dataset/expert": ("fmlog.ArrayBundle", "-", "one kept problem: expert trajectory (T, D), start, goal, 6 clouds (6, N, 4), K, T_base_cam"),
    "/dataset/failure": ("fmlog.ArrayBundle", "-", "one discarded problem and why (expert failed / infeasible)"),
    "/eval/problem": ("fmlog.ArrayBundle", "-", "an evaluated problem is complete (resume marker)"),
    "/metrics": ("fmlog.Metrics", "Scalars", "one row per stage summary: run, stage, flat scalars"),
    "/log": ("foxglove.Log", "TextLog", "human-readable log lines"),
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


def camera_topic(i: int, kind: str) -> str:
    """`/camera/<i>/<kind>`, kind in depth, segmentation, calibration, pose."""
    return f"/camera/{int(i)}/{kind}"
