"""Batched L-BFGS: S independent problems, one two-loop recursion and one line search per seed.

`torch.optim.LBFGS` would treat the S seeds as one problem (one curvature model, one step length).
Here every tensor carries the seed axis: x, g (S, n); history s, y (m, S, n); rho (m, S). The line
search is per seed (Armijo) and spread over iterations: every iteration is exactly one batched cost +
gradient evaluation, of each seed at its own step length (see `step`).

The curvature memory is a shift register, newest pair first; an empty or rejected pair has rho 0 and
s = y = 0, so it adds exact zeros to the recursion. `step` (eager) evaluates only the seeds still
moving. `step_all` is the same iteration on fixed shapes (every seed evaluated, the frozen ones' results
discarded, all m pairs visited), for `OptimizeConfig.compile`: torch.compile fuses the recursion, the cost
and the memory update into one graph, so an iteration costs one compiled call instead of ~80 small ops.

Why not `torch.optim.LBFGS`: it would treat the S seeds as one problem, so one seed near an obstacle
shortens every seed's step, and its strong-Wolfe search costs extra evaluations; and why not a
backtracking search within the iteration: on CPU a second evaluation of even a few seeds costs most
of a full one (`benchmarks/bench_optimize.py` prints both comparisons).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import torch

from fmlog.optimize.config import OptimizeConfig

# f(x) for a subset of seeds: x (s, n), seed indices (s,) -> cost (s,), gradient (s, n), terms.
ValueAndGrad = Callable[[torch.Tensor, torch.Tensor], tuple[torch.Tensor, torch.Tensor, dict]]


@dataclass
class LbfgsState:
    x: torch.Tensor  # (S, n)
    f: torch.Tensor  # (S,)
    g: torch.Tensor  # (S, n)
    terms: dict  # name -> (S,)
    s_hist: torch.Tensor  # (m, S, n)
    y_hist: torch.Tensor  # (m, S, n)
    rho: torch.Tensor  # (m, S); 0 marks an empty or rejected pair
    gamma: torch.Tensor  # (S,) initial inverse-Hessian scale; 0 = no curvature yet
    converged: torch.Tensor | None = None  # (S,) bool: no decrease even by steepest descent; frozen
    alpha: torch.Tensor | None = None  # (S,) step length the next iteration tries (adaptive line search)
    k: int = 0  # number of updates so far (pairs stored: min(k, m), newest at index 0)
    evaluations: int = 0  # batched cost + gradient evaluations (one per iteration)


def init_state(x: torch.Tensor, f: torch.Tensor, g: torch.Tensor, terms: dict, m: int) -> LbfgsState:
    S, n = x.shape
    z = x.new_zeros
    return LbfgsState(x, f, g, terms, z(m, S, n), z(m, S, n), z(m, S), z(S), torch.zeros(S, dtype=torch.bool, device=x.device),
                      x.new_ones(S))


def direction(st: LbfgsState, cfg: OptimizeConfig) -> torch.Tensor:
    """Two-loop recursion vectorized over seeds: d = -H g, (S, n)."""
    return _direction(st.g, st.s_hist, st.y_hist, st.rho, st.gamma, min(st.k, st.rho.shape[0]), cfg)


def _direction(g, s_hist, y_hist, rho, gamma, pairs: int, cfg: OptimizeConfig) -> torch.Tensor:
    """The two-loop recursion over the newest `pairs` stored pairs (all m in `step_all`: the empty ones add 0)."""
    q = -g
    alphas = []
    for i in range(pairs):  # newest first
        a = rho[i] * (s_hist[i] * q).sum(-1)
        q = q - a.unsqueeze(-1) * y_hist[i]
        alphas.append(a)
    gmax = g.abs().amax(-1).clamp_min(1e-12)
    gamma = torch.where(gamma > 0, gamma, cfg.initial_step_rad / gmax)
    r = gamma.unsqueeze(-1) * q
    for i in reversed(range(pairs)):
        b = rho[i] * (y_hist[i] * r).sum(-1)
        r = r + (alphas[i] - b).unsqueeze(-1) * s_hist[i]
    # Not a descent direction (numerical trouble): fall back to scaled steepest descent.
    bad = (r * g).sum(-1) >= 0
    r = torch.where(bad.unsqueeze(-1), -cfg.initial_step_rad / gmax.unsqueeze(-1) * g, r)
    step_max = r.abs().amax(-1, keepdim=True).clamp_min(1e-12)
    return r * (cfg.max_step_rad / step_max).clamp_max(1.0)


def step(st: LbfgsState, value_and_grad: ValueAndGrad, cfg: OptimizeConfig) -> LbfgsState:
    """One L-BFGS iteration for every seed in one batched evaluation: backtracking spread over iterations.

    Each seed tries its own step length alpha (1 at first) along the L-BFGS direction. If Armijo holds
    the step is taken and the next alpha grows by 1/shrink (at most 1); if not, the seed stays put and
    its next alpha shrinks by `line_search_shrink`. After `line_search_steps` rejected lengths in a row
    its curvature memory is dropped (steepest descent, alpha 1); a seed that fails that way with no
    memory is converged and frozen, and frozen seeds are no longer evaluated.
    """
    d = direction(st, cfg)
    slope = (st.g * d).sum(-1)  # (S,) < 0
    S = st.x.shape[0]
    x_new, f_new, g_new = st.x.clone(), st.f.clone(), st.g.clone()
    terms_new = {k: v.clone() for k, v in st.terms.items()}
    accepted = torch.zeros(S, dtype=torch.bool, device=st.x.device)
    pending = torch.nonzero(~st.converged).flatten()
    alpha_min = cfg.line_search_shrink ** (cfg.line_search_steps - 1)
    if pending.numel():
        a = st.alpha[pending]
        xt = st.x[pending] + a.unsqueeze(-1) * d[pending]
        ft, gt, tt = value_and_grad(xt, pending)
        st.evaluations += 1
        ok = ft <= st.f[pending] + cfg.armijo_c1 * a * slope[pending]
        ok = ok | ((a <= alpha_min * 1.0001) & (ft < st.f[pending]))  # at the shortest step any decrease is kept
        idx = pending[ok]
        x_new[idx], f_new[idx], g_new[idx] = xt[ok], ft[ok], gt[ok]
        for k in terms_new:
            terms_new[k][idx] = tt[k][ok]
        accepted[idx] = True
        st.alpha[pending] = torch.where(ok, (a / cfg.line_search_shrink).clamp_max(1.0), a * cfg.line_search_shrink)
    exhausted = ~accepted & ~st.converged & (st.alpha < alpha_min * 0.9999)
    st.alpha = torch.where(exhausted, 1.0, st.alpha)
    return _update_memory(st, x_new, f_new, g_new, terms_new, accepted, exhausted)


def _update_memory(st: LbfgsState, x_new, f_new, g_new, terms_new, accepted, reset) -> LbfgsState:
    """Store the new curvature pairs; `reset` seeds drop their memory (frozen if they had none)."""
    st.s_hist, st.y_hist, st.rho, st.gamma, st.converged = _memory(st.x, st.g, x_new, g_new, st.s_hist, st.y_hist,
                                                                   st.rho, st.gamma, st.converged, accepted, reset)
    st.k += 1
    st.x, st.f, st.g, st.terms = x_new, f_new, g_new, terms_new
    return st


def _memory(x, g, x_new, g_new, s_hist, y_hist, rho, gamma, converged, accepted, reset):
    """The memory after a step: (s_hist, y_hist, rho, gamma, converged), the new pair in front."""
    # Curvature pairs: store where accepted and s.y > 0; seeds with no step restart from steepest descent.
    s_vec, y_vec = x_new - x, g_new - g
    sy = (s_vec * y_vec).sum(-1)
    good = accepted & (sy > 1e-10 * (s_vec * s_vec).sum(-1).sqrt() * (y_vec * y_vec).sum(-1).sqrt())
    s_hist = torch.cat([torch.where(good.unsqueeze(-1), s_vec, 0.0).unsqueeze(0), s_hist[:-1]])
    y_hist = torch.cat([torch.where(good.unsqueeze(-1), y_vec, 0.0).unsqueeze(0), y_hist[:-1]])
    rho = torch.cat([torch.where(good, 1.0 / sy.where(good, 1.0), 0.0).unsqueeze(0), rho[:-1]])
    yy = (y_vec * y_vec).sum(-1)
    gamma = torch.where(good, sy / yy.clamp_min(1e-30), gamma)
    # A seed that cannot decrease along steepest descent (no curvature yet) is converged: frozen.
    converged = converged | (reset & (rho == 0).all(0))
    rho = torch.where(reset.unsqueeze(0), 0.0, rho)
    gamma = torch.where(reset, 0.0, gamma)
    return s_hist, y_hist, rho, gamma, converged


def step_all(x, f, g, terms: dict, s_hist, y_hist, rho, gamma, converged, alpha, value_and_grad, cfg: OptimizeConfig):
    """`step` on fixed shapes, as plain tensors in and out (what `OptimizeConfig.compile` compiles whole).

    Every seed is evaluated, in one call of value_and_grad(x (S, n)) -> (cost (S,), gradient (S, n), terms);
    a frozen seed's result is discarded, so each seed's state is the one `step` gives it. Returns
    (x, f, g, terms, s_hist, y_hist, rho, gamma, converged, alpha)."""
    d = _direction(g, s_hist, y_hist, rho, gamma, rho.shape[0], cfg)
    slope = (g * d).sum(-1)  # (S,) < 0
    xt = x + alpha.unsqueeze(-1) * d
    ft, gt, tt = value_and_grad(xt)
    alpha_min = cfg.line_search_shrink ** (cfg.line_search_steps - 1)
    ok = ft <= f + cfg.armijo_c1 * alpha * slope
    ok = (ok | ((alpha <= alpha_min * 1.0001) & (ft < f))) & ~converged  # at the shortest step any decrease is kept
    x_new, g_new = torch.where(ok.unsqueeze(-1), xt, x), torch.where(ok.unsqueeze(-1), gt, g)
    f_new = torch.where(ok, ft, f)
    terms_new = {k: torch.where(ok, tt[k], v) for k, v in terms.items()}
    alpha = torch.where(converged, alpha, torch.where(ok, (alpha / cfg.line_search_shrink).clamp_max(1.0),
                                                      alpha * cfg.line_search_shrink))
    exhausted = ~ok & ~converged & (alpha < alpha_min * 0.9999)
    alpha = torch.where(exhausted, 1.0, alpha)
    s_hist, y_hist, rho, gamma, converged = _memory(x, g, x_new, g_new, s_hist, y_hist, rho, gamma, converged, ok,
                                                    exhausted)
    return x_new, f_new, g_new, terms_new, s_hist, y_hist, rho, gamma, converged, alpha


def step_moving(st: LbfgsState, value_and_grad_all, cfg: OptimizeConfig, call) -> LbfgsState:
    """One `step_all` iteration of the seeds still moving, through call(step_all, *args, batch=, seed_axes=)
    (`compiled.call`); the frozen seeds are left out, as `step` leaves them out (at 100 iterations most seeds
    of a plan are frozen, and evaluating them anyway made `fmlog eval`'s optimizer ~10 % slower)."""
    moving = torch.nonzero(~st.converged).flatten()
    if moving.numel() == st.x.shape[0]:
        return apply_step_all(st, call(step_all, st.x, st.f, st.g, st.terms, st.s_hist, st.y_hist, st.rho, st.gamma,
                                       st.converged, st.alpha, value_and_grad_all, cfg, batch=st.x,
                                       seed_axes=seed_axes(st)))
    sub = LbfgsState(st.x[moving], st.f[moving], st.g[moving], {k: v[moving] for k, v in st.terms.items()},
                     st.s_hist[:, moving], st.y_hist[:, moving], st.rho[:, moving], st.gamma[moving],
                     st.converged[moving], st.alpha[moving])
    # Every memory shifts by an empty pair, as `step` shifts a frozen seed's; the moving seeds' rows are
    # overwritten by their step below.
    st.s_hist, st.y_hist, st.rho = (torch.cat([torch.zeros_like(h[:1]), h[:-1]]) for h in (st.s_hist, st.y_hist, st.rho))
    st.k += 1
    if moving.numel() == 0:
        return st
    out = call(step_all, sub.x, sub.f, sub.g, sub.terms, sub.s_hist, sub.y_hist, sub.rho, sub.gamma, sub.converged,
               sub.alpha, value_and_grad_all, cfg, batch=sub.x, seed_axes=seed_axes(sub))
    x, f, g, terms, s_hist, y_hist, rho, gamma, converged, alpha = out
    st.x, st.f, st.g = st.x.index_copy(0, moving, x), st.f.index_copy(0, moving, f), st.g.index_copy(0, moving, g)
    st.terms = {k: v.index_copy(0, moving, terms[k]) for k, v in st.terms.items()}
    st.s_hist, st.y_hist = st.s_hist.index_copy(1, moving, s_hist), st.y_hist.index_copy(1, moving, y_hist)
    st.rho = st.rho.index_copy(1, moving, rho)
    st.gamma, st.alpha = st.gamma.index_copy(0, moving, gamma), st.alpha.index_copy(0, moving, alpha)
    st.converged = st.converged.index_copy(0, moving, converged)
    st.evaluations += 1
    return st


def seed_axes(st: LbfgsState) -> tuple:
    """(tensor, axis) of every argument of `step_all` but x that carries the seed axis."""
    return ((st.f, 0), (st.g, 0), *((v, 0) for v in st.terms.values()), (st.s_hist, 1), (st.y_hist, 1), (st.rho, 1),
            (st.gamma, 0), (st.converged, 0), (st.alpha, 0))


def apply_step_all(st: LbfgsState, out: tuple) -> LbfgsState:
    """An `LbfgsState` advanced by the result of `step_all`."""
    moving = bool((~st.converged).any())
    st.x, st.f, st.g, st.terms, st.s_hist, st.y_hist, st.rho, st.gamma, st.converged, st.alpha = out
    st.k += 1
    st.evaluations += int(moving)
    return st
