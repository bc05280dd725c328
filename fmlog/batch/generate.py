"""Expert dataset generation into a folder of recordings: resumable, parallel, identified by (env, seed).

Each worker writes its own shard (`shard-<stamp>-w<k>.mcap/.rrd`). Before working, and between
rounds, the folder is scanned: every problem with a `/dataset/expert` or `/dataset/failure`
bundle in any readable chunk (unfinished `.part` shards of a killed run included) is done and never
redone, so killing the run at any moment and running the same command again completes the
dataset with no problem lost, duplicated or half-written. Shards from several machines can be
merged by copying them into one folder.
"""

from __future__ import annotations

import itertools
import math
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

from fmlog.batch.expert_problem import generate_one
from fmlog.batch.presets import GeneratePreset
from fmlog.batch.shards import run_sharded
from fmlog.record import topics as tp
from fmlog.record.protocol import RecorderProtocol

DATASET_FILE = "dataset.json"


@dataclass
class GenerateReport:
    kept: dict[int, int] = field(default_factory=dict)
    failed: dict[int, int] = field(default_factory=dict)
    new_problems: int = 0
    time_s: float = 0.0
    exhausted: list[int] = field(default_factory=list)

    def summary(self) -> dict:
        out = {"new_problems": self.new_problems, "time_s": self.time_s,
               "kept": sum(self.kept.values()), "failed": sum(self.failed.values())}
        for env in sorted(set(self.kept) | set(self.failed)):
            out[f"kept_env{env}"] = self.kept.get(env, 0)
            out[f"failed_env{env}"] = self.failed.get(env, 0)
        return out


def scan(out_dir) -> dict[tuple[int, int], bool]:
    """{(env, seed): kept} of every finished problem in the folder's recordings."""
    from fmlog.record.read import iter_bundles, mcap_paths

    paths = [p for p in mcap_paths(out_dir)] if Path(out_dir).exists() else []
    done: dict[tuple[int, int], bool] = {}
    if not paths:
        return done
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # unfinished shards of a killed run are expected here
        for topic, kept in ((tp.DATASET_EXPERT, True), (tp.DATASET_FAILURE, False)):
            for b in iter_bundles(paths, topic):
                key = (int(b.attrs["env"]), int(b.attrs["seed"]))
                done.setdefault(key, kept)
    return done


def plan_round(done: dict, envs, preset: GeneratePreset, base_seed: int) -> tuple[list[tuple[int, int]], list[int]]:
    """The next (env, seed) items: per env, the smallest unattempted seeds covering the deficit,
    interleaved across envs (a dataset read while it is being made holds every env alike)."""
    per_env, exhausted = [], []
    for env in envs:
        kept = sum(1 for (e, _), k in done.items() if e == env and k)
        need = preset.wanted(env) - kept
        if need <= 0:
            continue
        limit = base_seed + int(math.ceil(preset.wanted(env) * preset.max_attempts_factor))
        free = [s for s in range(base_seed, limit) if (env, s) not in done]
        if not free:
            exhausted.append(env)
        per_env.append([(env, s) for s in free[:need]])
    items = [it for group in itertools.zip_longest(*per_env) for it in group if it is not None]
    return items, exhausted


def _work(item, rec: RecorderProtocol, state, preset: GeneratePreset) -> dict:
    env, seed = item
    return generate_one(env, seed, preset, rec)


def generate(envs, preset: GeneratePreset, out_dir, base_seed: int = 0, workers: int = 1, progress: bool = True,
             metadata: dict | None = None, backend: str = "local", address: str | None = None,
             rrd: str = "all") -> GenerateReport:
    """Complete the dataset in `out_dir` for `envs` to the preset's sizes (backend: "local" or "ray").

    rrd: "all" | "failures" (the problems not kept: a `/dataset/failure`) | "none"."""
    import functools

    t0 = time.perf_counter()
    report = GenerateReport()
    Path(out_dir).mkdir(parents=True, exist_ok=True)
    while True:
        done = scan(out_dir)
        items, exhausted = plan_round(done, envs, preset, base_seed)
        report.exhausted = exhausted
        if not items:
            break
        work = functools.partial(_work, preset=preset)
        summaries = run_sharded(items, work, out_dir, "shard", dict(metadata or {}), workers=workers,
                                progress=progress, desc=f"generate ({preset.name})", backend=backend,
                                address=address, rrd=rrd)
        report.new_problems += len(summaries)
    done = scan(out_dir)
    for (env, _), kept in done.items():
        if env in envs:
            (report.kept if kept else report.failed)[env] = (report.kept if kept else report.failed).get(env, 0) + 1
    report.time_s = time.perf_counter() - t0
    return report


def generate_folder(envs, preset: GeneratePreset, out_dir, base_seed: int = 0, workers: int = 1, progress: bool = True,
                    metadata: dict | None = None, backend: str = "local", address: str | None = None,
                    rrd: str = "all", notify=None) -> dict:
    """`fmlog generate`: check the backend and the folder (a folder made with another preset or goal
    kind is refused) before anything is written, record `dataset.json`, complete the dataset
    (`generate`), and return its summary with the dataset's content hash. notify(line): where a note
    about the folder goes (a resume with another --rrd), before the run starts."""
    from fmlog.batch.resume import rrd_resume_note
    from fmlog.batch.shards import check_backend
    from fmlog.errors import ConfigError
    from fmlog.plan.run_dir import write_json

    check_backend(backend, address)
    out = Path(out_dir)
    from fmlog.batch.dataset import dataset_info
    from fmlog.outputs import folder_lock, shown

    with folder_lock(out):  # one writer per dataset folder: a second generate into it is refused, naming this pid
        info = out / DATASET_FILE
        if info.exists():
            old = dataset_info(out).get("preset")
            old = old if isinstance(old, dict) else {}
            if old.get("name") != preset.name:
                raise ConfigError(f"{info}: this folder holds preset {shown(repr(old.get('name')))}, "
                                  f"not {preset.name!r}; use another --out or the same preset")
            if old.get("goal_kind", "joint") != preset.goal_kind:
                raise ConfigError(f"{info}: this folder holds {shown(repr(old.get('goal_kind', 'joint')))} goals, "
                                  f"not {preset.goal_kind}; use another --out or the same --goal-kind")
        out.mkdir(parents=True, exist_ok=True)
        write_json(info, dict(metadata or {}))
        note = rrd_resume_note(out, "generate", rrd)
        if note and notify is not None:
            notify(note)
        report = generate(envs, preset, out, base_seed=base_seed, workers=workers, progress=progress,
                          metadata=metadata, backend=backend, address=address, rrd=rrd)
    summary = report.summary()
    if summary["kept"]:
        from fmlog.batch.dataset import content_hash, load_dataset

        summary["content_hash"] = content_hash(load_dataset(out))  # what training and evaluation record
    return summary
