"""Batched L-BFGS: S independent problems, one two-loop recursion and one line search per seed.

`torch.optim.LBFGS` would treat the S seeds as one problem (one curvature model, one step length).
Here every tensor carries the seed axis: x, g (S, n); history s, y (m, S, n); rho (m, S). The line
search backtracks per seed (Armijo), re-evaluating only the seeds whose step was rejected, so a
typical iteration costs one batched cost + gradient evaluation.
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
    k: int = 0  # number of stored updates (ring buffer position)
    evaluations: int = 0  # seed-evaluations / S


def init_state(x: torch.Tensor, f: torch.Tensor, g: torch.Tensor, terms: dict, m: int) -> LbfgsState:
    S, n = x.shape
    z = x.new_zeros
    return LbfgsState(x, f, g, terms, z(m, S, n), z(m, S, n), z(m, S), z(S), torch.zeros(S, dtype=torch.bool, device=x.device))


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
    """One L-BFGS iteration for every seed, with a per-seed Armijo line search in two batched evaluations.

    Every seed first tries the full step; the seeds that fail Armijo then try all the shorter steps
    shrink, shrink^2, ... (line_search_steps - 1 of them) in one batched evaluation and take the longest
    that passes (or, if none does, the lowest cost among them when it is below the current one).
    On CPU an evaluation's cost hardly depends on how many candidates it holds, so this is as cheap
    as one backtracking step and never needs more than two evaluations per iteration.
    """
    d = direction(st, cfg)
    slope = (st.g * d).sum(-1)  # (S,) < 0
    x_new, f_new, g_new = st.x.clone(), st.f.clone(), st.g.clone()
    terms_new = {k: v.clone() for k, v in st.terms.items()}
    accepted = torch.zeros(st.x.shape[0], dtype=torch.bool, device=st.x.device)

    def take(seeds: torch.Tensor, xt, ft, gt, tt, rows: torch.Tensor):
        x_new[seeds], f_new[seeds], g_new[seeds] = xt[rows], ft[rows], gt[rows]
        for k in terms_new:
            terms_new[k][seeds] = tt[k][rows]
        accepted[seeds] = True

    pending = torch.nonzero(~st.converged).flatten()
    if pending.numel():
        xt = st.x[pending] + d[pending]
        ft, gt, tt = value_and_grad(xt, pending)
        st.evaluations += 1
        ok = ft <= st.f[pending] + cfg.armijo_c1 * slope[pending]
        if cfg.line_search_steps == 1:
            ok = ok | (ft < st.f[pending])  # a single try keeps any decrease
        take(pending[ok], xt, ft, gt, tt, torch.nonzero(ok).flatten())
        pending = pending[~ok]
    if pending.numel() and cfg.line_search_steps > 1:
        n, L = pending.numel(), cfg.line_search_steps - 1
        alphas = cfg.line_search_shrink ** torch.arange(1, L + 1, dtype=st.x.dtype, device=st.x.device)  # (L,)
        xt = (st.x[pending].unsqueeze(0) + alphas.view(L, 1, 1) * d[pending].unsqueeze(0)).reshape(L * n, -1)
        ft, gt, tt = value_and_grad(xt, pending.repeat(L))
        st.evaluations += 1
        f_try = ft.view(L, n)
        ok = f_try <= st.f[pending] + cfg.armijo_c1 * alphas.view(L, 1) * slope[pending]  # (L, n)
        first_ok = torch.where(ok.any(0), ok.to(torch.int8).argmax(0), f_try.argmin(0))  # longest passing step, else the lowest
        rows = first_ok * n + torch.arange(n, device=st.x.device)
        keep = ok.any(0) | (ft[rows] < st.f[pending])
        take(pending[keep], xt, ft, gt, tt, rows[keep])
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
    reset = ~accepted & ~st.converged
    st.converged = st.converged | (reset & (st.rho == 0).all(0))
    st.rho[:, reset] = 0.0
    st.gamma = torch.where(reset, 0.0, st.gamma)
    st.k += 1
    st.x, st.f, st.g, st.terms = x_new, f_new, g_new, terms_new
    return st
