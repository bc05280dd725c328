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
from fmlog.optimize import lbfgs
from fmlog.optimize.basis import bspline_basis, fit_free_points
from fmlog.optimize.config import OptimizeConfig
from fmlog.optimize.cost import TrajectoryCost
from fmlog.optimize.particle import noise_map, particle_step
from fmlog.optimize.result import IterRecord, OptimizeResult, Snapshot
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
        return self.fixed + self.B_free @ x

    def from_q(self, q: torch.Tensor) -> torch.Tensor:
        return self.fit @ (q - self.fixed)

    def value_and_grad(self, x_flat: torch.Tensor, _idx: torch.Tensor):
        """Free points (s, (C-2)*D) -> cost (s,), its gradient (s, (C-2)*D) and the terms (hand-derived, no autograd)."""
        ev = self.cost.evaluate(self.to_q(x_flat.reshape(-1, *self.shape)), with_grad=True)
        return ev.total, (self.B_free_t @ ev.grad_q).reshape(x_flat.shape), ev.terms

    def particle_cost(self, x: torch.Tensor) -> torch.Tensor:
        return self.cost.evaluate(self.to_q(x), self.cfg.particle_time_stride).total

    def evaluate(self, q: torch.Tensor):
        ev = self.cost.evaluate(q)
        return ev.total, ev.terms


def _sync(device: torch.device):
    if device.type == "cuda":
        torch.cuda.synchronize(device)


def optimize(seeds_rad: torch.Tensor, start_rad, goal_rad, field, config: OptimizeConfig = OptimizeConfig(),
             generator: torch.Generator | None = None) -> OptimizeResult:
    """Optimize every seed.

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
    S, T, _ = seeds.shape
    cost = TrajectoryCost(load_ur5e(), field, start, goal, cfg, T, device, dtype)
    prob = _Problem(cost, cfg, T)
    history, snapshots = [], {}
    _sync(device)
    t_start = time.perf_counter()

    bookkeeping = [0.0]

    def keep(it: int, phase: str, q: torch.Tensor, c=None, terms=None):
        rec, snap = it % cfg.record_stride == 0, it in cfg.snapshot_iterations
        if not (rec or snap):
            return
        _sync(device)
        t_keep = time.perf_counter()
        elapsed_s = t_keep - t_start - bookkeeping[0]
        if c is None or snap:
            c, terms = prob.evaluate(q)
        if rec:
            history.append(IterRecord(it, phase, c, terms, q.clone() if cfg.record_trajectories else None))
        if snap:
            snapshots[it] = Snapshot(it, q.clone(), c, terms, cost.feasibility(q)["feasible"], elapsed_s)
        _sync(device)
        bookkeeping[0] += time.perf_counter() - t_keep

    keep(0, "seed", seeds)
    x = prob.from_q(seeds)  # (S, C-1, D)
    state, evaluations, t_particle, t_lbfgs = None, 1, 0.0, 0.0
    for it in range(1, cfg.iterations + 1):
        t0 = time.perf_counter()
        if it <= cfg.particle_iterations:
            x = particle_step(x, prob.particle_cost, cfg, prob.noise_W, generator)
            evaluations += 1
            keep(it, "particle", prob.to_q(x))
            _sync(device)
            t_particle += time.perf_counter() - t0
            continue
        if state is None:
            xf = x.reshape(S, -1)
            f, g, terms = prob.value_and_grad(xf, torch.arange(S, device=device))
            state = lbfgs.init_state(xf, f, g, terms, cfg.lbfgs_history)
            state.evaluations = 1
        state = lbfgs.step(state, prob.value_and_grad, cfg)
        x = state.x.reshape(S, *prob.shape)
        keep(it, "lbfgs", prob.to_q(x), state.f, state.terms)
        _sync(device)
        t_lbfgs += time.perf_counter() - t0
    if state is not None:
        evaluations += state.evaluations
    final_q = seeds if cfg.iterations == 0 else prob.to_q(x).detach()
    total, terms = prob.evaluate(final_q)
    feas = cost.feasibility(final_q)
    _sync(device)
    elapsed = time.perf_counter() - t_start
    ok = feas["feasible"]
    ranked = torch.where(ok, total, total + torch.finfo(total.dtype).max / 4)
    return OptimizeResult(final_q, total, terms, feas, int(torch.argmin(ranked)), cfg.iterations, evaluations,
                          elapsed, t_particle, t_lbfgs, history, snapshots)
