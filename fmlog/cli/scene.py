"""`fmlog scene --env E --seed S --out P.json`: sample one problem and write it (byte-identical per (E, S)).

`fmlog scene --scenario NAME --seed S --out P.json` writes a dynamic scenario instead (a problem with a
`motions` section, `fmlog.scene.scenarios`; byte-identical per (NAME, S))."""

from __future__ import annotations

import argparse
from pathlib import Path

from fmlog.check import configs_in_collision
from fmlog.errors import ProblemError
from fmlog.scene.io import save_problem
from fmlog.scene.sampler import GOAL_KINDS, SceneConfig, sample_problem


def add_arguments(parser: argparse.ArgumentParser) -> None:
    from fmlog.scene.scenarios import SCENARIOS

    parser.add_argument("--env", type=int, default=None, help="scene family 1..7 (7 = held out)")
    parser.add_argument("--scenario", choices=SCENARIOS, default=None,
                        help="a dynamic scenario (moving obstacles; its family follows from the seed) instead of --env")
    parser.add_argument("--seed", type=int, required=True, help="sampling seed (>= 0)")
    parser.add_argument("--out", type=Path, required=True, help="problem JSON to write (an existing file is replaced, by one rename once the new one is whole)")
    parser.add_argument("--goal-kind", choices=GOAL_KINDS, default="joint",
                        help="joint: goal configuration in a target region; pose: goal tool pose in "
                             "a target region along its approach (shelf cell, drawer, bin, ...) + the sampler's IK pick")


def run(args: argparse.Namespace) -> int:
    from fmlog.cli.preflight import check_seed
    from fmlog.cli.out_paths import check_out_file

    check_seed(args.seed)
    if not args.out.parent.is_dir():
        raise ProblemError(f"{args.out}: folder {args.out.parent} does not exist")
    check_out_file(args.out, suffixes=(".json",))
    if (args.env is None) == (args.scenario is None):
        raise ProblemError("give exactly one of --env E and --scenario NAME")
    if args.scenario is not None:
        from fmlog.scene.scenarios import sample_scenario

        if args.goal_kind != "joint":
            raise ProblemError(f"--goal-kind {args.goal_kind}: a --scenario has a joint goal")
        problem = sample_scenario(args.scenario, args.seed, in_collision=configs_in_collision)
    else:
        problem = sample_problem(args.env, args.seed, in_collision=configs_in_collision,
                                 config=SceneConfig(goal_kind=args.goal_kind))
    save_problem(problem, args.out)
    if args.json:
        import json

        print(json.dumps({"path": str(args.out), "problem_id": problem.problem_id, "obstacles": len(problem.obstacles)}))
    else:
        print(f"{args.out}: {problem.problem_id}, {len(problem.obstacles)} obstacles")
    return 0
