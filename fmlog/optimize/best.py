"""The best iterate per seed: what `optimize` returns instead of the last one.

A run keeps its iterates at `OptimizeConfig.best_check_iterations` (below its budget) as candidates.
At the end, and at every snapshot, each seed gets the last state that its own feasibility estimate
calls feasible, else the last state. L-BFGS never raises a seed's cost, so from the first L-BFGS
iterate on "the last feasible" is "the feasible one of lowest cost". The estimate is computed lazily:
on the last state of every seed, then, latest first, on the candidates of the seeds still infeasible,
so a run whose seeds end feasible pays one estimate. The candidate iterations do not depend on the
budget, so the result at budget b still equals the snapshot at b of a longer run.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch


@dataclass
class Candidate:
    """An iterate kept for the choice: q (S, T, D) [rad], its cost (S,) and terms, when known (else None)."""

    iteration: int
    q: torch.Tensor
    cost: torch.Tensor | None = None
    terms: dict | None = None


@dataclass
class Choice:
    """Per seed: the chosen q (S, T, D), cost (S,), terms, feasibility dict and the iteration it comes from (S,)."""

    q: torch.Tensor
    cost: torch.Tensor
    terms: dict
    feasibility: dict
    iteration: torch.Tensor


def choose(prob, candidates: list[Candidate], last: Candidate, last_feasibility: dict | None = None) -> Choice:
    """The best state per seed among `candidates` (any order) and `last` (the run's final state, cost known)."""
    cost_fn = prob.cost
    feas = last_feasibility if last_feasibility is not None else cost_fn.feasibility(last.q)
    S = last.q.shape[0]
    q, cost = last.q, last.cost
    terms, feas = dict(last.terms), dict(feas)
    source = torch.full((S,), last.iteration, dtype=torch.long, device=q.device)
    need = torch.nonzero(~feas["feasible"]).flatten()
    copied = False
    for cand in sorted(candidates, key=lambda c: -c.iteration):
        if cand.iteration >= last.iteration or need.numel() == 0:
            continue
        sub = cost_fn.feasibility(cand.q[need])
        ok = sub["feasible"]
        if not bool(ok.any()):
            continue
        take, rows = need[ok], torch.nonzero(ok).flatten()
        if cand.cost is None:
            c_cost, c_terms = prob.evaluate(cand.q[take])
        else:
            c_cost, c_terms = cand.cost[take], {k: v[take] for k, v in cand.terms.items()}
        if not copied:  # copy on first write: the last state's tensors belong to the caller
            q, cost = q.clone(), cost.clone()
            terms = {k: v.clone() for k, v in terms.items()}
            feas = {k: v.clone() for k, v in feas.items()}
            copied = True
        q[take], cost[take], source[take] = cand.q[take], c_cost, cand.iteration
        for k in terms:
            terms[k][take] = c_terms[k]
        for k in feas:
            feas[k][take] = sub[k][rows]
        need = need[~ok]
    return Choice(q, cost, terms, feas, source)
