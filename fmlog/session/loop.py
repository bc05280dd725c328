"""The closed loop: observe -> replan -> move, one tick at a time, judged on the moving truth.

A pipeline module (it wires the stages; none of them calls another). Per tick, at session time t:

1. the scene as it is at t (static obstacles + `motions.obstacles_at(t)`, the robot at its current
   configuration) is rendered from the session's fixed camera, segmented and reconstructed
   (`fmlog.session.perceive`);
2. the plan starts where the robot will be when the plan takes over: now (lockstep) or, in realtime,
   as many ticks ahead on its current command as 1.25 x the previous tick's latency spans (at least
   one; the replanning rate a machine sustains is then 1 / that span). The batch holds the remainder of the current command from there
   (shifted in time: waypoint 0 = the plan's start, held at its end), first, beside `num_seeds` new
   seeds of the initializer conditioned on this tick's cloud (retimed to the plan's length). A plan
   reaches the goal when the current command's plan does (its *due* time; the braking tail that
   `motion.arrive` appended for execution is not part of it, so replans that each end moving and get a
   tail do not move the arrival back tick by tick); from rest (the start, after a stop) it lasts at
   least `min_plan_s` and the time a min-jerk move to the goal needs at `speed_fraction` of the
   velocity limits. Once fewer than MIN_PLAN_WAYPOINTS are left to the due time (the final approach,
   or only the braking tail), the command is kept, not replanned;
3. the optimizer runs on the perceived field (`first_iterations` at t = 0, `iterations` after); its
   chosen plan is blended into the current command (`fmlog.session.motion.blend`: position, velocity
   and acceleration continuous);
4. the keep-or-stop rule: the blended plan is taken when the optimizer's own estimate calls it
   feasible, it is free in this tick's perception (the optimizer's swept sphere test) and within
   (1 - limit_margin) of every limit with the executed history (and, in realtime, when it was ready
   by the time it planned ahead for, else it is a deadline miss). Otherwise the robot keeps its
   current command if that is still free in this perception, and else brakes along it
   (`stop_trajectory`); a robot at rest stays ("hold");
5. the robot executes up to the new command's start, at least one tick (a late realtime tick: as many
   ticks as the planning took, the world moving meanwhile), and that motion is checked against the
   true moving obstacles with python-fcl (`fmlog.check.swept`).

A `DropOnPlan` obstacle is placed when its time falls in a tick: on the tool position the command the
robot then executes reaches `lead_s` later. The session ends at the goal (every joint within
goal_tol_rad, the command held there) or at `duration_s`. Lockstep sessions are deterministic: every
generator is derived from (run_seed, tick), and no decision reads a clock.
"""

from __future__ import annotations

import dataclasses
import math
import time

import numpy as np
import torch

from fmlog.check.swept import check_swept
from fmlog.errors import PerceptionError
from fmlog.optimize import optimize
from fmlog.optimize.cost import TrajectoryCost
from fmlog.plan.rng import StageSeeds
from fmlog.robot import load_ur5e
from fmlog.scene.motions import Motions
from fmlog.scene.types import NUM_WAYPOINTS, TRAJECTORY_DT_S, Problem
from fmlog.seed import SeedCondition
from fmlog.session import motion as mo
from fmlog.session.config import PREVIOUS, SessionConfig
from fmlog.session.perceive import choose_camera, observe_tick, perceive_tick, reconstruct_tick
from fmlog.session.result import SessionResult, SessionRow, Tick, latency_stats

DT = TRAJECTORY_DT_S
MAX_PLAN_WAYPOINTS = 4 * NUM_WAYPOINTS


def tick_seed(base: int, tick: int) -> int:
    """The integer seed of a stage's generator at a tick (derived from the stage's session seed)."""
    return int(np.random.SeedSequence([int(base), int(tick)]).generate_state(1, dtype=np.uint32)[0])


def make_session_initializers(config: SessionConfig) -> tuple[object | None, object]:
    """(replan initializer or None for "previous", first-plan initializer)."""
    from fmlog.seed import make_initializer

    if config.init == PREVIOUS:
        return None, make_initializer("linear", device=config.device)
    init = make_initializer(config.init, checkpoint_dir=config.checkpoint_dir, device=config.device)
    return init, init


