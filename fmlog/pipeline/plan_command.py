"""`fmlog plan --problem P.json --init linear-batch --seeds 10 --iters 25 --out recordings/<run>/`."""

from __future__ import annotations

import json
import sys
from pathlib import Path

from fmlog.pipeline.config_io import to_dict
from fmlog.pipeline.run_dir import CONFIG_FILE, PROBLEM_FILE, RECORDING_NAME, write_json
from fmlog.seed.registry import NAMES_HELP


def add_arguments(p) -> None:
    p.add_argument("--problem", required=True, help="problem JSON (see docs/problem_format.md)")
    p.add_argument("--init", default="linear-batch",
                   help=f"{NAMES_HELP} (default linear-batch)")
    p.add_argument("--seeds", type=int, default=10, help="number of seeds S (default 10)")
    p.add_argument("--iters", type=int, default=25, help="optimizer iteration budget (default 25; 0 = seeds only)")
    p.add_argument("--out", required=True, help="run folder (e.g. recordings/<run>/)")
    p.add_argument("--seed", type=int, default=0, help="run seed for cameras, sampling and particles (default 0)")
    p.add_argument("--camera", type=int, default=0, help="which of the rendered cameras to plan from (default 0)")
    p.add_argument("--checkpoints", default=None, help="folder holding fm/ and transformer/ checkpoints")
    p.add_argument("--device", default="cpu", help="cpu, cuda or auto (default cpu)")
    p.add_argument("--no-record", action="store_true", help="run unrecorded (for overhead measurement)")


def run(args) -> int:
    from fmlog.pipeline.plan import PlanConfig
    from fmlog.check import configs_in_collision
    from fmlog.scene import load_problem

    problem = load_problem(args.problem, in_collision=configs_in_collision)
    config = PlanConfig(init=args.init, num_seeds=args.seeds, iterations=args.iters, camera=args.camera,
                        run_seed=args.seed, checkpoint_dir=args.checkpoints, device=args.device)
    result = plan_to_dir(problem, config, Path(args.out), record=not args.no_record)
    json.dump(result, sys.stdout, indent=2)
    print()
    return 0


def plan_to_dir(problem, config, out: Path, record: bool = True) -> dict:
    """Plan `problem` into run folder `out` (problem.json, config.json, run.mcap, run.rrd); the JSON result."""
    from fmlog.pipeline.plan import perceive, seed_and_optimize
    from fmlog.pipeline.rng import StageSeeds
    from fmlog.record import NullRecorder, Recorder
    from fmlog.scene import save_problem

    _validate(config)
    seeds = StageSeeds.derive(config.run_seed)
    out.mkdir(parents=True, exist_ok=True)
    save_problem(problem, out / PROBLEM_FILE)
    write_json(out / CONFIG_FILE, to_dict(config))
    meta = {"command": "plan", "config": to_dict(config), "seeds": seeds.as_dict(), "problem_id": problem.problem_id}
    if record:
        for old in (out / f"{RECORDING_NAME}.mcap", out / f"{RECORDING_NAME}.rrd"):
            old.unlink(missing_ok=True)  # a re-plan into the same folder replaces its recording
    rec = Recorder(out, name=RECORDING_NAME, metadata=meta) if record else NullRecorder()
    with rec:
        with rec.set_problem(problem.problem_id):
            rec.scene(problem)
            perception = perceive(problem, config, rec, seeds)
            outcome = seed_and_optimize(problem, perception, config, rec, seeds)
    best = outcome.verdicts[outcome.best_seed]
    return {"problem_id": problem.problem_id, "init": config.init, "success": outcome.success,
            "best_seed": outcome.best_seed, "num_feasible": int(outcome.feasible.sum()),
            "num_seeds": int(len(outcome.feasible)), "best_verdict": best.reason,
            "times_s": {k: round(v, 6) for k, v in outcome.times_s.items()},
            "recordings": [str(out / f"{RECORDING_NAME}{s}") for s in (".mcap", ".rrd")] if record else []}


def _validate(config) -> None:
    from fmlog.errors import ConfigError

    if config.num_seeds < 1:
        raise ConfigError(f"--seeds {config.num_seeds}: need >= 1")
    if config.iterations < 0:
        raise ConfigError(f"--iters {config.iterations}: need >= 0")
    if not 0 <= config.camera < config.render.num_cameras:
        raise ConfigError(f"--camera {config.camera}: allowed 0..{config.render.num_cameras - 1}")
