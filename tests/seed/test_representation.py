"""The representation options: codec round trips against the optimizer's B-spline basis, exact
endpoints, token counts, old checkpoints loading unchanged, the options learning, early stopping."""

from __future__ import annotations

import dataclasses
import json

import numpy as np
import pytest
import torch

from fmlog.errors import CheckpointError, ConfigError
from fmlog.optimize.basis import bspline_basis
from fmlog.seed import SeedCondition, make_initializer
from fmlog.seed.checkpoint import build_network, load_checkpoint
from fmlog.seed.config import MODEL_PRESETS, ModelConfig
from fmlog.seed.representation import TrajectoryCodec, linear_path
from fmlog.seed.train import TrainConfig, train

from .synthetic import synthetic_set

TINY = MODEL_PRESETS["tiny"]


def _cfg(**kw) -> ModelConfig:
    return dataclasses.replace(TINY, **kw)


def _data(m=6, seed=0):
    d = synthetic_set(m, seed=seed)
    return d.trajectories_rad, d.start_rad, d.goal_rad


@pytest.mark.parametrize("residual", [False, True])
def test_waypoint_codec_round_trip_is_exact(residual):
    q, s, g = _data()
    codec = TrajectoryCodec(_cfg(residual=residual)).fit(q, s, g)
    x = codec.encode(q, s, g)
    assert x.shape == q.shape
    torch.testing.assert_close(codec.decode(x, s, g), q, atol=2e-6, rtol=0)


@pytest.mark.parametrize("residual", [False, True])
def test_bspline_codec_is_the_optimizers_basis(residual):
    q, s, g = _data()
    codec = TrajectoryCodec(_cfg(representation="bspline", residual=residual)).fit(q, s, g)
    B = torch.from_numpy(bspline_basis(128, 16)).float()  # (T, C): what fmlog.optimize uses
    # a trajectory in the spline's span (clamped: first / last control point = start / goal) comes back exactly
    c = torch.randn(len(s), 16, 6) * 0.3
    c[:, 0], c[:, -1] = s, g
    in_span = torch.einsum("tc,bcd->btd", B, c)
    x = codec.encode(in_span, s, g)
    assert x.shape == (len(s), 16, 6)
    torch.testing.assert_close(codec.decode(x, s, g), in_span, atol=1e-4, rtol=0)
    # the synthetic experts (line + sine detour) are smooth: 16 control points fit them to < 5 mrad
    err = (codec.decode(codec.encode(q, s, g), s, g) - q).abs().max()
    assert err < 5e-3


def test_bspline_decode_pins_the_endpoints_and_residual_zero_is_the_line():
    q, s, g = _data()
    for residual in (False, True):
        codec = TrajectoryCodec(_cfg(representation="bspline", residual=residual)).fit(q, s, g)
        out = codec.decode(torch.randn(len(s), 16, 6), s, g)
        torch.testing.assert_close(out[:, 0], s, atol=1e-5, rtol=0)
        torch.testing.assert_close(out[:, -1], g, atol=1e-5, rtol=0)
    codec = TrajectoryCodec(_cfg(residual=True)).fit(q, s, g)
    line = linear_path(s, g, 128)
    torch.testing.assert_close(codec.raw(line, s, g), torch.zeros_like(line))


@pytest.mark.parametrize("kind", ["fm", "transformer"])
@pytest.mark.parametrize("options", [{}, {"representation": "bspline"}, {"cross_attention": True},
                                     {"representation": "bspline", "residual": True, "cross_attention": True}])
def test_networks_generate_one_token_per_waypoint_or_control_point(kind, options):
    cfg = _cfg(**options)
    torch.manual_seed(0)
    net = build_network(kind, cfg).eval()
    pts, s, g = torch.rand(2, 128, 4).round(), torch.randn(2, 6), torch.randn(2, 6)
    k = 16 if options.get("representation") == "bspline" else 128
    with torch.no_grad():
        enc = net.encode(pts, s, g)
        assert enc.local_tokens.shape == (2, TINY.sa_npoints[0], TINY.sa_mlp[0][-1] + 3)
        out = net(x=torch.randn(2, k, 6), t=torch.rand(2), cond=enc) if kind == "fm" else net(cond=enc)
    assert out.shape == (2, k, 6)


def test_model_config_rejects_bad_options():
    with pytest.raises(ConfigError, match="representation"):
        _cfg(representation="knots")
    with pytest.raises(ConfigError, match="num_control_points"):
        _cfg(representation="bspline", num_control_points=200)
    with pytest.raises(ConfigError, match="dropout"):
        _cfg(dropout=1.5)


