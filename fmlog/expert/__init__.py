"""The expert: sampling-based planning (OMPL RRT-Connect) + B-spline smoothing into 128 waypoints.

Sits before the optimizer in dataset generation: scene -> expert -> optimize (true obstacles) ->
check. The validity checker is handed in by the pipeline (the ground-truth checker), so this stage
does not import another stage.
"""

from fmlog.expert.planner import ExpertConfig, ExpertResult, plan_expert  # noqa: F401
from fmlog.expert.smoothing import smooth_path  # noqa: F401