MIN_PLAN_WAYPOINTS = 20  # a remainder whose plan reaches the goal in fewer waypoints is the final approach: kept, not replanned


def arrival_waypoints(R: np.ndarray, goal: np.ndarray, tol: float) -> int:
    """Waypoints of R until it holds at the goal (0 when R does not end at the goal)."""
    if np.max(np.abs(R[-1] - goal)) > tol:
        return 0
    moving = np.flatnonzero(np.max(np.abs(R - R[-1]), axis=1) > 1e-9)
    return int(moving[-1]) + 2 if moving.size else 1


def due_waypoints(R: np.ndarray, goal: np.ndarray, tol: float, due: int | None) -> int:
    """Waypoints of R until its plan reaches the goal, the braking tail `motion.arrive` appended left out.

    R (N, 6): the remainder from the plan's start; due: waypoints from R[0] to the goal waypoint of the
    plan R comes from (tail-free; None: not known, e.g. R is a stop trajectory or the start held).
    0 when R does not end at the goal; else min(arrival_waypoints(R), due), at least 1 (only the tail is
    left: the final approach)."""
    n_arrive = arrival_waypoints(R, goal, tol)
    if not n_arrive or due is None:
        return n_arrive
    return max(1, min(n_arrive, int(due)))


def plan_waypoints(R: np.ndarray, goal: np.ndarray, config: SessionConfig, first: bool = False,
                   due: int | None = None) -> int:
    """The plan's length in waypoints (module docstring, step 2); R: the remainder from the plan's start.

    A remainder that reaches the goal keeps its plan's arrival time, `due_waypoints(R, goal, tol, due)`
    (a plan that cannot make it in that time fails the limits, and the robot keeps or stops). Not the
    time R itself comes to rest: that includes the braking tail `motion.arrive` gave a plan that ended
    moving, and each replan that ended moving again would add another (static seed 1: 4 waypoints a
    replan, one 5 Hz tick, so the goal never came nearer). A plan from a remainder that does not reach
    the goal (from rest: at the start, after a stop) lasts at least min_plan_s and what a min-jerk move
    to the goal at speed_fraction of the velocity limits needs; the first one at least the project's
    NUM_WAYPOINTS (6.35 s)."""
    n_arrive = due_waypoints(R, goal, config.goal_tol_rad, due)
    if n_arrive:
        return int(min(max(n_arrive, MIN_PLAN_WAYPOINTS), MAX_PLAN_WAYPOINTS))
    v = load_ur5e().velocity_limit
    need = int(math.ceil(1.875 * float(np.max(np.abs(goal - R[0]) / (config.speed_fraction * v))) / DT)) + 1
    floor = int(math.ceil(config.min_plan_s / DT)) + 1
    return int(min(max(need, floor, NUM_WAYPOINTS if first else 0), MAX_PLAN_WAYPOINTS))


def goal_sphere_clearance_m(perception, goal: np.ndarray, config: SessionConfig) -> float:
    """The smallest clearance [m] of the optimizer's obstacle spheres (the ones its cost sums) at the goal
    configuration in the perceived field: negative when the spheres overshoot a perceived surface there."""
    robot, q = load_ur5e(), torch.as_tensor(goal, dtype=torch.float32)
    cost = TrajectoryCost(robot, perception.sdf, q, q, config.optimize, 4, torch.device("cpu"), torch.float32)
    spheres = robot.spheres(q)[cost.obstacle_sphere]  # (K, 4)
    return float((perception.sdf.query(spheres[:, :3]) - spheres[:, 3]).min())


def perceived_free(perception, command_rad: np.ndarray, goal: np.ndarray, config: SessionConfig) -> bool:
    """Whether the command's swept motion is free of the perceived field and of self contact (the
    optimizer's own sphere test with its tolerance)."""
    q = mo.remainder(command_rad, max(len(command_rad), 4))
    cost = TrajectoryCost(load_ur5e(), perception.sdf, torch.as_tensor(q[0], dtype=torch.float32),
                          torch.as_tensor(goal, dtype=torch.float32),
                          dataclasses.replace(config.optimize, compile=False),  # one seed of any length: eager is faster
                          len(q), torch.device("cpu"), torch.float32)
    feas = cost.feasibility(torch.as_tensor(q, dtype=torch.float32)[None])
    return bool(feas["collision_free"][0]) and bool(feas["self_collision_free"][0])


