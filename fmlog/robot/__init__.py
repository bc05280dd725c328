"""The robot: UR5e kinematics (torch, batched), limits, capsules for fcl, spheres for the optimizer.

First stop of the data flow's foundation: every other stage asks `load_ur5e()` for geometry.
"""

from fmlog.robot.geometry import Capsule  # noqa: F401
from fmlog.robot.model import UR5e, load_ur5e  # noqa: F401
