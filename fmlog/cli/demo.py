"""`fmlog demo` (the README's `make demo`): plan a built-in scene with `fm-2` and `linear-batch` on the
shipped checkpoints, write `recordings/demo/<init>/run.mcap|.rrd`, print verdicts and times."""

from __future__ import annotations

import json
import sys
from importlib import resources
from pathlib import Path

DEMO_PROBLEM = "demo_problem.json"


def add_arguments(p) -> None:
    from fmlog.cli.conventions import deprecated_alias, positional_with_alias

    positional_with_alias(p, "problem", "--problem", "PROBLEM", "a problem JSON (default: the built-in scene)",
                          required=False)
    p.add_argument("--out", default="recordings/demo", help="output folder (one run folder per initializer)")
    p.add_argument("--init", default="fm-2,linear-batch", help="comma list of initializers to compare")
    deprecated_alias(p, "--inits", "init", "--init")
    p.add_argument("--iters", type=int, default=25, help="optimizer iteration budget")
    p.add_argument("--num-seeds", type=int, default=10, help="seeds per batched initializer")
    deprecated_alias(p, "--seeds", "num_seeds", "--num-seeds", type=int)
    p.add_argument("--checkpoints", default=None, help="folder with fm/ and transformer/ (default: shipped)")


def builtin_problem_path() -> Path:
    return Path(str(resources.files("fmlog.scene") / "builtin" / DEMO_PROBLEM))


def run(args) -> int:
    from fmlog.record.writer_process import prestart

    prestart()  # the recording writer's imports run beside the planner's
    from fmlog.plan.plan import PlanConfig
    from fmlog.plan.plan_run import plan_to_dir
    from fmlog.check import configs_in_collision
    from fmlog.scene import load_problem

    from fmlog.cli import preflight as pf
    from fmlog.cli.out_paths import check_out_dir, check_run_out

    problem = load_problem(args.problem or builtin_problem_path(), in_collision=configs_in_collision)
    pf.check_int(args.num_seeds, "--num-seeds", 1, pf.MAX_SEEDS)
    pf.check_int(args.iters, "--iters", 0, pf.MAX_ITERATIONS)
    inits = [x.strip() for x in args.init.split(",") if x.strip()]
    pf.check_initializers(inits, pf.check_checkpoint_dir(args.checkpoints), "cpu", flag="--init")
    out = check_out_dir(args.out)
    for init in inits:
        check_run_out(out / init)
    results = []
    for init in inits:
        config = PlanConfig(init=init, num_seeds=args.num_seeds, iterations=args.iters, checkpoint_dir=args.checkpoints)
        res = plan_to_dir(problem, config, out / init)
        results.append(res)
        t = res["times_s"]
        if not args.json:
            print(f"{init:>18}: success={res['success']}  feasible seeds {res['num_feasible']}/{res['num_seeds']}  "
              f"best seed {res['best_seed']} ({res['best_verdict']})  seed {t['seed'] * 1e3:.1f} ms  "
                  f"optimize {t['optimize'] * 1e3:.0f} ms  check {t['check'] * 1e3:.0f} ms", file=sys.stderr)
    json.dump({"problem_id": problem.problem_id, "results": results}, sys.stdout, indent=2)
    print()
    if args.json:
        return 0
    first = out / results[0]["init"]
    print(f"""
Open the recordings:
  Rerun:    .venv/bin/rerun {first}/run.rrd        (the robot moves along its plan; or: fmlog replay {first} --view)
  Info:     .venv/bin/fmlog recordings info {first}
  Foxglove: open {first}/run.mcap in Foxglove (File > Open local file)
  Replay:   .venv/bin/fmlog replay {first}
Plan to a tool pose in the same scene (IK solutions drawn under /ik/solutions):
  .venv/bin/fmlog plan {args.problem or builtin_problem_path()} --goal-pose 0.35,0.35,0.35,0,1,0,0 --out recordings/pose""", file=sys.stderr)
    return 0