def warm_start(R: np.ndarray, goal: np.ndarray, tol: float, T: int) -> np.ndarray:
    """The remainder as the batch's first seed (T, 6): R's path retimed to reach the goal at waypoint T - 1
    when R comes to rest there later (its braking tail folded into the plan's time), else R cut or held
    at its end to T waypoints."""
    n_arrive = arrival_waypoints(R, goal, tol)
    if T < n_arrive:
        return mo.retime(R[:n_arrive], T)
    return mo.remainder(R, T)


def _seeds(R: np.ndarray, goal, perception, init, n_new: int, T: int, generator,
           tol: float, attempt: np.ndarray | None = None) -> tuple[np.ndarray, float, int]:
    """The batch (S, T, 6): the remainder first (`warm_start`), then the last tick's best attempt when one
    is carried (`SessionConfig.carry_attempt`; retimed to T), then n_new seeds of `init` retimed to T;
    (batch, seed s, new)."""
    batch = [warm_start(R, goal, tol, T)[None]]
    if attempt is not None:
        batch.append(mo.retime(attempt[None], T))
    seed_s, new = 0.0, 0
    if init is not None and n_new > 0:
        sr = init.sample(SeedCondition(R[0], goal, perception.points), n_new, generator)
        seed_s = float(sr.time_s)
        q = sr.trajectories_rad.detach().cpu().double().numpy()
        batch.append(mo.retime(q, T))
        new = len(q)
    return np.concatenate(batch), seed_s, new


def _replan(R, history, goal, perception, init, n_new, iterations, config, k, seeds, due=None, attempt=None):
    """Seeds + optimize + blend for one tick -> (batch, plan, command, plan feasible, command ok, seed s, opt s).

    due: R's plan's tail-free arrival in waypoints from R[0] (`plan_waypoints`). The plan has
    batch.shape[1] waypoints up to the goal; `motion.arrive` may append a braking tail after them.
    attempt: the last tick's best optimized trajectory (T', 6) from R[0], or None (`_seeds`)."""
    T = plan_waypoints(R, goal, config, first=k == 0, due=due)
    batch, seed_s, new = _seeds(R, goal, perception, init, n_new, T,
                                torch.Generator().manual_seed(tick_seed(seeds.seed, k)), config.goal_tol_rad,
                                attempt)
    opt_cfg = dataclasses.replace(config.optimize, iterations=iterations, record_stride=max(1, iterations),
                                  snapshot_iterations=(), device=config.device)
    res = optimize(torch.as_tensor(batch, dtype=torch.float32), torch.as_tensor(R[0], dtype=torch.float32),
                   torch.as_tensor(goal, dtype=torch.float32), perception.sdf, opt_cfg,
                   torch.Generator().manual_seed(tick_seed(seeds.optimize, k)))
    best = int(res.best_index)
    plan = res.trajectories_rad[best].detach().cpu().double().numpy()
    plan[0] = R[0]
    plan, _ = mo.arrive(plan, DT, config.limit_margin)
    feasible = bool(res.feasibility["feasible"][best])
    command, ok = _blended(R, plan, history, goal, perception, config) if feasible else (plan, False)
    return batch, plan, command, feasible, ok, seed_s, float(res.time_s), new


def _blended(R, plan, history, goal, perception, config: SessionConfig) -> tuple[np.ndarray, bool]:
    """The plan blended into R over blend_s, or 2, 3, 4 x blend_s when a shorter blend breaks a limit;
    (command, True) for the first within the limits and perceived free, else (the first blend, False)."""
    first = None
    for factor in (1, 2, 3, 4):
        command = mo.blend(R, plan, int(round(factor * config.blend_s / DT)))
        first = command if first is None else first
        if mo.within_limits(history, command, DT, config.limit_margin):
            return command, perceived_free(perception, command, goal, config)
    return first, False


def _at_rest(history: np.ndarray, R: np.ndarray) -> bool:
    return bool(np.max(np.abs(np.diff(np.vstack([history[-3:], R[:3]]), axis=0))) <= 1e-9)


