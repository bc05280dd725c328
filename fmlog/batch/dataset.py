"""A dataset folder of recordings -> training tensors and a per-problem table.

Reads every `/dataset/expert` bundle (through `fmlog.record.read`, salvaging unfinished shards),
de-duplicates by problem id (first occurrence wins), assigns splits (env 7: unseen; envs 1-6:
80/20 train/val by seed order per env) and stacks the arrays.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from fmlog.errors import RecordingError
from fmlog.record import topics as tp
from fmlog.scene.types import UNSEEN_ENVS

SPLITS = ("train", "val", "unseen")
PARALLEL_MIN_BYTES = 64 * 2**20  # below this, starting reader processes costs more than it saves


@dataclass
class ExpertDataset:
    """M problems. trajectories (M,T,D) float32 [rad]; start/goal (M,D); clouds (M,C,N,4) float32."""

    problem_id: np.ndarray  # (M,) str
    env: np.ndarray  # (M,) int
    seed: np.ndarray  # (M,) int
    split: np.ndarray  # (M,) str
    trajectories_rad: np.ndarray
    start_rad: np.ndarray
    goal_rad: np.ndarray
    clouds: np.ndarray
    problems: list  # (M,) problem dicts (the JSON format), for re-planning in evaluation
    read_time_s: float = 0.0

    def __len__(self) -> int:
        return len(self.problem_id)

    def select(self, mask: np.ndarray) -> "ExpertDataset":
        idx = np.flatnonzero(mask)
        return ExpertDataset(self.problem_id[idx], self.env[idx], self.seed[idx], self.split[idx],
                             self.trajectories_rad[idx], self.start_rad[idx], self.goal_rad[idx], self.clouds[idx],
                             [self.problems[i] for i in idx], self.read_time_s)

    def training_set(self, split: str):
        """The `fmlog.seed.train.TrainingSet` of one split."""
        import torch

        from fmlog.seed.train import TrainingSet

        d = self.select(self.split == split)
        if len(d) == 0:
            raise RecordingError(f"dataset has no problems in split {split!r}; splits present: {sorted(set(self.split))}")
        return TrainingSet(torch.from_numpy(d.trajectories_rad), torch.from_numpy(d.start_rad.astype(np.float32)),
                           torch.from_numpy(d.goal_rad.astype(np.float32)), torch.from_numpy(d.clouds),
                           torch.from_numpy(d.env.astype(np.int64)))


def content_hash(ds: ExpertDataset) -> str:
    """"sha256:<hex>" over the problems sorted by id: each problem_id (UTF-8, NUL-terminated) then its
    expert trajectory as little-endian float32 (T, D) bytes. Two folders holding the same expert
    problems hash the same whatever their shards, order or salvaged duplicates."""
    import hashlib

    h = hashlib.sha256()
    for i in np.argsort(ds.problem_id.astype(str), kind="stable"):
        h.update(str(ds.problem_id[i]).encode() + b"\0")
        h.update(np.ascontiguousarray(ds.trajectories_rad[i], dtype="<f4").tobytes())
    return "sha256:" + h.hexdigest()


def dataset_info(folder) -> dict:
    """The folder's dataset.json (the generate command, preset, envs), or {} for a bare folder."""
    path = Path(folder) / "dataset.json"
    if not path.is_file():
        return {}
    from fmlog.inputs import read_json

    info = read_json(path, "dataset.json file", RecordingError)  # bounded: size, depth, numbers, keys
    if not isinstance(info, dict):
        raise RecordingError(f"{path}: must hold a JSON object")
    return info


def dataset_render(folder):
    """The RenderConfig a dataset folder was rendered at (its dataset.json; 160 x 120 when it says
    none), one camera: what the evaluation perceives the folder's problems with."""
    from fmlog.render import RenderConfig

    r = dataset_info(folder).get("preset", {}).get("render", {})
    return RenderConfig(width=int(r.get("width", 160)), height=int(r.get("height", 120)), num_cameras=1)


_ARRAYS = ("trajectory_rad", "start_rad", "goal_rad", "clouds")


