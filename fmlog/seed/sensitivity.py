"""How much a learned initializer reads its point cloud: the cloud-swap / noise-redraw ratio.

Sits beside the initializers (used by `benchmarks/cloud_sensitivity.py` and by the ship gate of
`fmlog train --ship`): for each problem, the seeds are drawn three times from the same start and
goal: (a) with its own cloud and noise draw A, (b) its own cloud and noise draw B, (c) the cloud
of ANOTHER problem and noise draw A. The change (c) - (a) is what the cloud moves the seeds, the
change (b) - (a) what the noise moves them; a network that ignores its cloud has a ratio near 0.
Distances are the mean over seeds and waypoints of the joint-space L2 norm [rad].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import torch

from fmlog.seed.cloud import strided_subsample
from fmlog.seed.interface import SeedCondition

SHIP_MIN_SWAP_NOISE_RATIO = 0.5  # a checkpoint whose FM swap/noise ratio is under this is not shipped


@dataclass(frozen=True)
class SensitivityCase:
    """One problem as the seeds see it: start_rad, goal_rad (D,) [rad], points (N, 4) [m + label]."""

    start_rad: np.ndarray
    goal_rad: np.ndarray
    points: np.ndarray
    env: int = 0


@dataclass(frozen=True)
class Sensitivity:
    """Per problem (P,) arrays [rad] and the summary ratios.

    swap_rad: seed change under a cloud swap; noise_rad: under a noise redraw (zeros for a
    deterministic initializer); from_linear_rad: the seed's distance from linear interpolation;
    embed_spread: per-dimension std over the problems of the cloud / start / goal embeddings.
    """

    name: str
    swap_rad: np.ndarray
    noise_rad: np.ndarray
    from_linear_rad: np.ndarray
    env: np.ndarray
    embed_spread: dict[str, float]

    @property
    def swap_noise_ratio(self) -> float:
        noise = float(self.noise_rad.mean())
        return float(self.swap_rad.mean()) / noise if noise > 0 else float("nan")

    @property
    def swap_linear_ratio(self) -> float:
        return float(self.swap_rad.mean()) / max(float(self.from_linear_rad.mean()), 1e-12)

    def summary(self) -> dict[str, float | str]:
        return {"init": self.name, "problems": int(len(self.swap_rad)), "swap_rad": float(self.swap_rad.mean()),
                "noise_rad": float(self.noise_rad.mean()), "from_linear_rad": float(self.from_linear_rad.mean()),
                "swap_noise_ratio": self.swap_noise_ratio, "swap_linear_ratio": self.swap_linear_ratio,
                **{f"spread_{k}": v for k, v in self.embed_spread.items()}}


def _mean_l2(a: torch.Tensor, b: torch.Tensor) -> float:
    """(S, T, D) x (S, T, D) -> mean over S and T of ||a - b||_2 over D."""
    return float((a - b).norm(dim=-1).mean())


def measure(init, cases: list[SensitivityCase], num_seeds: int = 10, seed: int = 0) -> Sensitivity:
    """`init`: a LearnedInitializer (fm-K or transformer). Case i's swap cloud is case (i + 1) % P's,
    so order the cases so neighbours are different scenes (e.g. alternate families)."""
    from fmlog.seed.initializers import linear_trajectory

    swap, noise, lin, embeds = [], [], [], {"cloud": [], "start": [], "goal": []}
    for i, case in enumerate(cases):
        other = cases[(i + 1) % len(cases)]
        draw = lambda pts, s: init.sample(SeedCondition(case.start_rad, case.goal_rad, pts), num_seeds,  # noqa: E731
                                          torch.Generator().manual_seed(s)).trajectories_rad
        a, b, c = draw(case.points, seed), draw(case.points, seed + 1), draw(other.points, seed)
        swap.append(_mean_l2(c, a))
        noise.append(_mean_l2(b, a))
        line = linear_trajectory(torch.as_tensor(case.start_rad, dtype=torch.float32),
                                 torch.as_tensor(case.goal_rad, dtype=torch.float32))
        lin.append(_mean_l2(a, line.expand_as(a)))
        for k, v in _embeddings(init, case).items():
            embeds[k].append(v)
    spread = {k: float(np.stack(v).std(axis=0).mean()) for k, v in embeds.items()}
    return Sensitivity(init.name, np.array(swap), np.array(noise), np.array(lin), np.array([c.env for c in cases]), spread)


def _embeddings(init, case: SensitivityCase) -> dict[str, np.ndarray]:
    """The cloud, start and goal parts of the condition embedding of one problem."""
    model, cfg = init.model, init.model.cfg
    with torch.inference_mode():
        dev = next(model.parameters()).device
        pts = strided_subsample(torch.as_tensor(case.points, dtype=torch.float32), cfg.num_points).to(dev)[None]
        s = init.normalizer.normalize(torch.as_tensor(case.start_rad, dtype=torch.float32, device=dev))[None]
        g = init.normalizer.normalize(torch.as_tensor(case.goal_rad, dtype=torch.float32, device=dev))[None]
        emb = model.encode(pts, s, g).embedding[0].cpu().numpy()
    c, sd = cfg.cloud_dim, cfg.start_dim
    return {"cloud": emb[:c], "start": emb[c:c + sd], "goal": emb[c + sd:]}


def cases_from_training_set(data, per_env: int = 6) -> list[SensitivityCase]:
    """Up to `per_env` problems of each environment of a TrainingSet (camera 0's cloud), interleaved
    across environments so each case's swap partner is a scene of another family."""
    by_env: dict[int, list[int]] = {}
    for i, e in enumerate(data.env.tolist()):
        if len(by_env.setdefault(int(e), [])) < per_env:
            by_env[int(e)].append(i)
    order = [idx[k] for k in range(per_env) for _, idx in sorted(by_env.items()) if k < len(idx)]
    return [SensitivityCase(data.start_rad[i].numpy(), data.goal_rad[i].numpy(), data.clouds[i, 0].numpy(), int(data.env[i]))
            for i in order]


def ship_gate(init, cases: list[SensitivityCase], minimum: float = SHIP_MIN_SWAP_NOISE_RATIO) -> Sensitivity:
    """Measure an FM initializer's swap/noise ratio on `cases`; CheckpointError below `minimum`."""
    from fmlog.errors import CheckpointError

    if len(cases) < 2:
        raise CheckpointError(f"ship gate: {len(cases)} validation problem(s); the cloud-swap check needs >= 2")
    sens = measure(init, cases)
    if not sens.swap_noise_ratio >= minimum:
        raise CheckpointError(f"not shipped: {init.name}'s cloud-swap / noise-redraw ratio is {sens.swap_noise_ratio:.3f} "
                              f"on {len(cases)} validation problems (the seeds barely read the cloud); the gate is >= "
                              f"{minimum}. Retrain with the v2 encoder / cloud dropout, or keep the shipped checkpoint")
    return sens