def _keep_or_stop(history, R, goal, perception, config) -> tuple[str, np.ndarray]:
    """The fallback: ("keep" | "hold", R) when R is still perceived free, else ("stop" | "hold", braking)."""
    rest = _at_rest(history, R)
    if perception is not None and perceived_free(perception, R, goal, config):
        return ("hold" if rest else "keep"), R
    if rest:
        return "hold", R[:1].copy()
    stop, _, _ = mo.stop_trajectory(history, R, DT, config.limit_margin)
    return "stop", stop


class _State:
    """The loop's mutable state: the executed waypoints (from t = 0, DT apart), the current command and
    due_i, the executed-waypoint index at which the command's plan reaches the goal before the braking
    tail `motion.arrive` appended (None: no plan of the command does; set by a replan, kept by keep and
    hold, cleared by a stop)."""

    def __init__(self, start: np.ndarray, goal_clearance_m: float):
        self.goal_clearance_m = goal_clearance_m  # the goal's clearance this session perceives with
        self.executed = [np.asarray(start, dtype=np.float64)]
        self.command = np.asarray(start, dtype=np.float64)[None]
        self.due_i: int | None = None
        self.attempt: np.ndarray | None = None  # the last untaken replan's best optimized plan, while holding
        self.perception = None
        self.ticks: list[Tick] = []
        self.verdicts: list = []

    @property
    def i(self) -> int:
        return len(self.executed) - 1


def _resolve_drops(motions: Motions, t0: float, t1: float, full: np.ndarray) -> Motions:
    """Place the drop-ins whose time falls in [t0, t1) on `full` (the command executed from t0)."""
    for drop in motions.unresolved():
        if drop.at_s < t1:
            j = int(round((max(drop.at_s, t0) + drop.lead_s - t0) / DT))
            landing = load_ur5e().tool_positions(full[min(max(j, 0), len(full) - 1)])
            motions = motions.with_resolved(drop.name, drop.resolve(landing))
    return motions


def motions_duration(config: SessionConfig, motions: Motions) -> float:
    """The session's length limit [s]: config.duration_s, else the scenario's."""
    return float(config.duration_s or motions.duration_s)


def run_session(problem: Problem, config: SessionConfig, rec, initializers=None) -> SessionResult:
    """One closed-loop session on `problem` (its `motions`; none = a static scene). rec: a SessionRecorder
    (or `NullSessionRecorder`); initializers: `make_session_initializers(config)` (loaded once per worker)."""
    wall0 = time.perf_counter()
    motions = problem.motions or Motions("static", 14.0, ())
    duration = motions_duration(config, motions)
    seeds = StageSeeds.derive(config.run_seed)
    init, first_init = initializers or make_session_initializers(config)
    goal = np.asarray(problem.goal_rad, dtype=np.float64)
    camera = choose_camera(problem, problem.obstacles + motions.obstacles_at(0.0), config.render, seeds.numpy("render"))
    _warm_up(problem, motions, config, first_init, goal, camera)
    rec.start(problem, config, camera)
    st = _State(problem.start_rad, config.goal_clearance_m)
    steps = config.steps_per_tick
    reached = False
    while st.i * DT < duration - 1e-9:
        motions = _tick(problem, motions, config, rec, st, init, first_init, goal, camera, seeds, steps)
        if _arrived(st, goal, config):
            reached = True
            break
    result = _result(problem, config, st, motions, reached, time.perf_counter() - wall0)
    rec.finish(result)
    return result


_WARM: set[str] = set()


def _warm_up(problem, motions, config: SessionConfig, init, goal, camera) -> None:
    """Once per process and initializer: one untimed perception, seeding and optimizer call on the scene at
    t = 0 (first-call costs, imports and allocations, would otherwise land on the first tick's latency;
    a realtime clock would count them). Its own generators: the session's streams are untouched."""
    key = config.init
    if key in _WARM:
        return
    try:
        perception = perceive_tick(problem.obstacles + motions.obstacles_at(0.0), problem.start_rad, goal, camera,
                                   config.segment, config.reconstruct, np.random.default_rng(0), config.goal_clearance_m)
    except PerceptionError:
        return
    R = np.repeat(np.asarray(problem.start_rad, float)[None], NUM_WAYPOINTS, axis=0)
    _replan(R, R[:1], goal, perception, init, 1, 1, config, 0, StageSeeds.derive(0))
    _WARM.add(key)


