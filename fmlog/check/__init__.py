"""Ground-truth feasibility checker (python-fcl), the last stage of the data flow.

`check(problem, traj_rad (T, 6), CheckConfig()) -> Verdict`: start/goal, joint limits
(position, velocity, acceleration, jerk at `dt_s`) and collision along the whole motion against
the true primitives and between the robot's own links. `check_configuration` judges one
configuration, `configs_in_collision` many at once. This package is the only importer of fcl.
"""

from fmlog.check.checker import check, check_configuration, collision_world, configs_in_collision, densify  # noqa: F401
from fmlog.check.config import DEFAULT_DT_S, NUM_WAYPOINTS, CheckConfig  # noqa: F401
from fmlog.check.verdict import ConfigurationVerdict, Verdict  # noqa: F401
