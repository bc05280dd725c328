"""The optimizer's own feasibility estimate against the checker, and the best-iterate choice."""

import numpy as np
import torch

from fmlog.check import check
from fmlog.field import PrimitiveSdf
from fmlog.optimize import OptimizeConfig, TrajectoryCost
from fmlog.optimize.best import Candidate, choose
from fmlog.optimize.feasibility import densify, segment_distance
from fmlog.optimize.optimize import _Problem
from fmlog.check import densify as check_densify
from fmlog.robot import load_ur5e
from fmlog.scene.types import Obstacle, Problem

START = torch.tensor([0.0, -1.2, 1.4, -1.77, -1.57, 0.0], dtype=torch.float64)
GOAL = torch.tensor([2.0, -1.2, 1.4, -1.77, -1.57, 0.0], dtype=torch.float64)


def _problem(obstacles, start=START, goal=GOAL):
    return Problem(env=0, seed=0, obstacles=tuple(obstacles), start_rad=tuple(start.tolist()),
                   goal_rad=tuple(goal.tolist()))


def _linear(start, goal, T=32):
    return (start + (goal - start) * torch.linspace(0, 1, T, dtype=torch.float64)[:, None])[None]


def test_segment_distance_against_dense_sampling():
    gen = np.random.default_rng(0)
    P = gen.normal(size=(100, 4, 3))
    P[:20, 3] = P[:20, 2] + (P[:20, 1] - P[:20, 0]) * 0.7  # parallel pairs
    got = segment_distance(*[torch.as_tensor(P[:, i]) for i in range(4)]).numpy()
    t = np.linspace(0, 1, 151)
    A = P[:, None, 0] + t[None, :, None] * (P[:, None, 1] - P[:, None, 0])  # (100, 151, 3)
    B = P[:, None, 2] + t[None, :, None] * (P[:, None, 3] - P[:, None, 2])
    brute = np.sqrt(((A[:, :, None] - B[:, None]) ** 2).sum(-1)).min((1, 2))
    assert np.all(got <= brute + 1e-12) and np.all(got >= brute - 2e-2)


def test_densify_is_the_checkers_interpolation():
    q = _linear(START, GOAL, 9) + 0.05 * torch.sin(torch.arange(9, dtype=torch.float64))[None, :, None]
    dense, seed = densify(torch.cat([q, q.flip(1)]))
    ref, _ = check_densify(q[0].numpy(), 0.01)
    assert torch.equal(seed[: len(ref) - 1], torch.zeros(len(ref) - 1, dtype=torch.long))
    np.testing.assert_allclose(dense[: len(ref) - 1].numpy(), ref[:-1], atol=1e-12)
    np.testing.assert_allclose(dense[-2].numpy(), ref[-1], atol=1e-12)  # each seed closes with its last waypoint


def test_estimate_agrees_with_the_checker_near_a_wall_where_spheres_overshoot():
    """A wall the capsules clear by millimetres (the spheres overshoot it by up to 2 cm) and one they
    touch: the estimate calls the first feasible and the second not, as the checker does."""
    robot = load_ur5e()
    q = START.clone()
    pts = robot.spheres(q)[:, :3].numpy()
    wall_y = float(pts[:, 1].min())
    verdicts = []
    for gap_m in (0.004, -0.004):
        # A thin wall below the lowest point of the arm's capsules (found by bisection on the checker).
        lo, hi = wall_y - 0.3, wall_y + 0.1
        for _ in range(40):
            mid = 0.5 * (lo + hi)
            wall = Obstacle("box", (2.0, 0.02, 2.0), (0.0, mid - 0.01, 0.5), name="wall")
            if check(_problem([wall], q, q), np.repeat(q.numpy()[None], 4, 0)).feasible:
                lo = mid
            else:
                hi = mid
        wall = Obstacle("box", (2.0, 0.02, 2.0), (0.0, lo - 0.01 - gap_m, 0.5), name="wall")
        traj = q.expand(1, 4, 6).clone()
        truth = check(_problem([wall], q, q), traj[0].numpy()).feasible
        cfg = OptimizeConfig(dtype="float64")
        cost = TrajectoryCost(robot, PrimitiveSdf([wall]), q, q, cfg, 4, torch.device("cpu"), torch.float64)
        own = cost.feasibility(traj)
        d_sph, _ = cost.sphere_distances(traj)
        verdicts.append((truth, bool(own["feasible"][0]), float(d_sph.min())))
    (t_free, own_free, sph_free), (t_hit, own_hit, _) = verdicts
    assert t_free and own_free and sph_free < 0  # spheres alone would have called it a collision
    assert not t_hit and not own_hit


def test_estimate_never_feasible_where_the_checker_is_not():
    """Random bent trajectories past a box and a thin plate: every seed the estimate calls feasible passes the checker."""
    robot = load_ur5e()
    obstacles = [Obstacle("box", (0.2, 0.2, 0.4), (-0.25, -0.62, 0.2), name="block"),
                 Obstacle("box", (0.02, 0.5, 0.6), (0.45, 0.25, 0.3), name="plate")]
    gen = torch.Generator().manual_seed(0)
    T = 32
    bump = torch.sin(torch.linspace(0, torch.pi, T, dtype=torch.float64))[:, None]
    q = _linear(START, GOAL, T) + bump * 0.6 * (2 * torch.rand(24, 1, 6, generator=gen, dtype=torch.float64) - 1)
    cost = TrajectoryCost(robot, PrimitiveSdf(obstacles), START, GOAL, OptimizeConfig(dtype="float64"), T,
                          torch.device("cpu"), torch.float64)
    own = cost.feasibility(q)["feasible"].numpy()
    truth = np.array([check(_problem(obstacles), t.numpy()).feasible for t in q])
    assert not np.any(own & ~truth)
    assert own.sum() >= 3 and (~truth).sum() >= 3  # both kinds occur
    assert (own == truth).mean() >= 0.8  # and the estimate is not merely pessimistic


def test_choice_returns_an_earlier_feasible_iterate_for_a_seed_that_ends_infeasible():
    block = Obstacle("box", (0.2, 0.2, 0.4), (-0.25, -0.62, 0.2), name="block")
    cfg = OptimizeConfig()
    T = 32
    start, goal = START.float(), GOAL.float()
    cost = TrajectoryCost(load_ur5e(), PrimitiveSdf([block]), start, goal, cfg, T, torch.device("cpu"), torch.float32)
    prob = _Problem(cost, cfg, T)
    straight = _linear(start, goal, T).float()  # through the block
    around = straight.clone()
    around[0, :, 1] -= 0.5 * torch.sin(torch.linspace(0, torch.pi, T))  # shoulder lifted: over the block
    both_bad = torch.cat([straight, straight])
    assert not cost.feasibility(both_bad)["feasible"].any() and bool(cost.feasibility(around)["feasible"][0])
    early = torch.cat([around, straight])
    c_last, t_last = prob.evaluate(both_bad)
    best = choose(prob, [Candidate(5, early)], Candidate(25, both_bad, c_last, t_last))
    assert best.iteration.tolist() == [5, 25]
    assert torch.equal(best.q[0], around[0]) and torch.equal(best.q[1], straight[0])
    assert best.feasibility["feasible"].tolist() == [True, False]
    torch.testing.assert_close(best.cost[0], prob.evaluate(around)[0][0])
    assert torch.equal(both_bad[0], straight[0])  # the caller's tensors are left alone