@dataclass
class _FileRows:
    """The /dataset/expert problems of one file, stacked: what a reader process sends back (a few large
    arrays pickle ~50x faster than a thousand bundles)."""

    problem_id: list
    env: list
    seed: list
    problems: list
    arrays: dict  # name -> (m, ...) stacked, or None for a file without problems (or with `shared`)
    warnings: list
    shared: object = None  # `shared_arrays.SharedArrays` holding the arrays instead (from a reader process)


def _read_file(path, share: bool = False) -> _FileRows:
    """Every /dataset/expert bundle of one file, stacked, with the texts of the warnings reading it raised.

    share: stack into a shared-memory block (`fmlog.batch.shared_arrays`) when there is room, for a
    reader process to hand its arrays to the parent without pickling them."""
    from fmlog.record.read import iter_bundles

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        bundles = list(iter_bundles([path], tp.DATASET_EXPERT))
    arrays = shared = None
    if bundles:
        parts = {k: [b.arrays[k] for b in bundles] for k in _ARRAYS}
        if share:
            from fmlog.batch.shared_arrays import stack_shared

            shared = stack_shared(parts)
        if shared is None:
            arrays = {k: np.stack(v) for k, v in parts.items()}
    return _FileRows([b.attrs["problem_id"] for b in bundles], [int(b.attrs["env"]) for b in bundles],
                     [int(b.attrs["seed"]) for b in bundles], [b.attrs["problem"] for b in bundles], arrays,
                     [str(w.message) for w in caught], shared)


def _read_shared(path) -> _FileRows:
    return _read_file(path, share=True)


def _read_files(paths: list, workers: int) -> list[_FileRows]:
    """`_read_file` of every file, in file order; over `workers` processes when that pays (their arrays
    come back in shared memory: `_FileRows.shared`)."""
    if workers <= 1 or len(paths) < 2 or sum(p.stat().st_size for p in paths) < PARALLEL_MIN_BYTES:
        return [_read_file(p) for p in paths]
    import multiprocessing as mp
    from concurrent.futures import ProcessPoolExecutor

    big_first = sorted(range(len(paths)), key=lambda i: -paths[i].stat().st_size)  # balance the workers
    done = {}
    try:
        with ProcessPoolExecutor(min(workers, len(paths)), mp_context=mp.get_context("spawn")) as pool:
            for i, rows in zip(big_first, pool.map(_read_shared, [paths[i] for i in big_first])):
                done[i] = rows
    except BaseException:
        _free([done[i] for i in done])
        raise
    return [done[i] for i in range(len(paths))]


def _free(rows: list[_FileRows]) -> None:
    """Free the shared blocks of rows that will not be read (a failed or interrupted read)."""
    from fmlog.batch.shared_arrays import release

    for r in rows:
        if r.shared is not None:
            release(r.shared.views()[0])
            r.shared = None


def split_of(env: int, rank: int, count: int, val_fraction: float) -> str:
    """Split of the problem ranked `rank` (by seed) among `count` kept problems of `env`: env 7 (held out)
    "unseen"; else the last round(count * val_fraction) by seed "val", the rest "train"."""
    if env in UNSEEN_ENVS:
        return "unseen"
    n_val = int(round(count * val_fraction))
    return "val" if rank >= count - n_val else "train"


