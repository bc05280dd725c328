import fcl
import numpy as np
import pytest
import torch

from fmlog.errors import ConfigError, PlanningError
from fmlog.field import PrimitiveSdf
from fmlog.optimize import OptimizeConfig, TrajectoryCost, optimize
from fmlog.robot import load_ur5e
from fmlog.scene.types import Obstacle

START = torch.tensor([0.0, -1.2, 1.4, -1.77, -1.57, 0.0])
GOAL = torch.tensor([2.0, -1.2, 1.4, -1.77, -1.57, 0.0])
TABLE = Obstacle("box", (2.0, 2.0, 0.1), (0.0, 0.0, -0.05), name="table")
BLOCK = Obstacle("box", (0.2, 0.2, 0.4), (-0.25, -0.62, 0.2), name="block")  # on the straight line
FIELD = PrimitiveSdf([TABLE, BLOCK])


def linear(S=1, T=128):
    return (START + (GOAL - START) * torch.linspace(0, 1, T)[:, None]).expand(S, T, 6).clone()


@pytest.mark.parametrize("stride,swept,self_every", [(1, True, 1), (2, True, 2), (3, False, 1)])
def test_cost_gradient_matches_finite_differences(stride, swept, self_every):
    """The hand-derived gradient of every term against finite differences (float64, T = 9)."""
    cfg = OptimizeConfig(dtype="float64", collision_time_stride=stride, swept_collision=swept,
                         self_collision_every=self_every)
    cost = TrajectoryCost(load_ur5e(), FIELD, START, GOAL, cfg, 9, torch.device("cpu"), torch.float64)
    gen = torch.Generator().manual_seed(3)
    q = (linear(1, 9).double() + 0.05 * torch.randn(1, 9, 6, generator=gen, dtype=torch.float64)).requires_grad_(True)
    q.data[:, -1] += 0.3  # goal term active
    q.data[:, 4:7, 2] = 2.9  # elbow folded: the forearm near the upper arm and base (self-collision)
    q.data[:, 6, 0] = 6.3  # beyond the position limit (and fast: derivative limits)
    terms = cost.total(q)[1]
    assert all(terms[k].min() > 0 for k in ("goal", "collision", "self_collision", "limits")), terms
    assert torch.autograd.gradcheck(lambda x: cost.total(x)[0], (q,), eps=1e-6, atol=1e-3, rtol=1e-4)


def _fcl_capsules(robot, q):
    T = robot.link_poses(q)
    out = []
    for c in robot.capsules:
        if c.link not in robot.obstacle_links:
            continue
        p0, p1 = np.asarray(c.p0_m), np.asarray(c.p1_m)
        axis = p1 - p0
        L = np.linalg.norm(axis)
        z = axis / L if L > 1e-9 else np.array([0, 0, 1.0])
        x = np.cross(z, [1.0, 0, 0]) if abs(z[0]) < 0.9 else np.cross(z, [0, 1.0, 0])
        x /= np.linalg.norm(x)
        R = T[c.link, :3, :3] @ np.column_stack([x, np.cross(z, x), z])
        t = T[c.link, :3, :3] @ ((p0 + p1) / 2) + T[c.link, :3, 3]
        out.append((c, fcl.CollisionObject(fcl.Capsule(c.radius_m, L), fcl.Transform(R, t))))
    return out


def test_collision_cost_sign_agrees_with_fcl_capsules():
    """Capsules penetrating the block (fcl) <=> a sphere penetrates (the spheres cover the capsules)."""
    robot = load_ur5e()
    cfg = OptimizeConfig(activation_distance_m=0.02)
    field = PrimitiveSdf([BLOCK])
    cost = TrajectoryCost(robot, field, START, GOAL, cfg, 4, torch.device("cpu"), torch.float64)
    Tb = BLOCK.T_base_obstacle()
    box = fcl.CollisionObject(fcl.Box(*BLOCK.size_m), fcl.Transform(Tb[:3, :3], Tb[:3, 3]))
    agree, hits = 0, 0
    for s in np.linspace(0.0, 1.0, 21):
        q = (START + s * (GOAL - START)).double()
        d_fcl = min(fcl.distance(o, box, fcl.DistanceRequest(), fcl.DistanceResult()) for _, o in _fcl_capsules(robot, q.numpy()))
        penetrating = any(
            fcl.collide(o, box, fcl.CollisionRequest(), fcl.CollisionResult()) for _, o in _fcl_capsules(robot, q.numpy()))
        coll = cost.terms(q.expand(1, 4, 6))["collision"].item()
        d_sph = cost.sphere_distances(q.view(1, 1, 6))[0].min().item()
        hits += penetrating
        if penetrating:
            assert d_sph < 0 and coll > 0  # spheres cover capsules: no missed contact
        elif d_fcl > cfg.activation_distance_m + 0.02:  # beyond activation + sphere overshoot
            assert coll == 0.0 and d_sph > 0
        agree += 1
    assert hits >= 3 and agree == 21


