"""Many sessions: scenarios x seeds x initializers, each a `run_session`, as `/metrics` shards (`fmlog sessions`).

Items are dealt to worker processes (or Ray actors) by `fmlog.batch.shards.run_sharded`; a session
depends only on its item (scenario, seed, initializer) and the base `SessionConfig`, so the same
sessions on the same seeds make the pairs that `fmlog tables` compares (McNemar). Each session writes
one `/metrics` row of stage "session" to its worker's shard (the resume marker: a rerun into the same
folder skips the sessions already there) and, with `recordings` "mcap" or "all", its own folder
`sessions/<scenario>-s<seed>-<init>/` (session.mcap, + session.rrd with "all"; replayable).
"""

from __future__ import annotations

import dataclasses
import functools
import time
import warnings
from dataclasses import dataclass
from pathlib import Path

from fmlog.errors import ConfigError
from fmlog.session.config import SESSION_INITS, SessionConfig

RECORDINGS = ("none", "mcap", "all")
SESSIONS_DIR = "sessions"


@dataclass(frozen=True)
class SessionsConfig:
    scenarios: tuple[str, ...]
    seeds: tuple[int, ...]
    inits: tuple[str, ...]
    session: SessionConfig = SessionConfig()  # every field but `init`
    recordings: str = "none"

    def __post_init__(self):
        from fmlog.scene.scenarios import SCENARIOS

        bad = [s for s in self.scenarios if s not in SCENARIOS]
        if bad or not self.scenarios:
            raise ConfigError(f"SessionsConfig.scenarios = {self.scenarios}: unknown {bad}; allowed {', '.join(SCENARIOS)}",
                              field="SessionsConfig.scenarios")
        bad = [i for i in self.inits if i not in SESSION_INITS and not i.startswith("fm-")]
        if bad or not self.inits:
            raise ConfigError(f"SessionsConfig.inits = {self.inits}: unknown {bad}; allowed {', '.join(SESSION_INITS)}",
                              field="SessionsConfig.inits")
        for i in self.inits:
            dataclasses.replace(self.session, init=i)  # validates fm-K
        if not self.seeds or any(isinstance(s, bool) or not isinstance(s, int) or s < 0 for s in self.seeds):
            raise ConfigError(f"SessionsConfig.seeds = {self.seeds}: need integers >= 0", field="SessionsConfig.seeds")
        if self.recordings not in RECORDINGS:
            raise ConfigError(f"SessionsConfig.recordings = {self.recordings!r}: allowed {', '.join(RECORDINGS)}",
                              field="SessionsConfig.recordings")


def session_key(scenario: str, seed: int, init: str) -> str:
    return f"{scenario}-s{seed}-{init}"


def items(config: SessionsConfig) -> list[dict]:
    """Every (scenario, seed, init), seed-major so that the initializers of one scene finish together."""
    return [{"scenario": sc, "seed": s, "init": i, "key": session_key(sc, s, i)}
            for s in config.seeds for sc in config.scenarios for i in config.inits]


def finished(out_dir) -> set[str]:
    """Keys of the sessions whose /metrics row is in the folder's shards."""
    from fmlog.record.read import read_metrics

    if not Path(out_dir).exists():
        return set()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        df = read_metrics([p for p in Path(out_dir).glob("sessions-*.mcap")])
    if df.height == 0 or "scenario" not in df.columns:
        return set()
    df = df.filter(df["stage"] == "session")
    return {session_key(sc, int(s), i) for sc, s, i in zip(df["scenario"], df["seed"], df["init"])}


def _setup(config: SessionsConfig) -> dict:
    """Per worker: the initializers of every configured init (loaded once) and a scenario cache."""
    from fmlog.session.loop import make_session_initializers

    return {"inits": {i: make_session_initializers(dataclasses.replace(config.session, init=i)) for i in config.inits},
            "problems": {}}


def _work(item: dict, rec, state: dict, config: SessionsConfig, out_dir: str) -> dict:
    from fmlog.check import configs_in_collision
    from fmlog.record.session_recorder import NullSessionRecorder
    from fmlog.scene.scenarios import sample_scenario
    from fmlog.session.loop import run_session
    from fmlog.session.result import SessionRow
    from fmlog.session.run_dir import session_to_dir

    key = (item["scenario"], item["seed"])
    if key not in state["problems"]:
        state["problems"] = {key: sample_scenario(item["scenario"], item["seed"], in_collision=configs_in_collision)}
    problem = state["problems"][key]
    cfg = dataclasses.replace(config.session, init=item["init"])
    inits = state["inits"][item["init"]]
    if config.recordings == "none":
        result = run_session(problem, cfg, NullSessionRecorder(), inits)
    else:
        result = session_to_dir(problem, cfg, Path(out_dir) / SESSIONS_DIR / item["key"],
                                rrd=config.recordings == "all", initializers=inits)
    with rec.set_problem(item["key"]):
        rec.metrics(SessionRow.STAGE, result.row.summary())
        rec.flush()
    r = result.row
    return {"key": item["key"], "success": r.success, "collision": r.collision, "ticks": r.ticks}


def run_sessions(config: SessionsConfig, out_dir, workers: int = 1, progress: bool = True, metadata: dict | None = None,
                 backend: str = "local", address: str | None = None) -> dict:
    """Run the unfinished sessions of `config` into `out_dir`; returns counts and time."""
    from fmlog.configs import to_dict
    from fmlog.batch.shards import run_sharded

    t0 = time.perf_counter()
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    todo_all = items(config)
    done = finished(out_dir)
    todo = [it for it in todo_all if it["key"] not in done]
    meta = {"command": "sessions", "sessions_config": to_dict(config), **(metadata or {})}
    summaries = run_sharded(todo, functools.partial(_work, config=config, out_dir=str(out_dir)), out_dir, "sessions", meta,
                            workers=workers, setup=functools.partial(_setup, config), progress=progress, desc="sessions",
                            backend=backend, address=address, rrd="none")
    return {"sessions": len(todo_all), "already_done": len(todo_all) - len(todo), "ran": len(summaries),
            "time_s": time.perf_counter() - t0}
