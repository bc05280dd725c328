"""A session's folder: `problem.json`, `config.json`, `session.mcap`, `session.rrd` (written beside, swapped in).

`session_to_dir` is what `fmlog session` and `fmlog replay` (of a session folder) run; the folder is
replaced only by a complete session (`fmlog.plan.run_dir.staged_run_dir`).
"""

from __future__ import annotations

import json
from pathlib import Path

from fmlog.configs import from_dict, to_dict
from fmlog.plan.run_dir import CONFIG_FILE, PROBLEM_FILE, staged_run_dir, write_json
from fmlog.scene.io import problem_from_dict, save_problem
from fmlog.session.config import SessionConfig

SESSION_NAME = "session"  # session.mcap / session.rrd


def is_session_dir(path) -> bool:
    """A folder written by `fmlog session` (its config.json names the session's clock)."""
    cfg = Path(path) / CONFIG_FILE
    if not cfg.is_file():
        return False
    try:
        return "clock" in json.loads(cfg.read_text())
    except (ValueError, OSError):
        return False


LEGACY_GOAL_CLEARANCE_M = 0.03  # what a session folder without goal_clearance_m was perceived with


def load_session_dir(path) -> tuple[object, SessionConfig]:
    """(problem, config) of a session folder."""
    path = Path(path)
    data = json.loads((path / CONFIG_FILE).read_text())
    if isinstance(data, dict):  # recorded before goal_clearance_m existed: the goal was freed like the current q
        data.setdefault("goal_clearance_m", LEGACY_GOAL_CLEARANCE_M)
        data.setdefault("carry_attempt", False)  # recorded before it existed: every hold tick started again
        data.setdefault("goal_clearance_max_m", data["goal_clearance_m"])  # and the goal's clearance never grew
    config = from_dict(SessionConfig, data, where=str(path / CONFIG_FILE))
    problem = problem_from_dict(json.loads((path / PROBLEM_FILE).read_text()), where=str(path / PROBLEM_FILE),
                                in_collision=None)
    return problem, config


def session_to_dir(problem, config: SessionConfig, out, rrd: bool = True, initializers=None, metadata=None):
    """Run one session into the folder `out`; returns the SessionResult."""
    from fmlog.record.session_recorder import SessionRecorder
    from fmlog.session.loop import run_session

    with staged_run_dir(Path(out)) as stage:
        save_problem(problem, stage / PROBLEM_FILE)
        write_json(stage / CONFIG_FILE, to_dict(config))
        meta = {"command": "session", "config": to_dict(config), "problem_id": problem.problem_id, **(metadata or {})}
        with SessionRecorder(stage, SESSION_NAME, meta, rrd=rrd) as rec:
            result = run_session(problem, config, rec, initializers)
    return result
