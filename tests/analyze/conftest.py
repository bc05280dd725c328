"""A hand-built eval folder written through the real Recorder: six inits x four budgets, known answers.

Seen: envs 1-6 with two problems each (p = 0..11, env = p // 2 + 1); unseen: env 7, four problems.
Problem p is solved by `init` at budget b iff p < quota = BASE[init] + BUMP[b] (seen) or
p < quota // 3 (unseen). A first file holds a stale row (p 0, linear, budget 0, unsolved) that a
"resumed" second file writes again, solved; dedup must keep the second.
"""

from __future__ import annotations

import pytest

from fmlog.plan.rows import EvalRow
from fmlog.record import Recorder

INITS = ("linear", "linear-batch", "transformer", "transformer-batch", "fm-1", "fm-2")
BUDGETS = (0, 5, 25, 100)
BASE = {"linear": 2, "linear-batch": 4, "transformer": 5, "transformer-batch": 7, "fm-1": 8, "fm-2": 9}
BUMP = {0: 0, 5: 1, 25: 2, 100: 3}


def problems():
    seen = [{"env": p // 2 + 1, "seed": p, "split": "seen", "p": p, "problem_id": f"env{p // 2 + 1}-seed{p}"}
            for p in range(12)]
    unseen = [{"env": 7, "seed": p, "split": "unseen", "p": p, "problem_id": f"env7-seed{p}"} for p in range(4)]
    return seen + unseen


def solved(item: dict, init: str, budget: int) -> bool:
    quota = BASE[init] + BUMP[budget]
    return item["p"] < (quota if item["split"] == "seen" else quota // 3)


def row(item: dict, init: str, budget: int, success: bool | None = None) -> dict:
    k = INITS.index(init)
    num_seeds = 1 if init in ("linear", "transformer") else 10
    seed_s = 0.01 * (k + 1)
    optimize_s = 0.001 * budget * (k + 1) * (1 + item["p"])
    ok = solved(item, init, budget) if success is None else success
    return EvalRow(env=item["env"], seed=item["seed"], split=item["split"], problem_id=item["problem_id"],
                   init=init, budget=budget, success=ok, num_feasible=int(ok) * num_seeds, num_seeds=num_seeds,
                   seed_s=seed_s, optimize_s=optimize_s, planning_s=seed_s + optimize_s,
                   perception_s=0.2 + 0.01 * item["p"]).summary()


def write_rows(rec, items, rows_of):
    for item in items:
        with rec.set_problem(item["problem_id"]):
            rec.metrics("render", {"render_time_s": 0.1})  # another stage: must be filtered out
            for r in rows_of(item):
                rec.metrics("eval", r)


@pytest.fixture(scope="session")
def eval_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("eval")
    items = problems()
    first = items[:1]
    with Recorder(d, name="eval-a", rerun=False) as rec:  # crashed run: one stale row of problem 0
        write_rows(rec, first, lambda it: [row(it, "linear", 0, success=False)])
    with Recorder(d, name="eval-b", rerun=False) as rec:  # resumed run: everything, problem 0 again
        write_rows(rec, items, lambda it: [row(it, i, b) for i in INITS for b in BUDGETS])
    return d


@pytest.fixture(scope="session")
def spec():
    """The fixture's generating rules, for tests that recompute answers independently."""
    import types

    return types.SimpleNamespace(INITS=INITS, BUDGETS=BUDGETS, problems=problems, solved=solved, row=row)
