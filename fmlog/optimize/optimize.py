"""The verb: `optimize(seeds, start, goal, field, config, generator)` -> `OptimizeResult`.

Seeds (S, T, D) from an initializer are projected onto the control-point basis (start held fixed),
moved by `particle_iterations` MPPI steps and then by batched L-BFGS, and returned as (S, T, D).
Iteration i of a run is the same computation whatever the budget, so snapshots at i are exactly
the result of a run with budget i.
"""

from __future__ import annotations

import time

import torch

from fmlog.errors import PlanningError
from fmlog.optimize import compiled, lbfgs
from fmlog.optimize.best import Candidate, Choice, choose
from fmlog.optimize.basis import along_time, bspline_basis, fit_free_points
from fmlog.optimize.config import OptimizeConfig
from fmlog.optimize.cost import TrajectoryCost
from fmlog.optimize.particle import noise_map, particle_step
from fmlog.optimize.result import History, IterRecord, OptimizeResult, Snapshot
from fmlog.robot import load_ur5e


def _check_inputs(seeds_rad, start_rad, goal_rad):
    if not isinstance(seeds_rad, torch.Tensor) or seeds_rad.ndim != 3 or seeds_rad.shape[-1] != 6:
        raise PlanningError(f"optimize: seeds_rad must be a torch tensor (S, T, 6), got {getattr(seeds_rad, 'shape', type(seeds_rad))}")
    if seeds_rad.shape[0] < 1 or seeds_rad.shape[1] < 4:
        raise PlanningError(f"optimize: seeds_rad needs S >= 1 and T >= 4, got shape {tuple(seeds_rad.shape)}")
    for name, v in (("start_rad", start_rad), ("goal_rad", goal_rad)):
        if tuple(torch.as_tensor(v).shape) != (6,):
            raise PlanningError(f"optimize: {name} must have shape (6,), got {tuple(torch.as_tensor(v).shape)}")
    if not torch.isfinite(seeds_rad).all():
        raise PlanningError("optimize: seeds_rad contains NaN or inf")


class _Problem:
    """The optimization variables (free control points c_1..c_{C-2}) and how they map to trajectories.

    Both ends are held: c_0 = start and c_{C-1} = goal (the clamped spline passes through both), so
    every optimized trajectory starts at the start and ends exactly at the goal.
    """

    def __init__(self, cost: TrajectoryCost, cfg: OptimizeConfig, T: int):
        B = bspline_basis(T, cfg.num_control_points)
        dev, dt = cost.device, cost.dtype
        self.B_free = torch.as_tensor(B[:, 1:-1], dtype=dt, device=dev)  # (T, C-2)
        self.B_free_t = self.B_free.t().contiguous()  # (C-2, T): gradients on q -> on the free points
        ends = torch.as_tensor(B[:, [0, -1]], dtype=dt, device=dev)  # (T, 2)
        self.fixed = ends @ torch.stack([cost.start, cost.goal])  # (T, D)
        self.fit = torch.as_tensor(fit_free_points(B), dtype=dt, device=dev)  # (C-2, T)
        self.noise_W = torch.as_tensor(noise_map(B.shape[1] - 2, cfg.particle_noise_knots), dtype=dt, device=dev)
        self.cost, self.cfg = cost, cfg
        self.shape = (B.shape[1] - 2, 6)

    def to_q(self, x: torch.Tensor) -> torch.Tensor:
        """(s, C-2, D) -> (s, T, D) [rad]."""
        return self.fixed + along_time(self.B_free, x)

    def from_q(self, q: torch.Tensor) -> torch.Tensor:
        return along_time(self.fit, q - self.fixed)

    def value_and_grad(self, x_flat: torch.Tensor, _idx: torch.Tensor):
        """Free points (s, (C-2)*D) -> cost (s,), its gradient (s, (C-2)*D) and the terms (hand-derived, no autograd)."""
        ev = self.cost.evaluate(self.to_q(x_flat.reshape(-1, *self.shape)), with_grad=True)
        return ev.total, along_time(self.B_free_t, ev.grad_q).reshape(x_flat.shape), ev.terms

    def value_and_grad_all(self, x_flat: torch.Tensor):
        """`value_and_grad` of every seed for `lbfgs.step_all` under torch.compile: the cost's own eager
        formulas, which the compiled step traces inline (one graph per iteration)."""
        total, terms, grad_q = self.cost._evaluate(self.to_q(x_flat.reshape(-1, *self.shape)),
                                                   self.cfg.collision_time_stride, True)
        return total, along_time(self.B_free_t, grad_q).reshape(x_flat.shape), terms

    def particle_cost(self, x: torch.Tensor) -> torch.Tensor:
        return self.cost.evaluate(self.to_q(x), self.cfg.particle_time_stride).total

    def evaluate(self, q: torch.Tensor):
        ev = self.cost.evaluate(q)
        return ev.total, ev.terms


