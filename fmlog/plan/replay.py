"""Deterministic replay of a recorded plan: re-run seeding and optimization from the recorded inputs.

Inputs are read back from the run's MCAP (cloud, collision field, start, goal, seeds, stage seeds)
and its config.json; the re-run result is compared bit for bit with the recorded one.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch

from fmlog.errors import CheckpointError, RecordingError
from fmlog.configs import from_dict
from fmlog.plan.payloads import PlanInputs
from fmlog.plan.plan import PlanConfig, optimize_groups
from fmlog.plan.run_dir import CONFIG_FILE, recording_path
from fmlog.record import topics as tp


@dataclass
class ReplayResult:
    identical: bool
    seeds_identical: bool | None  # None when the initializer's checkpoint is not here (see seeds_note)
    trajectories_identical: bool
    max_abs_diff_rad: float
    time_s: float
    seeds_note: str = ""  # why the seeds were not compared, when they were not
    recording: str = "complete"  # the state of the MCAP it replayed from (`fmlog recordings verify`)
    warning: str = ""  # what is wrong with that recording, when it is not complete

    def summary(self) -> dict:
        out = {"identical": self.identical, "seeds_identical": self.seeds_identical,
               "trajectories_identical": self.trajectories_identical,
               "max_abs_diff_rad": self.max_abs_diff_rad, "time_s": self.time_s, "recording": self.recording}
        out = {**out, "seeds_note": self.seeds_note} if self.seeds_note else out
        return {**out, "warning": self.warning} if self.warning else out


def _recording_state(mcap: Path) -> tuple[str, str]:
    """(state, warning) of the run's MCAP, decoded in full: a replay from a damaged recording says so,
    even when the messages it needs survived."""
    from fmlog.record.repair import scan_file

    st = scan_file(mcap)
    if st.state == "complete":
        return st.state, ""
    lost = "an unknown number" if st.lost is None else f"{st.lost}"
    why = f" ({st.problems[0]})" if st.problems else ""
    return st.state, (f"{mcap} is {st.state}: {st.readable} messages readable, {lost} lost{why}; the replay used what "
                      f"survived. `fmlog recordings salvage {mcap.parent}` writes a repaired copy")


def _one(path: Path, topic: str):
    from fmlog.record import read_arrays

    bundles = read_arrays([path], topic)
    if not bundles:
        raise RecordingError(f"{path}: no {topic} message; the run did not get that far (see `fmlog recordings verify`)")
    return bundles[-1]


def _read_config(path: Path) -> PlanConfig:
    """The run's config.json as a PlanConfig; RecordingError naming the file for anything else."""
    from fmlog.errors import FmlogError
    from fmlog.inputs import read_json
    from fmlog.outputs import shown

    data = read_json(path, "config.json file", RecordingError)
    try:
        return from_dict(PlanConfig, data, where=str(path))
    except FmlogError as err:
        raise RecordingError(f"{path}: not the config of a plan ({err})") from None
    except (TypeError, ValueError, AttributeError, KeyError) as err:
        raise RecordingError(f"{path}: not the config of a plan ({type(err).__name__}: {shown(err)})") from None


def replay(run_dir) -> ReplayResult:
    from fmlog.field import UnknownSpace, VoxelSdf
    from fmlog.seed import SeedCondition, make_initializer

    run_dir = Path(run_dir)
    mcap = recording_path(run_dir)
    cfg_path = run_dir / CONFIG_FILE
    if not cfg_path.exists():
        raise RecordingError(f"{run_dir}: no {CONFIG_FILE}; expected the folder written by `fmlog plan --out`")
    config = _read_config(cfg_path)
    state, warning = _recording_state(mcap)
    inputs, sdf_b, result = _one(mcap, tp.PLAN_INPUTS), _one(mcap, tp.PERCEPTION_SDF), _one(mcap, tp.OPTIMIZE_RESULT)
    a = PlanInputs.from_bundle(inputs.attrs, inputs.arrays, where=f"{mcap}")
    seeds, goals, seed_goal, counts = a.stage_seeds, a.goals_rad, a.seed_goal, a.counts(config.num_seeds)
    t0 = time.perf_counter()
    seeds_identical, seeds_note = None, ""
    try:
        init = make_initializer(config.init, checkpoint_dir=config.checkpoint_dir, device=config.device)
    except CheckpointError as err:  # the weights are not here: the optimizer is still replayed
        init, seeds_note = None, f"seeds not compared: {err}"
    if init is not None:
        gen = torch.Generator().manual_seed(int(seeds["seed"]))
        again = [init.sample(SeedCondition(a.start_rad, goal, a.points), n, gen).trajectories_rad
                 for goal, n in zip(goals, counts)]
        seeds_identical = bool(np.array_equal(torch.cat(again).detach().cpu().float().numpy(), a.seeds_rad))
    b = sdf_b.arrays
    space = None if "unknown_m" not in b else UnknownSpace.from_arrays(
        b["unknown_origin_m"], float(sdf_b.attrs["unknown_voxel_m"]), b["unknown_m"], b["hidden_m"])
    field = VoxelSdf(np.asarray(b["origin_m"]), float(sdf_b.attrs["voxel_m"]), b["sdf_m"], unknown_space=space)
    opt_cfg = config.optimizer_config()
    q0 = torch.tensor(a.seeds_rad, dtype=torch.float32)
    groups = [q0[torch.as_tensor(seed_goal == g)] for g in range(len(goals))]
    res = optimize_groups(groups, a.start_rad, goals, field, opt_cfg, torch.Generator().manual_seed(int(seeds["optimize"])))
    q = res.trajectories_rad.detach().cpu().float().numpy()  # bit-identical is the CPU target
    recorded = result.arrays["q_rad"]
    same = bool(q.shape == recorded.shape and np.array_equal(q, recorded))
    diff = float(np.max(np.abs(q - recorded))) if q.shape == recorded.shape else float("inf")
    identical = same and seeds_identical is not False
    return ReplayResult(identical, seeds_identical, same, diff, time.perf_counter() - t0, seeds_note, state, warning)
