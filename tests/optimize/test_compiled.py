"""The compiled cost (`OptimizeConfig.compile`) against the eager one, and its eager fallback."""

import time
import warnings

import pytest
import torch

from fmlog.field import PrimitiveSdf, from_primitives_grid
from fmlog.optimize import OptimizeConfig, TrajectoryCost, compiled, optimize
from fmlog.optimize.basis import along_time
from fmlog.optimize.feasibility import capsule_geometry
from fmlog.optimize.sphere_fk import LinkPoints
from fmlog.robot import load_ur5e
from fmlog.robot.kinematics import frames_3x4
from fmlog.scene.types import Obstacle

START = torch.tensor([0.0, -1.2, 1.4, -1.77, -1.57, 0.0])
GOAL = torch.tensor([2.0, -1.2, 1.4, -1.77, -1.57, 0.0])
FIELD = PrimitiveSdf([Obstacle("box", (2.0, 2.0, 0.1), (0.0, 0.0, -0.05), name="table"),
                      Obstacle("box", (0.2, 0.2, 0.4), (-0.25, -0.62, 0.2), name="block")])


def _seeds(S, T, seed=0):
    gen = torch.Generator().manual_seed(seed)
    q = START + (GOAL - START) * torch.linspace(0, 1, T)[:, None] + 0.05 * torch.randn(S, T, 6, generator=gen)
    q[:, 0] = START
    return q


def test_along_time_is_the_broadcast_product():
    gen = torch.Generator().manual_seed(1)
    M, q = torch.randn(7, 11, generator=gen, dtype=torch.float64), torch.randn(3, 11, 6, generator=gen, dtype=torch.float64)
    out = along_time(M, q)
    assert out.shape == (3, 7, 6) and out.is_contiguous()
    torch.testing.assert_close(out, M @ q, rtol=0, atol=1e-12)


def test_link_points_equal_each_frame_times_its_point():
    """The one-matmul mapping against frame @ point, point by point (float64)."""
    geo = capsule_geometry(load_ur5e(), torch.device("cpu"), torch.float64)
    q = _seeds(2, 5).double().reshape(-1, 6)
    F = frames_3x4(q)  # (M, 7, 3, 4)
    pts = LinkPoints(geo.sphere_link, geo.sphere_centre).in_base(F)
    Fl = F[:, geo.sphere_link]
    ref = (Fl[..., :3] @ geo.sphere_centre.unsqueeze(-1)).squeeze(-1) + Fl[..., 3]
    torch.testing.assert_close(pts, ref, rtol=0, atol=1e-12)


def test_compiled_cost_agrees_with_eager():
    """Values, terms and gradients of the compiled cost, and the feasibility estimate's clearances, equal the
    eager ones within float32 tolerance, on a voxel field (the planner's) with the seed count changing
    between calls (the dynamic seed axis)."""
    if compiled.compiler_problem():
        pytest.skip(compiled.compiler_problem())
    field = VOXEL
    T = 32
    eager = TrajectoryCost(load_ur5e(), field, START, GOAL, OptimizeConfig(), T, torch.device("cpu"), torch.float32)
    comp = TrajectoryCost(load_ur5e(), field, START, GOAL, OptimizeConfig(compile=True), T, torch.device("cpu"),
                          torch.float32)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # a fallback to eager would make this test vacuous
        for S in (4, 3):
            q = _seeds(S, T, seed=S)
            a, b = eager.evaluate(q, with_grad=True), comp.evaluate(q, with_grad=True)
            scale = a.total.abs().max()
            torch.testing.assert_close(b.total, a.total, rtol=1e-4, atol=1e-5 * float(scale))
            for k in a.terms:
                torch.testing.assert_close(b.terms[k], a.terms[k], rtol=1e-4, atol=1e-5 * float(scale))
            torch.testing.assert_close(b.grad_q, a.grad_q, rtol=1e-3, atol=1e-4 * float(a.grad_q.abs().max()))
            fa, fb = eager.feasibility(q), comp.feasibility(q)  # the estimate's compiled whole-segment bounds
            for k in ("min_distance_m", "min_self_distance_m"):
                torch.testing.assert_close(fb[k], fa[k], rtol=0, atol=1e-5)
    print(f"compile warm-up and 2 calls: {time.perf_counter() - t0:.1f} s")


VOXEL = from_primitives_grid(FIELD.obstacles, (-1.0, -1.0, -0.1), 0.05, (40, 40, 24))


def test_without_a_compiler_the_cost_runs_eager_and_says_why(monkeypatch):
    monkeypatch.setattr(compiled, "_STATE", {"fns": {}, "broken": {}, "machine": ()})
    monkeypatch.setattr(compiled, "compiler_problem", lambda: "no C++ compiler found (test)")
    q = _seeds(3, 16)
    cfg = OptimizeConfig(iterations=3)
    eager = optimize(q, START, GOAL, VOXEL, cfg, torch.Generator().manual_seed(0))
    with pytest.warns(RuntimeWarning, match="optimizer runs eager .no C.. compiler found"):
        res = optimize(q, START, GOAL, VOXEL, OptimizeConfig(iterations=3, compile=True), torch.Generator().manual_seed(0))
    assert torch.equal(res.trajectories_rad, eager.trajectories_rad)