def _arrived(st: _State, goal: np.ndarray, config: SessionConfig) -> bool:
    tol = config.goal_tol_rad
    return bool(np.max(np.abs(st.executed[-1] - goal)) <= tol and np.max(np.abs(st.command - goal)) <= tol)


GOAL_CLEARANCE_STEP_M = 0.01


def _perceive(obstacles, q_now, goal, camera, config: SessionConfig, st: "_State", rng_seed: int, first: bool):
    """This tick's perception with the goal freed by the session's goal clearance; on the first tick,
    that clearance grows by GOAL_CLEARANCE_STEP_M up to goal_clearance_max_m while the optimizer's
    spheres at the goal are in the perceived field (`goal_sphere_clearance_m` < 0: the cost can then
    never be met near the goal; `SessionConfig.goal_clearance_max_m`), and the session keeps it."""
    view = observe_tick(obstacles, q_now, camera, config.segment, np.random.default_rng(rng_seed))
    perception = reconstruct_tick(view, q_now, goal, camera, config.reconstruct, st.goal_clearance_m)
    while (first and st.goal_clearance_m < config.goal_clearance_max_m - 1e-12
           and goal_sphere_clearance_m(perception, goal, config) < 0.0):
        st.goal_clearance_m = min(config.goal_clearance_max_m, st.goal_clearance_m + GOAL_CLEARANCE_STEP_M)
        perception = reconstruct_tick(view, q_now, goal, camera, config.reconstruct, st.goal_clearance_m)  # the same view
    return perception


def _tick(problem, motions, config, rec, st: _State, init, first_init, goal, camera, seeds, steps) -> Motions:
    k, t = len(st.ticks), st.i * DT
    q_now = st.executed[-1]
    obstacles = problem.obstacles + motions.obstacles_at(t)
    t_p0 = time.perf_counter()
    try:
        perception = _perceive(obstacles, q_now, goal, camera, config, st, tick_seed(seeds.segment, k), k == 0)
        st.perception, perception_ok = perception, True
    except PerceptionError as err:
        perception, perception_ok, reason = None, False, f"perception failed: {err}"
    render_s = perception.times_s["render"] if perception is not None else 0.0
    perception_s = time.perf_counter() - t_p0 - render_s
    ahead = 1 if not st.ticks else max(1, int(math.ceil(1.25 * st.ticks[-1].latency_s / config.period_s - 1e-9)))
    h = 0 if config.clock == "lockstep" else ahead * steps  # realtime: where the robot is when the plan is ready
    cmd_ext = mo.remainder(st.command, max(len(st.command), h + 1))
    history = np.vstack([np.asarray(st.executed[-4:]), cmd_ext[1: h + 1]])
    R = cmd_ext[h:]
    batch = plan = None
    feasible = ok = late = False
    seed_s = opt_s = 0.0
    n_new = config.num_seeds if k > 0 else max(config.num_seeds, 1)
    t_d0 = time.perf_counter()
    due = None if st.due_i is None else st.due_i - (st.i + h) + 1  # R's plan's waypoints to the goal, tail-free
    final = 0 < due_waypoints(R, goal, config.goal_tol_rad, due) < MIN_PLAN_WAYPOINTS
    if final:
        reason = "final approach: the command is kept"
    if perception is not None and not final:
        use = init if k > 0 else first_init
        attempt = st.attempt if (st.attempt is not None and np.array_equal(st.attempt[0], R[0])) else None
        batch, plan, command, feasible, ok, seed_s, opt_s, n_new = _replan(
            R, history, goal, perception, use, n_new, config.iterations if k > 0 else config.first_iterations,
            config, k, seeds, due, attempt)
        reason = "" if ok else ("the optimizer found no feasible plan" if not feasible else
                                "the blended plan is not free or not within the limits")
    decide_s = time.perf_counter() - t_d0 - seed_s - opt_s
    latency = perception_s + seed_s + opt_s + decide_s
    start_idx = h
    if config.clock == "realtime" and latency > h * DT:
        late, ok = True, False
        start_idx = int(math.ceil(latency / config.period_s - 1e-9)) * steps
        reason = f"late: planning took {latency:.3f} s > the {h * DT:.3f} s it planned ahead"
        cmd_ext = mo.remainder(st.command, max(len(st.command), start_idx + 1))
        history = np.vstack([np.asarray(st.executed[-4:]), cmd_ext[1: start_idx + 1]])
        R = cmd_ext[start_idx:]
    if final and not late:
        event, command = _keep_or_stop(history, R, goal, perception or st.perception, config)
        ok = event == "keep"
    elif ok:
        event = "replan"
    else:
        event, command = _keep_or_stop(history, R, goal, perception or st.perception, config)
    if event == "replan":
        st.due_i = st.i + start_idx + batch.shape[1] - 1
    elif event == "stop":
        st.due_i = None
    # a hold after a replan that was not taken: its best try seeds the next tick from the same start
    st.attempt = plan[: batch.shape[1]].copy() if (config.carry_attempt and event == "hold" and plan is not None) else None
    full = np.vstack([cmd_ext[:start_idx], command])
    left = int(round(motions_duration(config, motions) / DT)) - st.i  # waypoints until the session's end
    n_exec = max(1, min(max(start_idx, steps), left))
    motions = _resolve_drops(motions, t, t + n_exec * DT, full)
    seg = mo.remainder(full, n_exec + 1)
    tick = Tick(k, t, t + start_idx * DT, event, q_now.copy(), batch, plan, command, ok, feasible, late, perception_ok,
                n_new, render_s, perception_s, seed_s, opt_s, decide_s, reason)
    verdict = check_swept(problem.obstacles, motions.obstacles_at, t + np.arange(n_exec + 1) * DT, seg,
                          motions.max_speed_m_s())
    st.executed.extend(seg[1:])
    st.command = full[n_exec:] if len(full) > n_exec else full[-1:]
    st.ticks.append(tick)
    st.verdicts.append(verdict)
    rec.tick(tick, perception, motions, t + np.arange(n_exec + 1) * DT, seg, verdict)
    return motions