def load_dataset(folder, val_fraction: float | None = None, workers: int = 1) -> ExpertDataset:
    """Read a dataset folder written by `fmlog generate` (val_fraction: the preset's by default).

    workers > 1 reads the shard files in that many processes (folders over PARALLEL_MIN_BYTES)."""
    from fmlog.record.read import mcap_paths

    folder = Path(folder)
    if not folder.exists():
        raise RecordingError(f"{folder}: no such dataset folder; create one with `fmlog generate --out {folder}`")
    if val_fraction is None:
        val_fraction = float(dataset_info(folder).get("preset", {}).get("val_fraction", 0.2))
    t0 = time.perf_counter()
    seen, pids, envs, seeds, problems, parts = set(), [], [], [], [], {k: [] for k in _ARRAYS}
    files = _read_files(mcap_paths(folder), workers)
    blocks = []
    try:
        for rows in files:
            if rows.shared is not None:
                block, rows.arrays = rows.shared.views()
                blocks.append(block)
                rows.shared = None
        cat = _gather(files, seen, pids, envs, seeds, problems, parts, copy=bool(blocks))
    finally:
        from fmlog.batch.shared_arrays import release

        _free(files)
        for f in files:
            f.arrays = None  # no view of a block outlives it
        parts.clear()
        for block in blocks:
            release(block)
    if not pids:
        raise RecordingError(f"{folder}: no {tp.DATASET_EXPERT} problems in its recordings; run `fmlog generate --out {folder}`")
    env, seed = np.array(envs), np.array(seeds)
    split = np.empty(len(pids), dtype=object)
    for e in np.unique(env):
        idx = np.flatnonzero(env == e)
        order = idx[np.argsort(seed[idx], kind="stable")]
        for rank, i in enumerate(order):
            split[i] = split_of(int(e), rank, len(order), val_fraction)
    return ExpertDataset(
        problem_id=np.array(pids), env=env, seed=seed, split=split.astype(str),
        trajectories_rad=cat["trajectory_rad"].astype(np.float32, copy=False), start_rad=cat["start_rad"],
        goal_rad=cat["goal_rad"], clouds=cat["clouds"].astype(np.float32, copy=False),
        problems=problems, read_time_s=time.perf_counter() - t0)


def _gather(files, seen, pids, envs, seeds, problems, parts, copy: bool) -> dict:
    """De-duplicate the files' problems (first occurrence wins) into the lists, and the arrays into one
    array per name (a copy when `copy`: the files' arrays are views of shared blocks about to be freed)."""
    for rows in files:
        keep = []
        for j, pid in enumerate(rows.problem_id):
            if pid not in seen:  # first occurrence wins
                seen.add(pid)
                keep.append(j)
        if keep:
            pids += [rows.problem_id[j] for j in keep]
            envs += [rows.env[j] for j in keep]
            seeds += [rows.seed[j] for j in keep]
            problems += [rows.problems[j] for j in keep]
            every = len(keep) == len(rows.problem_id)
            for k in _ARRAYS:
                parts[k].append(rows.arrays[k] if every else rows.arrays[k][keep])
        for m in rows.warnings:
            if "unfinished" not in m and ".part" not in m:
                warnings.warn(m, stacklevel=3)
    if not pids:
        return {}
    return {k: (parts[k][0].copy() if copy else parts[k][0]) if len(parts[k]) == 1 else np.concatenate(parts[k])
            for k in _ARRAYS}


PARQUET_ROW_GROUP_ROWS = 2048  # ~40 MB groups: polars compresses the groups on every core at once (one group: one core)


def write_frame(frame, path) -> None:
    """Write `to_frame`'s frame as Parquet at `path`: lz4 (half zstd's CPU time; the clouds are float noise
    to either), row groups of `PARQUET_ROW_GROUP_ROWS` rows (half the wall time of one big group on 2 cores)."""
    frame.write_parquet(path, compression="lz4", row_group_size=PARQUET_ROW_GROUP_ROWS)


def to_frame(ds: ExpertDataset):
    """One row per problem and camera: problem_id, env, seed, split, camera, trajectory, start, goal, cloud."""
    import polars as pl

    m, c = ds.clouds.shape[:2]
    rep = lambda a: np.repeat(a, c, axis=0)  # noqa: E731
    t, d = ds.trajectories_rad.shape[1:]
    n = ds.clouds.shape[2]
    return pl.DataFrame({
        "problem_id": rep(ds.problem_id), "env": rep(ds.env), "seed": rep(ds.seed), "split": rep(ds.split),
        "camera": np.tile(np.arange(c), m),
        "trajectory_rad": pl.Series(rep(ds.trajectories_rad), dtype=pl.Array(pl.Float32, (t, d))),
        "start_rad": pl.Series(rep(ds.start_rad), dtype=pl.Array(pl.Float64, d)),
        "goal_rad": pl.Series(rep(ds.goal_rad), dtype=pl.Array(pl.Float64, d)),
        "cloud": pl.Series(ds.clouds.reshape(m * c, n, 4), dtype=pl.Array(pl.Float32, (n, 4))),
    })
