"""Perception never stops a plan: `perceive` over sampled problems x fused views 1-6 x two resolutions.

    OMP_NUM_THREADS=1 PYTHONPATH=. .venv/bin/python benchmarks/bench_perception_sweep.py \
        --problems 200 --out recordings/perception_sweep.jsonl

For `--problems` problems (round-robin over the envs, `sample_problem(env, seed)` with seeds from
`--first-seed`, each perceived with the eval's per-problem stage seeds), every resolution of
`--sizes` and every view count of `--cameras`, it runs `fmlog.plan.plan.perceive` as `fmlog plan
--cameras K` / `fmlog eval` do (K cameras rendered, all K fused) and writes one JSON line per case:
whether it raised (and what), how many fused views had no obstacle point (the views that crashed the
TSDF mesh before issue 30), the mesh's faces, the warnings recorded on /log, the time. A
`PerceptionError` naming `min_points` (no view saw any obstacle point: the documented refusal) is
counted apart from a failure; anything else raised is a failure. The run is resumable (finished
cases are skipped); `--report FILE` prints the counts of a file.
"""

from __future__ import annotations

import argparse
import functools
import json
import time
import traceback
from pathlib import Path

SIZES = ("160x120", "320x240")


class LogRecorder:
    """A recorder that keeps what `perceive` logs and its reconstruct summary (nothing written)."""

    def __init__(self):
        self.logs, self.summaries = [], {}

    def stage(self, name):
        import contextlib

        return contextlib.nullcontext()

    def log(self, text, level="INFO"):
        self.logs.append((level, text))

    def metrics(self, stage, summary):
        self.summaries[stage] = dict(summary)

    def __getattr__(self, name):  # camera, points, mesh, arrays: ignored
        return lambda *a, **k: None


@functools.lru_cache(maxsize=1)
def _problem(env: int, seed: int):
    from fmlog.check import configs_in_collision
    from fmlog.scene import sample_problem

    return sample_problem(env, seed, in_collision=configs_in_collision)


def sweep_case(env: int, seed: int, cameras: int, size: str) -> dict:
    """Perceive (env, seed) with `cameras` fused views at `size` ("WxH"); the case's JSON row."""
    from fmlog.errors import PerceptionError
    from fmlog.batch.expert_problem import problem_seed
    from fmlog.plan.plan import PlanConfig, perceive
    from fmlog.plan.rng import StageSeeds
    from fmlog.render import RenderConfig

    width, height = (int(x) for x in size.split("x"))
    problem = _problem(env, seed)
    cfg = PlanConfig(render=RenderConfig(width=width, height=height, num_cameras=cameras), perception_cameras=cameras)
    rec = LogRecorder()
    row = {"env": env, "seed": seed, "problem_id": problem.problem_id, "cameras": cameras, "size": size}
    t0 = time.perf_counter()
    try:
        perception = perceive(problem, cfg, rec, StageSeeds.derive(problem_seed(env, seed)), cameras=cameras)
        row.update(outcome="ok", mesh_faces=0 if perception.mesh is None else int(len(perception.mesh.faces)))
    except PerceptionError as err:
        row.update(outcome="refused" if "min_points" in str(err) else "failed", error=f"PerceptionError: {err}")
    except Exception as err:  # noqa: BLE001  what the sweep counts: anything perceive raises
        row.update(outcome="failed", error=f"{type(err).__name__}: {err}", traceback=traceback.format_exc(limit=6))
    rs = rec.summaries.get("reconstruct", {})
    row.update(time_s=time.perf_counter() - t0, views_without_obstacles=rs.get("views_without_obstacles"),
               mesh_warnings=[text for level, text in rec.logs if level == "WARNING"])
    return row


def load_rows(path: Path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines() if line.strip()] if path.exists() else []


def report(rows: list[dict]) -> None:
    import collections

    problems = {(r["env"], r["seed"]) for r in rows}
    by = collections.Counter(r["outcome"] for r in rows)
    print(f"{len(problems)} problems x settings: {len(rows)} perceive calls; ok {by['ok']}, refused (min_points) "
          f"{by['refused']}, failed {by['failed']}")
    for size in sorted({r["size"] for r in rows}):
        for k in sorted({r["cameras"] for r in rows}):
            sub = [r for r in rows if r["size"] == size and r["cameras"] == k]
            empty = sum(1 for r in sub if (r.get("views_without_obstacles") or 0) > 0)
            warned = sum(1 for r in sub if r["mesh_warnings"])
            no_mesh = sum(1 for r in sub if r["outcome"] == "ok" and r["mesh_faces"] == 0)
            fails = sum(1 for r in sub if r["outcome"] == "failed")
            print(f"  {size} cameras {k}: {len(sub):4d} cases, {empty:3d} with a view that sees no obstacle, "
                  f"{warned:3d} with a mesh warning, {no_mesh:3d} without a mesh, {fails} failed, "
                  f"median {1e3 * sorted(r['time_s'] for r in sub)[len(sub) // 2]:.0f} ms")
    for r in rows:
        if r["outcome"] == "failed":
            print(f"  FAILED {r['problem_id']} cameras {r['cameras']} {r['size']}: {r['error'][:300]}")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--problems", type=int, default=200, help="problems in all, round-robin over --envs")
    ap.add_argument("--first-seed", type=int, default=700, help="first scene seed per env (off the dataset seeds)")
    ap.add_argument("--envs", default="1,2,3,4,5,6,7")
    ap.add_argument("--cameras", type=int, nargs="+", default=[1, 2, 3, 4, 5, 6])
    ap.add_argument("--sizes", nargs="+", default=list(SIZES), help="resolutions WxH")
    ap.add_argument("--out", type=Path, default=Path("recordings/perception_sweep.jsonl"))
    ap.add_argument("--report", type=Path, metavar="FILE", help="print the counts of FILE and exit")
    args = ap.parse_args(argv)
    if args.report:
        report(load_rows(args.report))
        return 0
    import torch

    torch.set_num_threads(1)
    envs = [int(e) for e in args.envs.split(",")]
    problems = [(envs[i % len(envs)], args.first_seed + i // len(envs)) for i in range(args.problems)]
    args.out.parent.mkdir(parents=True, exist_ok=True)
    done = {(r["env"], r["seed"], r["cameras"], r["size"]) for r in load_rows(args.out)}
    t0 = time.perf_counter()
    for env, seed in problems:
        rows = [sweep_case(env, seed, k, size) for size in args.sizes for k in args.cameras
                if (env, seed, k, size) not in done]
        with args.out.open("a") as f:
            f.writelines(json.dumps(r) + "\n" for r in rows)
        if rows:
            bad = [f"{r['cameras']}@{r['size']}" for r in rows if r["outcome"] != "ok"]
            print(f"env {env} seed {seed}: {len(rows)} cases, {sum(r['time_s'] for r in rows):.1f} s"
                  + (f", not ok: {bad}" if bad else ""), flush=True)
    print(f"wall {time.perf_counter() - t0:.0f} s")
    report(load_rows(args.out))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
