"""Batched inverse kinematics: tool0 poses -> distinct, collision-free joint configurations.

Sits between a pose goal (problem file, command line, scene sampler) and the planner, which wants
joint-space goals. Every pose gets `num_restarts` starts drawn uniformly inside the joint limits;
all of them run damped least squares (Levenberg-Marquardt) together, on the DH fast path's frames
and Jacobian (or, with `kinematics="urdf"`, on pytorch-kinematics' chain and Jacobian of the
shipped URDF). Converged restarts are wrapped into the limits by whole turns, deduplicated
(restarts that found the same IK branch), and filtered by a collision test the caller passes in
(the pipeline hands the ground-truth checker over; this module imports no stage).

Poses are T_base_tool0 (4, 4) [m]; errors are the distance [m] and the rotation angle [rad] between
the reached and the asked tool pose.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import torch

from fmlog.errors import ConfigError
from fmlog.robot.kinematics import frames_3x4, tool_jacobian
from fmlog.robot.model import load_ur5e

KINEMATICS = ("dh", "urdf")
_DTYPES = {"float64": torch.float64, "float32": torch.float32}


@dataclass(frozen=True)
class IkConfig:
    """How hard to look for IK solutions, and when two count as one."""

    num_restarts: int = 64
    max_iterations: int = 40
    position_tolerance_m: float = 1e-4  # a restart converged when both errors are below these
    rotation_tolerance_rad: float = 1e-3
    damping: float = 1e-6  # lambda^2 of the damped least squares, plus lm_damping * |error|^2
    lm_damping: float = 0.1
    max_step_rad: float = 0.5  # largest joint change per iteration (per joint)
    stall_iterations: int = 4  # a restart that has not improved its error for this long stops
    distinct_rad: float = 1e-2  # two solutions within this (max over joints) are the same
    kinematics: str = "dh"  # "dh": the fast kernel; "urdf": pytorch-kinematics on the shipped URDF
    dtype: str = "float64"
    device: str = "cpu"

    def __post_init__(self):
        for name in ("num_restarts", "max_iterations", "stall_iterations"):
            if not isinstance(getattr(self, name), int) or getattr(self, name) < 1:
                raise ConfigError(f"IkConfig.{name} = {getattr(self, name)!r}: must be an integer >= 1")
        for name in ("position_tolerance_m", "rotation_tolerance_rad", "max_step_rad", "distinct_rad"):
            if not getattr(self, name) > 0:
                raise ConfigError(f"IkConfig.{name} = {getattr(self, name)!r}: must be > 0")
        for name in ("damping", "lm_damping"):
            if not getattr(self, name) >= 0:
                raise ConfigError(f"IkConfig.{name} = {getattr(self, name)!r}: must be >= 0")
        if self.kinematics not in KINEMATICS:
            raise ConfigError(f"IkConfig.kinematics = {self.kinematics!r}: allowed {KINEMATICS}")
        if self.dtype not in _DTYPES:
            raise ConfigError(f"IkConfig.dtype = {self.dtype!r}: allowed {tuple(_DTYPES)}")


@dataclass(frozen=True)
class IkResult:
    """Distinct collision-free solutions of P poses, flat: solution m belongs to pose `pose_index[m]`."""

    pose_index: np.ndarray  # (M,) int64
    q_rad: np.ndarray  # (M, 6) within the joint limits, sorted per pose by position error
    position_error_m: np.ndarray  # (M,)
    rotation_error_rad: np.ndarray  # (M,)
    num_converged: np.ndarray  # (P,) restarts that reached the pose
    num_distinct: np.ndarray  # (P,) distinct solutions before the collision filter
    num_in_collision: np.ndarray  # (P,) distinct solutions the collision test rejected
    best_position_error_m: np.ndarray  # (P,) closest any restart came, converged or not
    best_rotation_error_rad: np.ndarray  # (P,)
    iterations: int
    solve_time_s: float  # the batched iterations
    filter_time_s: float  # wrap, dedup and the collision test

    @property
    def num_poses(self) -> int:
        return int(self.num_converged.shape[0])

    @property
    def solved(self) -> np.ndarray:
        """(P,) bool: at least one distinct collision-free solution."""
        return np.bincount(self.pose_index, minlength=self.num_poses) > 0

    def solutions(self, pose: int) -> np.ndarray:
        """(M_p, 6) [rad]: the solutions of one pose."""
        return self.q_rad[self.pose_index == pose]

    def summary(self) -> dict[str, float | int | bool | str]:
        n = len(self.q_rad)
        return {
            "poses": self.num_poses,
            "solved_fraction": float(self.solved.mean()) if self.num_poses else 0.0,
            "solutions": n,
            "converged_restarts": int(self.num_converged.sum()),
            "distinct": int(self.num_distinct.sum()),
            "in_collision": int(self.num_in_collision.sum()),
            "max_position_error_m": float(self.position_error_m.max()) if n else float("nan"),
            "max_rotation_error_rad": float(self.rotation_error_rad.max()) if n else float("nan"),
            "iterations": self.iterations,
            "solve_time_s": self.solve_time_s,
            "filter_time_s": self.filter_time_s,
            "time_s": self.solve_time_s + self.filter_time_s,
        }


def pose_error(T_base_tool: torch.Tensor, T_target: torch.Tensor) -> torch.Tensor:
    """Twist from the reached to the asked pose, in the base frame (the Jacobian's frame).

    T_base_tool: (..., 3|4, 4); T_target: broadcastable (..., 3|4, 4)  ->  (..., 6):
    position difference [m], then the rotation vector of R_target R^T [rad] (the log map:
    axis from the skew part, angle = atan2(|skew|, (trace - 1) / 2) in [0, pi])."""
    dp = T_target[..., :3, 3] - T_base_tool[..., :3, 3]
    E = T_target[..., :3, :3] @ T_base_tool[..., :3, :3].transpose(-1, -2)
    v = 0.5 * torch.stack([E[..., 2, 1] - E[..., 1, 2], E[..., 0, 2] - E[..., 2, 0], E[..., 1, 0] - E[..., 0, 1]], -1)
    sin = v.norm(dim=-1, keepdim=True)  # sin(angle)
    cos = 0.5 * (E[..., 0, 0] + E[..., 1, 1] + E[..., 2, 2] - 1.0).unsqueeze(-1)
    angle = torch.atan2(sin, cos)
    scale = torch.where(sin > 1e-12, angle / sin.clamp(min=1e-12), torch.ones_like(sin))  # angle/sin -> 1 at 0
    return torch.cat([dp, v * scale], dim=-1)


def _tool_and_jacobian(q: torch.Tensor, kinematics: str) -> tuple[torch.Tensor, torch.Tensor]:
    """q: (M, 6) -> T_base_tool (M, 3|4, 4), J (M, 6, 6)."""
    if kinematics == "dh":
        F = frames_3x4(q)  # (M, 7, 3, 4)
        return F[:, 6], tool_jacobian(F)
    from fmlog.robot.reference import urdf_chain  # pytorch-kinematics' chain, only on request

    J, T = urdf_chain(q.dtype, str(q.device)).jacobian_tensor(q, ret_eef_pose=True)
    return T, J


def wrap_into_limits(q: torch.Tensor, limits_rad: torch.Tensor) -> torch.Tensor:
    """Shift each joint by whole turns into [lo, hi] (a no-op inside). q: (..., 6); limits (6, 2)."""
    lo, hi = limits_rad[:, 0], limits_rad[:, 1]
    two_pi = 2.0 * math.pi
    q = q - two_pi * torch.clamp(torch.ceil((q - hi) / two_pi), min=0.0)
    return q + two_pi * torch.clamp(torch.ceil((lo - q) / two_pi), min=0.0)


def _iterate(q, T_target, cfg: IkConfig, limits):
    """Damped least squares on every restart at once. q: (P, R, 6) -> (q, error (P, R, 6), iterations)."""
    P, R, _ = q.shape
    eye = torch.eye(6, dtype=q.dtype, device=q.device)
    target = T_target.unsqueeze(1)  # (P, 1, 4, 4)
    best = torch.full((P, R), float("inf"), dtype=q.dtype, device=q.device)
    since_best = torch.zeros((P, R), dtype=torch.long, device=q.device)
    for it in range(cfg.max_iterations + 1):
        T, J = _tool_and_jacobian(q.reshape(-1, 6), cfg.kinematics)
        err = pose_error(T.view(P, R, *T.shape[-2:]), target)  # (P, R, 6)
        done = (err[..., :3].norm(dim=-1) < cfg.position_tolerance_m) & (
            err[..., 3:].norm(dim=-1) < cfg.rotation_tolerance_rad)
        size = err.norm(dim=-1)
        improved = size < best * (1.0 - 1e-3)
        best = torch.where(improved, size, best)
        since_best = torch.where(improved, 0, since_best + 1)
        active = ~done & (since_best < cfg.stall_iterations)
        if it == cfg.max_iterations or not bool(active.any()):
            return q, err, it
        e = err.reshape(-1, 6, 1)
        lam = cfg.damping + cfg.lm_damping * (e * e).sum(dim=1, keepdim=True)  # (M, 1, 1)
        A = J @ J.transpose(1, 2) + lam * eye
        dq = (J.transpose(1, 2) @ torch.linalg.solve(A, e)).view(P, R, 6)
        dq = dq.clamp(-cfg.max_step_rad, cfg.max_step_rad) * active.unsqueeze(-1)
        q = wrap_into_limits(q + dq, limits)
    raise AssertionError("unreachable")


def _distinct(order: np.ndarray, q: np.ndarray, tol_rad: float) -> list[int]:
    """Greedy dedup: indices (into q, taken in `order`) farther than tol_rad (max over joints) from every kept one."""
    if len(order) == 0:
        return []
    same = np.abs(q[order, None, :] - q[None, order, :]).max(axis=-1) <= tol_rad  # (C, C)
    keep = np.zeros(len(order), dtype=bool)
    for i in range(len(order)):
        keep[i] = not same[i, :i][keep[:i]].any()
    return [int(j) for j in order[keep]]


def _as_targets(T_base_tool, dtype, device) -> torch.Tensor:
    T = torch.as_tensor(np.asarray(T_base_tool) if not isinstance(T_base_tool, torch.Tensor) else T_base_tool)
    T = T.to(dtype=dtype, device=device)
    if T.shape[-2:] != (4, 4) or T.dim() not in (2, 3):
        raise ConfigError(f"solve_ik: poses must be (4, 4) or (P, 4, 4) T_base_tool0, got shape {tuple(T.shape)}")
    return T.reshape(-1, 4, 4)


def solve_ik(
    T_base_tool,
    config: IkConfig,
    generator: torch.Generator,
    is_valid: Callable[[np.ndarray], np.ndarray] | None = None,
) -> IkResult:
    """Solve P tool0 poses at once.

    T_base_tool: (P, 4, 4) or (4, 4) [m] (numpy or torch); generator draws the restarts;
    is_valid: (M, 6) [rad] -> (M,) bool, True where collision-free (None: no collision test).
    """
    dtype, device = _DTYPES[config.dtype], torch.device(config.device)
    T_target = _as_targets(T_base_tool, dtype, device)
    limits_np = load_ur5e().joint_limits
    limits = torch.as_tensor(limits_np, dtype=dtype, device=device)
    P, R = T_target.shape[0], config.num_restarts
    t0 = time.perf_counter()
    u = torch.rand((P, R, 6), generator=generator, dtype=dtype, device=generator.device).to(device)
    q0 = limits[:, 0] + u * (limits[:, 1] - limits[:, 0])  # (P, R, 6)
    with torch.no_grad():
        q, err, iterations = _iterate(q0, T_target, config, limits)
    t1 = time.perf_counter()
    q_np, err_np = q.cpu().numpy(), err.cpu().numpy()
    pos_err, rot_err = np.linalg.norm(err_np[..., :3], axis=-1), np.linalg.norm(err_np[..., 3:], axis=-1)
    converged = (pos_err < config.position_tolerance_m) & (rot_err < config.rotation_tolerance_rad)
    converged &= load_ur5e().within_limits(q_np)
    picks = [(p, i) for p in range(P) for i in _distinct(
        np.flatnonzero(converged[p])[np.argsort(pos_err[p][converged[p]], kind="stable")], q_np[p], config.distinct_rad)]
    pose_index = np.array([p for p, _ in picks], dtype=np.int64)
    sol = q_np[pose_index, [i for _, i in picks]] if picks else np.zeros((0, 6))
    valid = np.asarray(is_valid(sol), dtype=bool) if (is_valid is not None and len(sol)) else np.ones(len(sol), bool)
    keep = np.flatnonzero(valid)
    flat = pose_index * R + np.array([i for _, i in picks], dtype=np.int64)
    return IkResult(
        pose_index=pose_index[keep],
        q_rad=sol[keep],
        position_error_m=pos_err.reshape(-1)[flat][keep],
        rotation_error_rad=rot_err.reshape(-1)[flat][keep],
        num_converged=converged.sum(axis=1),
        num_distinct=np.bincount(pose_index, minlength=P),
        num_in_collision=np.bincount(pose_index[~valid], minlength=P),
        best_position_error_m=pos_err.min(axis=1),
        best_rotation_error_rad=rot_err[np.arange(P), pos_err.argmin(axis=1)],
        iterations=iterations,
        solve_time_s=t1 - t0,
        filter_time_s=time.perf_counter() - t1,
    )
