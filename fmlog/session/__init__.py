"""Closed-loop replanning sessions: a robot that observes, replans and moves among moving obstacles.

The data flow of one session (`fmlog.session.loop.run_session`): a dynamic scenario
(`fmlog.scene.scenarios`: a problem with a `motions` section) -> at every tick render one fixed camera
-> segment -> reconstruct -> seed (the remainder of the current plan + new seeds of the initializer)
-> optimize -> keep-or-stop -> move one tick -> ground truth over the tick's swept motion against the
true moving obstacles (`fmlog.check.swept`) -> recorded (`fmlog.record.session_recorder`) on a
`session_time` timeline. `SessionConfig` is the config, `SessionResult` (+ `SessionRow`, the
`/metrics` row `fmlog tables` reads) the result. docs/sessions.md describes the rules and commands.
"""

from fmlog.lazy import lazy_exports

_EXPORTS = {
    "SessionConfig": "fmlog.session.config", "SESSION_INITS": "fmlog.session.config", "CLOCKS": "fmlog.session.config",
    "run_session": "fmlog.session.loop", "make_session_initializers": "fmlog.session.loop",
    "SessionResult": "fmlog.session.result", "SessionRow": "fmlog.session.result", "Tick": "fmlog.session.result",
}
__all__ = sorted(_EXPORTS)
__getattr__, __dir__ = lazy_exports(__name__, _EXPORTS)
