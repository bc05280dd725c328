"""`fmlog session P.json --init fm-2 --rate 5 --out DIR [--clock lockstep|realtime]`: one closed loop, recorded.

Every input is checked before anything is written; --out must be new (or empty); the session runs into
a folder beside it that takes its place when complete (problem.json, config.json, session.mcap, session.rrd). Prints the
session's row (reached, contact, clearance, time to goal, replans, latencies) as JSON.
"""

from __future__ import annotations

import json
import sys

FLAGS = {"SessionConfig.init": "--init", "SessionConfig.rate_hz": "--rate", "SessionConfig.clock": "--clock",
         "SessionConfig.num_seeds": "--num-seeds", "SessionConfig.iterations": "--iters",
         "SessionConfig.first_iterations": "--first-iters", "SessionConfig.run_seed": "--seed",
         "SessionConfig.duration_s": "--duration"}


def add_arguments(p) -> None:
    from fmlog.cli.conventions import deprecated_alias, positional_with_alias
    from fmlog.session.config import CLOCKS, SESSION_INITS

    positional_with_alias(p, "problem", "--problem", "PROBLEM",
                          "problem JSON with a motions section, e.g. from `fmlog scene --scenario NAME --seed S`")
    p.add_argument("--init", default="fm-2", help=f"{', '.join(SESSION_INITS)} "
                                                  "(previous = the remainder of the current plan only)")
    p.add_argument("--rate", type=float, default=5.0, help="replanning rate [Hz]")
    p.add_argument("--clock", choices=CLOCKS, default="lockstep",
                   help="lockstep: the world waits for the planner (replayable); realtime: it does not")
    p.add_argument("--num-seeds", type=int, default=6, help="new seeds per replan beside the remainder")
    deprecated_alias(p, "--seeds", "num_seeds", "--num-seeds", type=int)
    p.add_argument("--iters", type=int, default=10, help="optimizer iterations per replan")
    p.add_argument("--first-iters", type=int, default=25, help="optimizer iterations of the first plan")
    p.add_argument("--duration", type=float, default=None, help="session length limit [s] (none: the scenario's)")
    p.add_argument("--seed", type=int, default=0, help="run seed: camera, sampling, particles")
    p.add_argument("--checkpoints", default=None, help="folder holding fm/ and transformer/ checkpoints")
    p.add_argument("--no-rrd", action="store_true", help="write session.mcap only")
    p.add_argument("--out", required=True, help="session folder (e.g. recordings/session1/)")


def config_from_args(args):
    from fmlog.cli.preflight import check_checkpoint_dir
    from fmlog.session.config import SessionConfig

    return SessionConfig(init=args.init, num_seeds=args.num_seeds, rate_hz=args.rate, clock=args.clock,
                         first_iterations=args.first_iters, iterations=args.iters, duration_s=args.duration,
                         run_seed=args.seed, checkpoint_dir=check_checkpoint_dir(args.checkpoints))


def run(args) -> int:
    from fmlog.check import configs_in_collision
    from fmlog.errors import ProblemError
    from fmlog.cli.preflight import check_initializers
    from fmlog.errors import ConfigError
    from fmlog.cli.out_paths import check_out_dir
    from fmlog.scene.io import load_problem
    from fmlog.session.config import PREVIOUS
    from fmlog.session.run_dir import session_to_dir

    config = config_from_args(args)
    problem = load_problem(args.problem, in_collision=configs_in_collision)
    if problem.goal_rad is None:
        raise ProblemError(f"{args.problem}: a session needs a joint goal (goal_rad); this problem has only a goal_pose")
    out = check_out_dir(args.out)
    if out.is_dir() and any(out.iterdir()):
        raise ConfigError(f"--out {out}: exists and is not empty; give a new folder for the session")
    if config.init != PREVIOUS:
        check_initializers([config.init], config.checkpoint_dir, config.device)
    result = session_to_dir(problem, config, out, rrd=not args.no_rrd)
    json.dump(result.summary(), sys.stdout, indent=2, default=float)
    print(f"\n{out}: {result.row.ticks} ticks, {'reached the goal' if result.row.reached_goal else 'did not reach the goal'}"
          f"{', contact' if result.row.collision else ''}", file=sys.stderr)
    return 0
