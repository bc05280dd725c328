"""Scene suite: seven procedural families of cluttered workspaces and their planning problems.

First stage of the data flow. `sample_problem(env, seed)` builds one problem deterministically;
`save_problem` / `load_problem` write and validate the JSON problem format (see `fmlog.scene.io`).
"""

from fmlog.scene.families import FAMILY_NAMES  # noqa: F401
from fmlog.scene.io import load_problem, problem_from_dict, problem_to_dict, save_problem  # noqa: F401
from fmlog.scene.sampler import SceneConfig, sample_problem  # noqa: F401
from fmlog.scene.types import NUM_WAYPOINTS, TRAJECTORY_DT_S, Obstacle, Problem  # noqa: F401
