"""The Ray backend: `fmlog generate --backend ray` on a local Ray instance of 2 CPUs writes the
problems and arrays a local-pool run writes (same problem ids, bit-identical trajectories and clouds)."""

from __future__ import annotations

import numpy as np
import pytest

from fmlog.record.read import mcap_paths

from pipeline_cli import fmlog
from test_reproducible import _assert_same, _by_problem

pytest.importorskip("ray", reason="the Ray extra (pip install -e '.[ray]') is not installed")


@pytest.fixture(scope="module")
def ray_dataset(tmp_path_factory):
    """The smoke dataset's command, generated on a local Ray instance by 2 actors."""
    out = tmp_path_factory.mktemp("ray") / "ray"
    fmlog("generate", "--env", "1,7", "--preset", "smoke", "--problems", "2", "--workers", "2", "--backend", "ray",
          "--out", out, "--no-progress")
    return out


def _rerun_recordings(folder) -> list[dict]:
    """Per Rerun recording of the folder's .rrd shards (Rerun's own reader): {problem_id: its number on
    the `problem` timeline}, in the order of their recordings' first shard names."""
    from rerun.chunk import RrdReader

    from fmlog.record import topics as tp

    recordings: dict[str, dict] = {}
    for path in sorted(folder.glob("*.rrd")):
        reader = RrdReader(path)
        (store,) = reader.recordings()
        assert store.recording_id == path.stem.rsplit("-w", 1)[0]  # every shard of a round: one recording
        numbers = recordings.setdefault(store.recording_id, {})
        for chunk in reader.stream(store=store):
            if str(chunk.entity_path) != tp.SCENE_PROBLEM:
                continue
            for row in chunk.to_record_batch().select(["problem", "TextDocument:text"]).to_pylist():
                for pid in row["TextDocument:text"] or []:
                    assert pid not in numbers
                    numbers[pid] = row["problem"]
    return [recordings[k] for k in sorted(recordings)]


def test_ray_shards_open_as_one_recording_numbered_like_a_local_run(smoke_dataset, ray_dataset):
    local, ray = _rerun_recordings(smoke_dataset), _rerun_recordings(ray_dataset)
    assert local and ray == local, f"local\n{local}\nray\n{ray}"
    for numbers in ray:  # the problems of a round are numbered 1..n on its one timeline, none twice
        assert sorted(numbers.values()) == list(range(1, len(numbers) + 1))


def test_generate_on_ray_equals_the_local_pool(smoke_dataset, ray_dataset):
    out = ray_dataset
    _assert_same(_by_problem(smoke_dataset), _by_problem(out))
    names = [p.name for p in mcap_paths(out)]  # one shard per worker and round, named like the local pool's
    assert names and all(n.startswith("shard-") and n[-8:] in ("-w0.mcap", "-w1.mcap") for n in names)


def test_address_without_ray_backend_is_one_clear_error(tmp_path):
    proc = fmlog("generate", "--env", "7", "--preset", "smoke", "--address", "auto", "--out", tmp_path / "x",
                 "--no-progress", check=False)
    assert proc.returncode == 2 and "--address 'auto' needs --backend ray" in proc.stderr


def _optimized(folder) -> dict:
    """{(problem_id, init): optimized trajectories (S, T, D)} of an eval folder."""
    from fmlog.record import topics as tp
    from fmlog.record.read import read_arrays

    return {(b.problem_id, b.attrs["init"]): b.arrays["q_rad"] for b in read_arrays(folder, tp.OPTIMIZE_RESULT)}


def test_eval_on_ray_equals_the_local_pool(smoke_dataset, tmp_path):
    from fmlog.analyze.load import load_eval

    args = ["eval", smoke_dataset, "--init", "linear,linear-batch", "--budgets", "0,2", "--num-seeds", "2",
            "--limit", "1", "--no-progress", "--workers", "2"]
    fmlog(*args, "--out", tmp_path / "local")
    fmlog(*args, "--backend", "ray", "--out", tmp_path / "ray")
    cols = ["problem_id", "init", "budget", "success", "num_feasible", "num_seeds"]
    local, ray_rows = (load_eval(tmp_path / d).select(cols).sort(cols[:3]) for d in ("local", "ray"))
    assert local.height == 2 * 2 * 2
    assert local.equals(ray_rows), f"local rows\n{local}\nray rows\n{ray_rows}"
    a, b = _optimized(tmp_path / "local"), _optimized(tmp_path / "ray")
    assert a.keys() == b.keys()
    differ = [k for k in a if not np.array_equal(a[k], b[k])]
    assert not differ, f"optimized trajectories differ for {differ}"
