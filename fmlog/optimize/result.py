"""What `optimize` returns: every optimized seed, its cost terms, feasibility, history and snapshots."""

from __future__ import annotations

from dataclasses import dataclass, field

import torch


@dataclass
class IterRecord:
    """The state after one iteration (0 = the seeds). cost (S,); terms name -> (S,); q (S, T, D) [rad] or None."""

    iteration: int
    phase: str  # "seed", "particle" or "lbfgs"
    cost: torch.Tensor
    terms: dict[str, torch.Tensor]
    q: torch.Tensor | None = None


@dataclass
class History:
    """The kept iterations, stacked: I rows of S seeds, on the optimizer's device until `cpu()`.

    iterations (I,) and phases (I,) ("seed", "particle", "lbfgs"); cost (I, S); terms name -> (I, S);
    q (I, S, T, D) [rad] or None (kept with `record_trajectories`). Iterating gives one `IterRecord`
    per row; `cpu()` copies everything to the host in one go (a recorder's single transfer).
    """

    iterations: list[int] = field(default_factory=list)
    phases: list[str] = field(default_factory=list)
    cost: torch.Tensor | None = None
    terms: dict[str, torch.Tensor] = field(default_factory=dict)
    q: torch.Tensor | None = None

    @classmethod
    def stack(cls, rows: dict[int, IterRecord]) -> History:
        """Rows keyed by iteration (any order) -> one History in iteration order."""
        if not rows:
            return cls()
        recs = [rows[i] for i in sorted(rows)]
        qs = [r.q for r in recs]
        return cls([r.iteration for r in recs], [r.phase for r in recs], torch.stack([r.cost for r in recs]),
                   {k: torch.stack([r.terms[k] for r in recs]) for k in recs[0].terms},
                   torch.stack(qs) if all(q is not None for q in qs) else None)

    def cpu(self) -> History:
        """The same history with every tensor on the host (one copy per array, not per iteration)."""
        return History(list(self.iterations), list(self.phases), None if self.cost is None else self.cost.cpu(),
                       {k: v.cpu() for k, v in self.terms.items()}, None if self.q is None else self.q.cpu())

    def __len__(self) -> int:
        return len(self.iterations)

    def _row(self, i: int) -> IterRecord:
        return IterRecord(self.iterations[i], self.phases[i], self.cost[i], {k: v[i] for k, v in self.terms.items()},
                          None if self.q is None else self.q[i])

    def __getitem__(self, index):
        if isinstance(index, slice):
            return [self._row(i) for i in range(len(self))[index]]
        return self._row(range(len(self))[index])

    def __iter__(self):
        return (self._row(i) for i in range(len(self)))


@dataclass
class Snapshot:
    """Full state at a chosen iteration, identical to the final state of a run with that budget."""

    iteration: int
    trajectories_rad: torch.Tensor  # (S, T, D)
    cost: torch.Tensor  # (S,)
    terms: dict[str, torch.Tensor]
    feasible: torch.Tensor  # (S,) bool
    elapsed_s: float = 0.0  # optimizer wall time from its start to this iteration (bookkeeping excluded)
    source_iteration: torch.Tensor | None = None  # (S,) long: the iteration each seed's best state comes from