def _result(problem, config: SessionConfig, st: _State, motions: Motions, reached: bool, wall_s: float) -> SessionResult:
    executed = np.asarray(st.executed)
    times = np.arange(len(executed)) * DT
    contact = next((v for v in st.verdicts if not v.collision_free), None)
    tol = config.goal_tol_rad
    far = np.flatnonzero(np.max(np.abs(executed - np.asarray(problem.goal_rad)), axis=1) > tol)
    arrive = (int(far[-1]) + 1 if far.size else 0) if reached else -1
    ticks = st.ticks
    lat = [t.latency_s for t in ticks]
    stats = latency_stats(lat)
    mean = lambda xs: float(np.mean(xs)) if xs else math.nan  # noqa: E731
    m = problem.motions
    row = SessionRow(
        problem.problem_id, m.scenario if m is not None else "static", int(problem.seed), int(problem.env), config.init,
        config.clock, float(config.rate_hz), int(config.num_seeds),
        success=bool(reached and contact is None), reached_goal=bool(reached), collision=contact is not None,
        first_contact_s=float(contact.first_contact_s) if contact else -1.0,
        first_contact_link=contact.link if contact else "", first_contact_obstacle=contact.obstacle if contact else "",
        min_clearance_m=float(min(v.min_clearance_m for v in st.verdicts)),
        min_clearance_moving_m=float(min(v.min_clearance_moving_m for v in st.verdicts)),
        time_to_goal_s=float(arrive * DT) if reached else math.nan, duration_s=float(times[-1]), ticks=len(ticks),
        replans=sum(t.event == "replan" for t in ticks),
        failed_replans=sum(t.seeds_rad is not None and not t.replan_ok and not t.late for t in ticks) + sum(not t.perception_ok for t in ticks),
        deadline_misses=sum(t.late for t in ticks), stops=sum(t.event == "stop" and (j == 0 or ticks[j - 1].event != "stop") for j, t in enumerate(ticks)),
        ticks_over_period=sum(t.latency_s > config.period_s for t in ticks),
        perception_mean_s=mean([t.perception_s for t in ticks]), seed_mean_s=mean([t.seed_s for t in ticks]),
        optimize_mean_s=mean([t.optimize_s for t in ticks]), latency_mean_s=stats[0], latency_p95_s=stats[1],
        latency_max_s=stats[2], wall_time_s=float(wall_s))
    return SessionResult(row, ticks, times, executed, motions, st.verdicts)