def _sync(device: torch.device):
    if device.type == "cuda":
        torch.cuda.synchronize(device)


class _Book:
    """The history and snapshots of one run, kept as device tensors: no sync, no copy, little extra work.

    A cost the optimizer computes anyway is reused (an L-BFGS iterate's, the L-BFGS start's evaluation
    for the last particle iteration); the others (the seeds, particle iterations) are evaluated in one
    batch at the end. A snapshot is evaluated when taken, as the final state of a run with that budget
    is, so it equals that run. `seconds` is the wall time spent here.
    """

    def __init__(self, prob: _Problem, cfg: OptimizeConfig, device: torch.device, t_start: float):
        self.prob, self.cfg, self.device, self.t_start = prob, cfg, device, t_start
        self.rows: dict[int, IterRecord] = {}
        self.pending: dict[int, tuple[str, torch.Tensor]] = {}  # iteration -> (phase, q): cost not known yet
        self.snapshots: dict[int, Snapshot] = {}
        self.snap_at = {i for i in cfg.snapshot_iterations if i <= cfg.iterations}
        self.seconds = 0.0
        self.candidates: list[Candidate] = []  # iterates the best-iterate choice considers (`fmlog.optimize.best`)

    def candidate(self, it: int, q: torch.Tensor, cost=None, terms=None) -> None:
        """Keep iterate `it` for the best-iterate choice if it is one of `best_check_iterations` below the budget."""
        if it in self.cfg.best_check_iterations and it < self.cfg.iterations:
            self.candidates.append(Candidate(it, q, cost, terms))

    def wants_q(self, it: int) -> bool:
        """Whether iteration `it`'s trajectories are kept (a candidate, a snapshot, or recorded), its cost known."""
        return (it in self.cfg.best_check_iterations or it in self.snap_at or
                (self.cfg.record_trajectories and it % self.cfg.record_stride == 0))

    def elapsed_s(self) -> float:
        """Optimizer wall time so far, bookkeeping excluded (syncs a GPU: only at snapshots and the end)."""
        _sync(self.device)
        return time.perf_counter() - self.t_start - self.seconds

    def keep(self, it: int, phase: str, q: torch.Tensor, cost=None, terms=None, final: Choice | None = None) -> None:
        """The state after iteration `it`: q (S, T, D), its cost (S,) and terms if known. `final`: the run's
        best-iterate choice, given at its last iteration."""
        rec, snap = it % self.cfg.record_stride == 0, it in self.snap_at
        if not (rec or snap):
            return
        t0 = time.perf_counter()
        if snap:
            elapsed, t0 = self.elapsed_s(), time.perf_counter()
            if cost is None:
                cost, terms = self.prob.evaluate(q)
            best = final or choose(self.prob, self.candidates, Candidate(it, q, cost, terms))
            self.snapshots[it] = Snapshot(it, best.q, best.cost, best.terms, best.feasibility["feasible"], elapsed,
                                          best.iteration)
        if rec and cost is None:
            self.pending[it] = (phase, q)
        elif rec:
            self.rows[it] = IterRecord(it, phase, cost, terms, q if self.cfg.record_trajectories else None)
        self.seconds += time.perf_counter() - t0

    def provide(self, it: int, cost: torch.Tensor, terms: dict) -> None:
        """The cost of a pending iteration, computed by the optimizer for its own use."""
        if it in self.pending:
            phase, q = self.pending.pop(it)
            self.keep(it, phase, q, cost, terms)

    def history(self) -> History:
        """Evaluate what is pending in one batch and stack the rows."""
        t0 = time.perf_counter()
        if self.pending:
            its = sorted(self.pending)
            S = self.pending[its[0]][1].shape[0]
            cost, terms = self.prob.evaluate(torch.cat([self.pending[i][1] for i in its]))  # (n*S,)
            for j, it in enumerate(its):
                phase, q = self.pending.pop(it)
                part = slice(j * S, (j + 1) * S)
                self.rows[it] = IterRecord(it, phase, cost[part], {k: v[part] for k, v in terms.items()},
                                           q if self.cfg.record_trajectories else None)
        out = History.stack(self.rows)
        self.seconds += time.perf_counter() - t0
        return out