@dataclass
class OptimizeResult:
    """trajectories_rad: (S, T, D) [rad]; cost (S,); terms name -> (S,); feasibility name -> (S,).

    Per seed these are its best state (`fmlog.optimize.best`): the last one its own estimate calls
    feasible, else the last; `source_iteration` says which. `history` holds the iterates as they were."""

    trajectories_rad: torch.Tensor
    cost: torch.Tensor
    terms: dict[str, torch.Tensor]
    feasibility: dict[str, torch.Tensor]
    best_index: int
    iterations: int
    evaluations: int  # batched cost evaluations (line-search retries on a subset count as one)
    time_s: float  # wall time of the whole call, bookkeeping included
    particle_time_s: float
    lbfgs_time_s: float
    history: History = field(default_factory=History)
    snapshots: dict[int, Snapshot] = field(default_factory=dict)
    bookkeeping_time_s: float = 0.0  # part of time_s spent keeping the history and snapshots
    source_iteration: torch.Tensor | None = None  # (S,) long: the iteration each returned seed comes from (best iterate)

    @property
    def feasible(self) -> torch.Tensor:
        """(S,) bool: the optimizer's own estimate (sphere model, limits, goal tolerance)."""
        return self.feasibility["feasible"]

    def summary(self) -> dict[str, float | int | bool | str]:
        b = self.best_index
        out: dict[str, float | int | bool | str] = {
            "num_seeds": int(self.cost.shape[0]),
            "iterations": self.iterations,
            "evaluations": self.evaluations,
            "time_s": self.time_s,
            "particle_time_s": self.particle_time_s,
            "lbfgs_time_s": self.lbfgs_time_s,
            "bookkeeping_time_s": self.bookkeeping_time_s,
            "best_index": b,
            "best_cost": float(self.cost[b]),
            "best_feasible": bool(self.feasible[b]),
            "num_feasible": int(self.feasible.sum()),
            "min_cost": float(self.cost.min()),
        }
        if self.source_iteration is not None:
            out["best_source_iteration"] = int(self.source_iteration[b])
            out["num_from_earlier_iterate"] = int((self.source_iteration < self.iterations).sum())
        for k, v in self.terms.items():
            out[f"best_{k}"] = float(v[b])
        out["best_min_distance_m"] = float(self.feasibility["min_distance_m"][b])
        return out


def concat_results(results: list[OptimizeResult]) -> OptimizeResult:
    """Runs over disjoint seed groups (one per goal of a pose-goal plan) as one result of S = sum S_g seeds.

    Every run must have the same iterations and snapshots (one config). Times add up (the runs are
    sequential); the best seed is re-chosen over all: lowest cost among the optimizer-feasible, else lowest."""
    if len(results) == 1:
        return results[0]
    first = results[0]
    cost = torch.cat([r.cost for r in results])
    feas = {k: torch.cat([r.feasibility[k] for r in results]) for k in first.feasibility}
    ok = feas["feasible"]
    best = int(torch.nonzero(ok)[torch.argmin(cost[ok])]) if bool(ok.any()) else int(torch.argmin(cost))
    hs = [r.history for r in results]
    assert all(h.iterations == hs[0].iterations for h in hs), "concat_results: runs kept different iterations"
    history = History(list(hs[0].iterations), list(hs[0].phases),
                      None if hs[0].cost is None else torch.cat([h.cost for h in hs], dim=1),  # (I, S)
                      {k: torch.cat([h.terms[k] for h in hs], dim=1) for k in hs[0].terms},
                      None if any(h.q is None for h in hs) else torch.cat([h.q for h in hs], dim=1))
    snapshots = {it: Snapshot(it, torch.cat([r.snapshots[it].trajectories_rad for r in results]),
                              torch.cat([r.snapshots[it].cost for r in results]),
                              {k: torch.cat([r.snapshots[it].terms[k] for r in results]) for k in s0.terms},
                              torch.cat([r.snapshots[it].feasible for r in results]),
                              sum(r.snapshots[it].elapsed_s for r in results),
                              _cat_or_none([r.snapshots[it].source_iteration for r in results]))
                 for it, s0 in first.snapshots.items()}
    return OptimizeResult(
        trajectories_rad=torch.cat([r.trajectories_rad for r in results]), cost=cost,
        terms={k: torch.cat([r.terms[k] for r in results]) for k in first.terms}, feasibility=feas,
        best_index=best, iterations=first.iterations, evaluations=sum(r.evaluations for r in results),
        time_s=sum(r.time_s for r in results), particle_time_s=sum(r.particle_time_s for r in results),
        lbfgs_time_s=sum(r.lbfgs_time_s for r in results), history=history, snapshots=snapshots,
        bookkeeping_time_s=sum(r.bookkeeping_time_s for r in results),
        source_iteration=_cat_or_none([r.source_iteration for r in results]))


def _cat_or_none(parts: list) -> torch.Tensor | None:
    return None if any(p is None for p in parts) else torch.cat(parts)