def test_solves_box_between_start_and_goal_from_linear_seed():
    res0 = optimize(linear(), START, GOAL, FIELD, OptimizeConfig(iterations=0))
    assert not res0.feasibility["collision_free"][0] and res0.terms["collision"][0] > 0
    res = optimize(linear(), START, GOAL, FIELD, OptimizeConfig(iterations=40), torch.Generator().manual_seed(0))
    assert bool(res.feasible[0])
    q = res.trajectories_rad[0]
    assert torch.equal(q[0], START)
    assert (q[-1] - GOAL).abs().max() <= 0.01
    assert res.feasibility["min_distance_m"][0] > 0


def test_budget_zero_returns_the_seeds():
    seeds = linear(3) + 0.01
    seeds[:, 0] = START
    res = optimize(seeds, START, GOAL, FIELD, OptimizeConfig(iterations=0))
    assert torch.equal(res.trajectories_rad, seeds) and res.cost.shape == (3,)


def test_deterministic_and_snapshots_equal_shorter_budgets():
    seeds = linear(2)
    cfg = OptimizeConfig(iterations=8, snapshot_iterations=(2, 5), particle_iterations=3)
    a = optimize(seeds, START, GOAL, FIELD, cfg, torch.Generator().manual_seed(7))
    b = optimize(seeds, START, GOAL, FIELD, cfg, torch.Generator().manual_seed(7))
    assert torch.equal(a.trajectories_rad, b.trajectories_rad) and torch.equal(a.cost, b.cost)
    for budget in (2, 5):
        short = optimize(seeds, START, GOAL, FIELD, OptimizeConfig(iterations=budget, particle_iterations=3),
                         torch.Generator().manual_seed(7))
        snap = a.snapshots[budget]
        assert torch.equal(snap.trajectories_rad, short.trajectories_rad)
        assert torch.equal(snap.cost, short.cost) and torch.equal(snap.feasible, short.feasible)
    # Identical seeds are spread by the particle noise.
    assert not torch.equal(a.snapshots[2].trajectories_rad[0], a.snapshots[2].trajectories_rad[1])
    assert [r.iteration for r in a.history] == list(range(9))


def test_history_costs_are_the_costs_of_the_kept_trajectories_and_change_nothing():
    """Reused and batch-evaluated history costs equal a fresh evaluation of each kept q; bookkeeping leaves
    the result bit-identical to a bare run."""
    seeds = linear(3) + 0.02 * torch.sin(torch.linspace(0, torch.pi, 128))[:, None]
    seeds[:, 0] = START
    kept = OptimizeConfig(iterations=9, particle_iterations=3, record_trajectories=True, snapshot_iterations=(3, 6, 9))
    bare = OptimizeConfig(iterations=9, particle_iterations=3, snapshot_iterations=(), record_stride=10**6)
    a = optimize(seeds, START, GOAL, FIELD, kept, torch.Generator().manual_seed(1))
    b = optimize(seeds, START, GOAL, FIELD, bare, torch.Generator().manual_seed(1))
    assert torch.equal(a.trajectories_rad, b.trajectories_rad) and torch.equal(a.cost, b.cost)
    assert a.history.phases == ["seed"] + ["particle"] * 3 + ["lbfgs"] * 6 and len(b.history) == 1
    cost = TrajectoryCost(load_ur5e(), FIELD, START, GOAL, kept, 128, torch.device("cpu"), torch.float32)
    for h in a.history:
        ev = cost.evaluate(h.q)
        assert torch.allclose(h.cost, ev.total, rtol=1e-5, atol=1e-7), h.iteration
        assert all(torch.allclose(h.terms[k], ev.terms[k], rtol=1e-5, atol=1e-7) for k in ev.terms)
    assert a.history.cost.shape == (10, 3) and a.history.q.shape == (10, 3, 128, 6)
    assert torch.equal(a.snapshots[9].cost, a.cost) and torch.equal(a.snapshots[9].trajectories_rad, a.trajectories_rad)
    assert 0 < a.snapshots[3].elapsed_s <= a.snapshots[6].elapsed_s <= a.time_s