def test_the_true_primitives_are_never_compiled():
    """Their tensors change shape with every problem's obstacle counts: a compiled cost would recompile per
    problem, so a cost on them runs eager even with compile set (bit-identical to compile unset)."""
    cost = TrajectoryCost(load_ur5e(), FIELD, START, GOAL, OptimizeConfig(compile=True), 16, torch.device("cpu"),
                          torch.float32)
    assert not cost.compiled
    assert TrajectoryCost(load_ur5e(), VOXEL, START, GOAL, OptimizeConfig(compile=True), 16, torch.device("cpu"),
                          torch.float32).compiled
    q = _seeds(3, 16)
    res = optimize(q, START, GOAL, FIELD, OptimizeConfig(iterations=3, compile=True), torch.Generator().manual_seed(0))
    ref = optimize(q, START, GOAL, FIELD, OptimizeConfig(iterations=3), torch.Generator().manual_seed(0))
    assert torch.equal(res.trajectories_rad, ref.trajectories_rad)


def test_a_function_that_cannot_compile_runs_eager_and_an_error_of_its_own_still_raises(monkeypatch):
    monkeypatch.setattr(compiled, "_STATE", {"fns": {}, "broken": {}, "machine": None})

    def refuses(*a, **k):
        raise RuntimeError("inductor: no kernel for this (test)")

    monkeypatch.setattr(compiled, "_compiled", lambda eager: refuses)
    x = torch.ones(3, 2)
    with pytest.warns(RuntimeWarning, match="no kernel for this"):
        assert torch.equal(compiled.call(lambda t: 2 * t, x, batch=x), 2 * x)

    def own_error(t):
        raise ValueError("bad input (test)")

    with pytest.raises(ValueError, match="bad input"):
        compiled.call(own_error, x, batch=x)


def _lbfgs_start(compile_: bool, S=4, T=32):
    from fmlog.optimize import lbfgs
    from fmlog.optimize.optimize import _Problem

    cfg = OptimizeConfig(compile=compile_)
    cost = TrajectoryCost(load_ur5e(), VOXEL, START, GOAL, cfg, T, torch.device("cpu"), torch.float32)
    prob = _Problem(cost, cfg, T)
    x = prob.from_q(_seeds(S, T, seed=7)).reshape(S, -1)
    f, g, terms = prob.value_and_grad(x, torch.arange(S))
    st = lbfgs.init_state(x, f, g, terms, cfg.lbfgs_history)
    st.converged[1] = True  # a frozen seed: `step` leaves it out, `step_all` evaluates and discards it
    return prob, st, cfg


def _same_state(a, b, rtol, atol):
    """Equal within rtol and atol times the field's own scale (y = g' - g cancels: its error is g's)."""
    scale = {"y_hist": a.g.abs().max(), "rho": a.rho.abs().max(), "gamma": a.gamma.abs().max()}
    for name in ("x", "f", "g", "s_hist", "y_hist", "rho", "gamma", "alpha"):
        ref = getattr(a, name)
        tol = atol * float(max(scale.get(name, ref.abs().max()), 1.0))
        torch.testing.assert_close(getattr(b, name), ref, rtol=rtol, atol=tol, msg=name)
    assert torch.equal(a.converged, b.converged) and a.k == b.k and a.evaluations == b.evaluations


def test_fixed_shape_lbfgs_step_is_the_step():
    """`lbfgs.step_all` (every seed evaluated, the frozen one discarded; all m pairs visited) walks the same
    states as `lbfgs.step` over 8 iterations, eager (to float round-off: the cost's products see 4 seeds
    instead of 3, and the differences grow from 1e-7 rad as the iterations go on)."""
    from fmlog.optimize import lbfgs

    prob, a, cfg = _lbfgs_start(False)
    _, b, _ = _lbfgs_start(False)
    x_frozen = a.x[1].clone()
    _, c, _ = _lbfgs_start(False)
    eager = lambda fn, *args, batch, seed_axes: fn(*args)  # noqa: E731 - compiled.call's signature, eager
    for _ in range(8):
        a = lbfgs.step(a, prob.value_and_grad, cfg)
        b = lbfgs.apply_step_all(b, lbfgs.step_all(b.x, b.f, b.g, b.terms, b.s_hist, b.y_hist, b.rho, b.gamma,
                                                   b.converged, b.alpha, prob.value_and_grad_all, cfg))
        c = lbfgs.step_moving(c, prob.value_and_grad_all, cfg, eager)  # the frozen seed left out
    _same_state(a, b, rtol=1e-3, atol=1e-3)
    _same_state(a, c, rtol=1e-3, atol=1e-3)
    assert torch.equal(b.x[1], x_frozen) and torch.equal(c.x[1], x_frozen)
    assert (a.f[[0, 2, 3]] < 0.1 * _lbfgs_start(False)[1].f[[0, 2, 3]]).all()
    a.converged[:], c.converged[:] = True, True  # every seed frozen: no evaluation, the same memories
    a, c = lbfgs.step(a, prob.value_and_grad, cfg), lbfgs.step_moving(c, prob.value_and_grad_all, cfg, eager)
    _same_state(a, c, rtol=1e-3, atol=1e-3)


def test_compiled_lbfgs_step_agrees_with_eager():
    """One compiled graph per L-BFGS iteration (`OptimizeConfig.compile`) against the eager step, 3 iterations."""
    if compiled.compiler_problem():
        pytest.skip(compiled.compiler_problem())
    from fmlog.optimize import lbfgs

    prob, a, cfg = _lbfgs_start(False)
    prob_c, b, cfg_c = _lbfgs_start(True)
    t0 = time.perf_counter()
    with warnings.catch_warnings():
        warnings.simplefilter("error", RuntimeWarning)  # a fallback to eager would make this test vacuous
        for _ in range(3):
            a = lbfgs.step(a, prob.value_and_grad, cfg)
            b = lbfgs.step_moving(b, prob_c.value_and_grad_all, cfg_c, compiled.call)
    _same_state(a, b, rtol=1e-3, atol=1e-4)
    print(f"compile warm-up and 3 steps: {time.perf_counter() - t0:.1f} s")
