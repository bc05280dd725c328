"""Scene suite: seven procedural families of cluttered workspaces and their planning problems.

First stage of the data flow. `sample_problem(env, seed, in_collision=...)` builds one problem
deterministically; `save_problem` / `load_problem` write and validate the JSON problem format (see
`fmlog.scene.io`). Whether a configuration is free is asked of a collision predicate the caller
passes (the ground truth is `fmlog.check.configs_in_collision`): the first stage does not import
the last, and `import fmlog.scene` does not load fcl. The names below are resolved on first use, so
`fmlog.scene.types` (the constants: waypoints, env ids) stays as light as numpy.
"""

from __future__ import annotations

from fmlog.lazy import lazy_exports

_EXPORTS = {
    "FAMILY_NAMES": "fmlog.scene.families",
    "load_problem": "fmlog.scene.io", "problem_from_dict": "fmlog.scene.io",
    "problem_to_dict": "fmlog.scene.io", "save_problem": "fmlog.scene.io",
    "SceneConfig": "fmlog.scene.sampler", "sample_problem": "fmlog.scene.sampler",
    **{n: "fmlog.scene.types" for n in ("ENV_IDS", "NUM_WAYPOINTS", "SEEN_ENVS", "TRAJECTORY_DT_S", "UNSEEN_ENVS",
                                        "CollisionPredicate", "Obstacle", "Problem")},
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