def _iterate(prob: _Problem, x: torch.Tensor, cfg: OptimizeConfig, generator, book: _Book):
    """Run the particle then the L-BFGS iterations from free points x (S, C-2, D).

    -> (x, L-BFGS state or None, cost evaluations, particle seconds, L-BFGS seconds)."""
    S, device = x.shape[0], x.device
    state, evaluations = None, 1
    t0 = time.perf_counter()
    n_particle = min(cfg.iterations, cfg.particle_iterations)
    for it in range(1, n_particle + 1):
        x = particle_step(x, prob.particle_cost, cfg, prob.noise_W, generator)
        evaluations += 1
        if it < cfg.iterations:  # the last iteration is kept by `optimize`, with the final cost
            q_it = prob.to_q(x)
            book.candidate(it, q_it)
            book.keep(it, "particle", q_it)
    _sync(device)
    t1 = time.perf_counter()
    if cfg.iterations > n_particle:
        xf = x.reshape(S, -1)
        f, g, terms = prob.value_and_grad(xf, torch.arange(S, device=device))
        if n_particle:
            book.provide(n_particle, f, terms)  # the L-BFGS start is the last particle iterate
        state = lbfgs.init_state(xf, f, g, terms, cfg.lbfgs_history)
        state.evaluations = 1
    fused = prob.cost.compiled  # one compiled graph per iteration (`lbfgs.step_all`); eager: `lbfgs.step`
    for it in range(n_particle + 1, cfg.iterations + 1):
        if fused:
            state = lbfgs.step_moving(state, prob.value_and_grad_all, cfg, compiled.call)
        else:
            state = lbfgs.step(state, prob.value_and_grad, cfg)
        x = state.x.reshape(S, *prob.shape)
        if it < cfg.iterations:  # the trajectories only where they are kept: their cost is the state's
            q_it = prob.to_q(x) if book.wants_q(it) else None
            book.candidate(it, q_it, state.f, state.terms)
            book.keep(it, "lbfgs", q_it, state.f, state.terms)
    _sync(device)
    evaluations += 0 if state is None else state.evaluations
    return x, state, evaluations, t1 - t0, time.perf_counter() - t1


@torch.inference_mode()  # no autograd bookkeeping per op: bit-identical results, ~9 % less time on CPU
def optimize(seeds_rad: torch.Tensor, start_rad, goal_rad, field, config: OptimizeConfig = OptimizeConfig(),
             generator: torch.Generator | None = None) -> OptimizeResult:
    """Optimize every seed (under torch.inference_mode: the result's tensors are inference tensors,
    fine to read, copy and convert; clone one before updating it in place or using it in autograd).

    seeds_rad: (S, T, D) [rad]; start_rad, goal_rad: (D,) [rad]; field: anything with
    `query(points_m (..., 3)) -> (...)` [m] (VoxelSdf, PrimitiveSdf). generator: CPU torch.Generator
    for the particle noise (needed when particle iterations run). Returns trajectories (S, T, D) on
    config's device and dtype; waypoint 0 is the start.
    """
    _check_inputs(seeds_rad, start_rad, goal_rad)
    cfg = config
    if generator is None and cfg.iterations > 0 and cfg.particle_iterations > 0:
        raise PlanningError("optimize: particle iterations need an explicit torch.Generator (generator=None given)")
    device, dtype = cfg.torch_device(), cfg.torch_dtype()
    seeds = seeds_rad.detach().to(device, dtype)
    start = torch.as_tensor(start_rad).to(device, dtype)
    goal = torch.as_tensor(goal_rad).to(device, dtype)
    cost = TrajectoryCost(load_ur5e(), field, start, goal, cfg, seeds.shape[1], device, dtype)
    prob = _Problem(cost, cfg, seeds.shape[1])
    _sync(device)
    book = _Book(prob, cfg, device, time.perf_counter())
    if cfg.iterations > 0:
        book.candidate(0, seeds)
        book.keep(0, "seed", seeds)
    x, state, evaluations, t_particle, t_lbfgs = _iterate(prob, prob.from_q(seeds), cfg, generator, book)
    if state is not None:  # the last iterate's cost is the L-BFGS state's
        final_q, total, terms = prob.to_q(x), state.f, state.terms
    else:
        final_q = seeds if cfg.iterations == 0 else prob.to_q(x)
        total, terms = prob.evaluate(final_q)
    best = choose(prob, book.candidates, Candidate(cfg.iterations, final_q, total, terms))  # the best iterate per seed
    phase = "seed" if cfg.iterations == 0 else ("lbfgs" if state is not None else "particle")
    book.keep(cfg.iterations, phase, final_q, total, terms, final=best)
    history = book.history()
    elapsed = book.elapsed_s() + book.seconds
    feas = best.feasibility
    ranked = torch.where(feas["feasible"], best.cost, best.cost + torch.finfo(best.cost.dtype).max / 4)
    return OptimizeResult(best.q, best.cost, best.terms, feas, int(torch.argmin(ranked)), cfg.iterations, evaluations,
                          elapsed, t_particle, t_lbfgs, history, book.snapshots, book.seconds, best.iteration)
