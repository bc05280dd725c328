"""Batched L-BFGS: S independent problems, one two-loop recursion and one line search per seed.

`torch.optim.LBFGS` would treat the S seeds as one problem (one curvature model, one step length).
Here every tensor carries the seed axis: x, g (S, n); history s, y (m, S, n); rho (m, S). The line
search is per seed (Armijo) and spread over iterations: every iteration is exactly one batched cost +
gradient evaluation, of each seed at its own step length (see `step`).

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
    k: int = 0  # number of stored updates (ring buffer position)
    evaluations: int = 0  # batched cost + gradient evaluations (one per iteration)


def init_state(x: torch.Tensor, f: torch.Tensor, g: torch.Tensor, terms: dict, m: int) -> LbfgsState:
    S, n = x.shape
    z = x.new_zeros
    return LbfgsState(x, f, g, terms, z(m, S, n), z(m, S, n), z(m, S), z(S), torch.zeros(S, dtype=torch.bool, device=x.device),
                      x.new_ones(S))


def direction(st: LbfgsState, cfg: OptimizeConfig) -> torch.Tensor:
    """Two-loop recursion vectorized over seeds: d = -H g, (S, n)."""
    m = st.rho.shape[0]
    order = [(st.k - 1 - i) % m for i in range(min(st.k, m))]  # newest first
    q = -st.g
    alphas = []
    for i in order:
        a = st.rho[i] * (st.s_hist[i] * q).sum(-1)
        q = q - a.unsqueeze(-1) * st.y_hist[i]
        alphas.append(a)
    gmax = st.g.abs().amax(-1).clamp_min(1e-12)
    gamma = torch.where(st.gamma > 0, st.gamma, cfg.initial_step_rad / gmax)
    r = gamma.unsqueeze(-1) * q
    for i, a in zip(reversed(order), reversed(alphas)):
        b = st.rho[i] * (st.y_hist[i] * r).sum(-1)
        r = r + (a - b).unsqueeze(-1) * st.s_hist[i]
    # Not a descent direction (numerical trouble): fall back to scaled steepest descent.
    bad = (r * st.g).sum(-1) >= 0
    r = torch.where(bad.unsqueeze(-1), -cfg.initial_step_rad / gmax.unsqueeze(-1) * st.g, r)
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
    # Curvature pairs: store where accepted and s.y > 0; seeds with no step restart from steepest descent.
    s_vec, y_vec = x_new - st.x, g_new - st.g
    sy = (s_vec * y_vec).sum(-1)
    good = accepted & (sy > 1e-10 * (s_vec * s_vec).sum(-1).sqrt() * (y_vec * y_vec).sum(-1).sqrt())
    m = st.rho.shape[0]
    slot = st.k % m
    st.s_hist[slot] = torch.where(good.unsqueeze(-1), s_vec, 0.0)
    st.y_hist[slot] = torch.where(good.unsqueeze(-1), y_vec, 0.0)
    st.rho[slot] = torch.where(good, 1.0 / sy.where(good, 1.0), 0.0)
    yy = (y_vec * y_vec).sum(-1)
    st.gamma = torch.where(good, sy / yy.clamp_min(1e-30), st.gamma)
    # A seed that cannot decrease along steepest descent (no curvature yet) is converged: frozen.
    st.converged = st.converged | (reset & (st.rho == 0).all(0))
    st.rho[:, reset] = 0.0
    st.gamma = torch.where(reset, 0.0, st.gamma)
    st.k += 1
    st.x, st.f, st.g, st.terms = x_new, f_new, g_new, terms_new
    return st
