"""`fmlog plan P.json [--goal-pose x,y,z,qw,qx,qy,qz] --init linear-batch --num-seeds 10 --iters 25 --out recordings/<run>/`.

Every input (problem, initializer name and checkpoint, device, sizes, seed, the --out path) is
checked before anything is written; `plan_to_dir` then writes the run beside --out and swaps it in
when it has finished, so an existing run folder is replaced only by a complete run.
"""

from __future__ import annotations

import dataclasses
import json
import sys
from pathlib import Path

from fmlog.seed.registry import NAMES_HELP

# PlanConfig field -> the flag that sets it (the CLI names the flag in a ConfigError about the field)
FLAGS = {"PlanConfig.init": "--init", "PlanConfig.num_seeds": "--num-seeds", "PlanConfig.iterations": "--iters",
         "PlanConfig.camera": "--camera", "PlanConfig.perception_cameras": "--cameras", "PlanConfig.run_seed": "--seed",
         "PlanConfig.num_goals": "--goals"}


def add_arguments(p) -> None:
    from fmlog.cli.conventions import deprecated_alias, positional_with_alias

    positional_with_alias(p, "problem", "--problem", "PROBLEM", "problem JSON (see docs/problem_format.md)")
    p.add_argument("--init", default="linear-batch", help=NAMES_HELP)
    p.add_argument("--num-seeds", type=int, default=10, help="number of seeds S")
    deprecated_alias(p, "--seeds", "num_seeds", "--num-seeds", type=int)
    p.add_argument("--iters", type=int, default=25, help="optimizer iteration budget (0 = the seeds only)")
    p.add_argument("--out", required=True, help="run folder (e.g. recordings/<run>/)")
    p.add_argument("--seed", type=int, default=0, help="run seed for cameras, sampling and particles")
    p.add_argument("--camera", type=int, default=0, help="which of the rendered cameras to plan from")
    p.add_argument("--cameras", type=int, default=1,
                   help="views fused by the reconstruction: --camera and the next K-1 (1 is the paper's setting)")
    p.add_argument("--checkpoints", default=None, help="folder holding fm/ and transformer/ checkpoints (default: shipped)")
    p.add_argument("--device", default="cpu", help="cpu, cuda or auto")
    p.add_argument("--goal-pose", default=None, metavar="X,Y,Z,QW,QX,QY,QZ",
                   help="plan to this tool0 pose instead of the problem's goal_rad (metres, unit quaternion wxyz, "
                        "base frame); IK picks the goal configurations")
    p.add_argument("--goals", type=int, default=4,
                   help="a pose goal: at most this many distinct IK goal configurations, seeds split among them")
    p.add_argument("--no-record", action="store_true", help="run unrecorded (for overhead measurement)")
    p.add_argument("--writer", choices=("process", "inline"), default="process",
                   help="where the recording is encoded and written: a writer process beside the planner "
                        "or the planner's own thread")


def run(args) -> int:
    if not args.no_record and args.writer == "process":
        from fmlog.record.writer_process import prestart

        prestart()  # its imports run beside the planner's
    from fmlog.check import configs_in_collision
    from fmlog.plan.plan import PlanConfig
    from fmlog.plan.plan_run import plan_to_dir
    from fmlog.scene import load_problem
    from fmlog.cli import preflight as pf
    from fmlog.cli.out_paths import check_run_out
    from fmlog.scene.io import tool_pose_from_text

    config = PlanConfig(init=args.init, num_seeds=args.num_seeds, iterations=args.iters, camera=args.camera,
                        perception_cameras=args.cameras, run_seed=args.seed, checkpoint_dir=pf.check_checkpoint_dir(args.checkpoints),
                        device=pf.check_device(args.device), num_goals=args.goals)
    pose = tool_pose_from_text(args.goal_pose) if args.goal_pose is not None else None
    problem = load_problem(args.problem, in_collision=configs_in_collision)
    if pose is not None:
        problem = dataclasses.replace(problem, goal_pose=pose, goal_rad=None)  # the pose replaces the goal
    pf.check_initializers([config.init], config.checkpoint_dir, config.device)
    result = plan_to_dir(problem, config, check_run_out(args.out), record=not args.no_record, writer=args.writer)
    json.dump(result, sys.stdout, indent=2)
    print()
    return 0
