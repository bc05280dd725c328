"""`fmlog sessions --scenarios human-reach,sliding-box,drop-in,static --scenario-seeds 0..9 --init linear-batch,fm-2,previous
--out DIR --workers W [--rate 5] [--clock lockstep|realtime] [--recordings none|mcap|all] [--backend ray]`.

Every (scenario, seed, initializer) is one session (`fmlog.batch.sessions`); the `/metrics` rows land in
shards `DIR/sessions-<stamp>-w<k>.mcap` that `fmlog tables DIR` turns into the session table. Rerunning
into the same folder runs only the sessions missing there.
"""

from __future__ import annotations

import json
import sys

from fmlog.errors import ConfigError

FLAGS = {"SessionsConfig.scenarios": "--scenarios", "SessionsConfig.inits": "--init", "SessionsConfig.seeds": "--scenario-seeds",
         "SessionConfig.rate_hz": "--rate", "SessionConfig.clock": "--clock", "SessionConfig.num_seeds": "--num-seeds",
         "SessionConfig.iterations": "--iters", "SessionConfig.duration_s": "--duration"}


def parse_seeds(text: str, flag: str = "--scenario-seeds") -> tuple[int, ...]:
    """"0..9", "3", "0,2,5" -> seeds (each >= 0)."""
    out: list[int] = []
    for part in str(text).split(","):
        part = part.strip()
        try:
            if ".." in part:
                a, b = part.split("..", 1)
                out += list(range(int(a), int(b) + 1))
            else:
                out.append(int(part))
        except ValueError:
            raise ConfigError(f"{flag} {text!r}: expected a range like 0..9, a seed or a list like 0,2,5") from None
    if not out or min(out) < 0:
        raise ConfigError(f"{flag} {text!r}: need seeds >= 0")
    return tuple(dict.fromkeys(out))


def add_arguments(p) -> None:
    from fmlog.batch.sessions import RECORDINGS
    from fmlog.cli.batch_flags import add_backend_arguments
    from fmlog.cli.conventions import deprecated_alias
    from fmlog.scene.scenarios import SCENARIOS
    from fmlog.session.config import CLOCKS, SESSION_INITS

    p.add_argument("--scenarios", default=",".join(SCENARIOS), help=f"comma list of {', '.join(SCENARIOS)}")
    p.add_argument("--scenario-seeds", default="0..9", help="scenario seeds: 0..9, 4 or 0,3,5")
    deprecated_alias(p, "--seeds", "scenario_seeds", "--scenario-seeds")
    p.add_argument("--init", default="linear-batch,transformer-batch,fm-1,fm-2,previous",
                   help=f"comma list of {', '.join(SESSION_INITS)}")
    deprecated_alias(p, "--inits", "init", "--init")
    p.add_argument("--rate", type=float, default=5.0, help="replanning rate [Hz]")
    p.add_argument("--clock", choices=CLOCKS, default="lockstep", help="lockstep or realtime")
    p.add_argument("--num-seeds", type=int, default=6, help="new seeds per replan beside the remainder")
    deprecated_alias(p, "--new-seeds", "num_seeds", "--num-seeds", type=int)
    p.add_argument("--iters", type=int, default=10, help="optimizer iterations per replan")
    p.add_argument("--duration", type=float, default=None, help="session length limit [s] (none: the scenario's)")
    p.add_argument("--checkpoints", default=None, help="folder holding fm/ and transformer/ checkpoints")
    p.add_argument("--recordings", choices=RECORDINGS, default="none",
                   help="per-session folders under DIR/sessions/: none (rows only), mcap, all (+ .rrd)")
    p.add_argument("--out", required=True, help="output folder (shards)")
    p.add_argument("--workers", type=int, default=1, help="worker processes (or Ray actors)")
    add_backend_arguments(p)
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def run(args) -> int:
    from fmlog.cli.preflight import check_checkpoint_dir, check_initializers, check_int
    from fmlog.cli.out_paths import check_out_dir
    from fmlog.batch.sessions import SessionsConfig, run_sessions
    from fmlog.session.config import PREVIOUS, SessionConfig

    check_int(args.workers, "--workers", 1, 256)
    base = SessionConfig(num_seeds=args.num_seeds, rate_hz=args.rate, clock=args.clock, iterations=args.iters,
                         duration_s=args.duration, checkpoint_dir=check_checkpoint_dir(args.checkpoints))
    config = SessionsConfig(tuple(s.strip() for s in args.scenarios.split(",") if s.strip()), parse_seeds(args.scenario_seeds, "--scenario-seeds"),
                            tuple(i.strip() for i in args.init.split(",") if i.strip()), base, args.recordings)
    check_initializers([i for i in config.inits if i != PREVIOUS], base.checkpoint_dir, base.device)
    out = check_out_dir(args.out)
    summary = run_sessions(config, out, workers=args.workers, progress=not args.no_progress, backend=args.backend,
                           address=args.address)
    json.dump(summary, sys.stdout, indent=2)
    print()
    return 0