def test_a_checkpoint_without_the_new_fields_loads_as_waypoints(tmp_path):
    torch.manual_seed(0)
    from fmlog.seed.checkpoint import save_checkpoint
    from fmlog.seed.normalizer import JointNormalizer

    save_checkpoint(tmp_path, build_network("fm", TINY), JointNormalizer(torch.zeros(6), torch.ones(6)),
                    train_config={"preset": "tiny"}, epoch=1, history=[])
    meta = json.loads((tmp_path / "checkpoint.json").read_text())
    for k in ("representation", "residual", "num_control_points", "cross_attention", "dropout"):
        del meta["model_config"][k]  # as written before the options existed
    (tmp_path / "checkpoint.json").write_text(json.dumps(meta))
    ck = load_checkpoint(tmp_path)
    assert ck.model.cfg.representation == "waypoints" and ck.target_normalizer is None
    assert ck.codec.num_tokens == 128 and not ck.codec.smooth_by_construction


def _overfit(root, kind, epochs, **options):
    torch.set_num_threads(1)
    data = synthetic_set(8, seed=0)
    cfg = TrainConfig(preset="tiny", epochs=epochs, batch_size=8, lr=5e-3, warmup_epochs=5, weight_decay=0.0,
                      progress=False, **options)
    return data, train(kind, data, {"seen": data}, cfg, root / kind)


@pytest.mark.parametrize("options", [{"representation": "bspline"}, {"representation": "bspline", "residual": True},
                                     {"residual": True, "cross_attention": True}])
def test_options_learn_and_their_seeds_beat_linear(options, tmp_path):
    data, run = _overfit(tmp_path, "fm", 120, **options)
    h = run.history
    assert h[-1]["val_seen_loss"] < h[0]["val_seen_loss"] / 3
    ck = load_checkpoint(run.out_dir)
    assert ck.model.cfg.representation == options.get("representation", "waypoints") and ck.target_normalizer
    init, gen = make_initializer("fm-2", run.out_dir), torch.Generator().manual_seed(0)
    errs, lins = [], []
    for i in range(len(data)):
        c = SeedCondition(data.start_rad[i], data.goal_rad[i], data.clouds[i, 1])
        q = init.sample(c, 10, gen).trajectories_rad
        assert q.shape == (10, 128, 6) and torch.equal(q[:, 0], c.start_rad.expand(10, -1))
        errs.append(float((q - data.trajectories_rad[i]).abs().mean()))
        lins.append(float((linear_path(c.start_rad[None], c.goal_rad[None], 128)[0] - data.trajectories_rad[i]).abs().mean()))
    assert np.mean(errs) < 0.7 * np.mean(lins)


def test_early_stopping_stops_and_resume_does_not_train_on(tmp_path):
    torch.set_num_threads(1)
    data, other = synthetic_set(4, seed=0), synthetic_set(4, seed=1)  # validate on unrelated problems: overfits
    cfg = TrainConfig(preset="tiny", epochs=60, batch_size=4, lr=5e-3, warmup_epochs=1, weight_decay=0.0,
                      progress=False, patience=3)
    run = train("transformer", data, {"seen": other}, cfg, tmp_path / "t")
    losses = [h["val_seen_loss"] for h in run.history]
    best = int(np.argmin(losses))
    assert len(losses) < 60 and len(losses) == best + 1 + 3  # stopped 3 epochs after the best
    again = train("transformer", data, {"seen": other}, cfg, tmp_path / "t")
    assert len(again.history) == len(losses)
    assert load_checkpoint(tmp_path / "t" / "best").meta["epoch"] == best + 1


def test_resume_accepts_a_checkpoint_written_before_new_train_options(tmp_path):
    torch.set_num_threads(1)
    data = synthetic_set(4, seed=0)
    cfg = TrainConfig(preset="tiny", epochs=2, batch_size=4, warmup_epochs=1, progress=False)
    train("fm", data, {"seen": data}, cfg, tmp_path / "r")
    meta_path = tmp_path / "r" / "checkpoint.json"
    meta = json.loads(meta_path.read_text())
    for k in ("num_layers", "patience", "representation"):  # as written before these options existed
        meta["train_config"].pop(k)
    meta_path.write_text(json.dumps(meta))
    again = train("fm", data, {"seen": data}, cfg, tmp_path / "r")
    assert len(again.history) == 2 and again.start_epoch == 2
    with pytest.raises(CheckpointError, match="num_layers"):  # a non-default new option still must match
        train("fm", data, {"seen": data}, dataclasses.replace(cfg, num_layers=1), tmp_path / "r")