def test_lbfgs_never_raises_a_seeds_cost_and_evaluates_once_per_iteration():
    """Per-seed line search: each seed's cost is non-increasing over L-BFGS; one batched evaluation per iteration."""
    bump = torch.sin(torch.linspace(0, torch.pi, 64))[:, None]
    offsets = 0.5 * (2 * torch.rand(4, 1, 6, generator=torch.Generator().manual_seed(2)) - 1)
    seeds = linear(4, 64) + bump * offsets  # seeds bent differently: they need different step lengths
    res = optimize(seeds, START, GOAL, FIELD, OptimizeConfig(iterations=30, particle_iterations=0))
    costs = torch.stack([r.cost for r in res.history[1:]])  # (30, S), the L-BFGS iterates
    assert bool((costs[1:] <= costs[:-1]).all())
    high = costs[0] > 1.0  # seeds that start in collision or beyond limits
    assert int(high.sum()) >= 2 and bool((costs[-1][high] < 1e-2 * costs[0][high]).all())
    assert res.evaluations <= 1 + 1 + 30  # the seeds, the L-BFGS start, one per iteration (fewer once seeds converge)


def test_errors_name_the_field():
    with pytest.raises(ConfigError, match="particles"):
        OptimizeConfig(particles=0)
    with pytest.raises(PlanningError, match="seeds_rad"):
        optimize(torch.zeros(4, 6), START, GOAL, FIELD, OptimizeConfig())
    with pytest.raises(PlanningError, match="Generator"):
        optimize(linear(), START, GOAL, FIELD, OptimizeConfig(iterations=3))


@pytest.mark.cuda
@pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device")
def test_runs_on_cuda():
    res = optimize(linear(2).cuda(), START, GOAL, FIELD, OptimizeConfig(iterations=30, device="cuda"),
                   torch.Generator().manual_seed(0))
    assert res.trajectories_rad.device.type == "cuda" and bool(res.feasible.any())


def test_optimized_trajectories_end_exactly_at_the_goal_and_start_at_the_start():
    seeds = linear(3) + 0.2  # a seed that ends away from the goal is projected onto it
    res = optimize(seeds, START, GOAL, FIELD, OptimizeConfig(iterations=4), torch.Generator().manual_seed(0))
    assert torch.equal(res.trajectories_rad[:, 0], START.expand(3, 6))
    torch.testing.assert_close(res.trajectories_rad[:, -1], GOAL.expand(3, 6), rtol=0, atol=1e-6)


def test_swept_collision_sees_a_thin_plate_between_two_waypoints():
    robot = load_ur5e()
    q0 = torch.tensor([0.0, -1.0, 1.0, -1.57, -1.57, 0.0])
    q1 = q0.clone()
    q1[0] = 1.0  # a pan of 1 rad: the tool sweeps an arc
    mid = q0.clone()
    mid[0] = 0.5
    tool = robot.spheres(mid)[-1, :3].numpy()  # the tool sphere half-way along the arc
    plate = Obstacle("box", (0.02, 0.08, 0.08), tuple(float(v) for v in tool), name="plate")
    q = torch.stack([q0, q0, q1, q1])[None]  # (1, T=4, 6): the plate lies between waypoints 1 and 2
    for swept, expect_hit in ((False, False), (True, True)):
        cfg = OptimizeConfig(swept_collision=swept, collision_time_stride=1)
        cost = TrajectoryCost(robot, PrimitiveSdf([plate]), q0, q1, cfg, 4, torch.device("cpu"), torch.float32)
        d_obs, _ = cost.swept_distances(q, 1)
        assert bool((d_obs < 0).any()) == expect_hit, f"swept={swept}: min distance {d_obs.min():.3f} m"


@pytest.mark.parametrize("field,value", [("collision_time_stride", 0), ("feasibility_tolerance_m", -0.01)])
def test_new_config_fields_are_validated(field, value):
    with pytest.raises(ConfigError, match=field):
        OptimizeConfig(**{field: value})


def test_a_field_with_only_query_gives_the_same_result():
    """Fields need only `query`; the optimizer then takes their gradient from autograd."""

    class QueryOnly:
        def query(self, points_m):
            return FIELD.query(points_m)

    cfg = OptimizeConfig(iterations=12)
    a = optimize(linear(2), START, GOAL, FIELD, cfg, torch.Generator().manual_seed(0))
    b = optimize(linear(2), START, GOAL, QueryOnly(), cfg, torch.Generator().manual_seed(0))
    torch.testing.assert_close(a.trajectories_rad, b.trajectories_rad, rtol=0, atol=1e-5)
