"""Rebuild tests/seed/data/shipped_fixture.npz at HEAD (the shipped-checkpoint guard's problems).

    fmlog generate --env 1..7 --preset cpu --problems 2 --seed 5000 --workers 1 --rrd none --out recordings/fixture-5000
    python scripts/make_shipped_fixture.py recordings/fixture-5000 tests/seed/data/shipped_fixture.npz

Per kept problem: id, env, seed, start, goal (float32), the expert's trajectory (128 x 6 float32)
and camera 0's 1,024-point labelled cloud (float16); the dataset's content hash is printed for
the test's docstring.
"""

from __future__ import annotations

import sys

import numpy as np


def main(argv=None) -> int:
    argv = sys.argv[1:] if argv is None else argv
    if len(argv) != 2:
        print(__doc__, file=sys.stderr)
        return 2
    from fmlog.batch.dataset import content_hash, load_dataset

    ds = load_dataset(argv[0])
    order = np.lexsort((ds.seed, ds.env))
    np.savez_compressed(argv[1], problem_id=ds.problem_id[order].astype(str), env=ds.env[order].astype(np.int64),
                        seed=ds.seed[order].astype(np.int64), start_rad=ds.start_rad[order].astype(np.float32),
                        goal_rad=ds.goal_rad[order].astype(np.float32),
                        expert_rad=ds.trajectories_rad[order].astype(np.float32),
                        points=ds.clouds[order, 0].astype(np.float16))
    print(f"{len(order)} problems, dataset {content_hash(ds)}: {', '.join(ds.problem_id[order])}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
