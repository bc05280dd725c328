"""Checkpoints: bit-identical round trip, fp16 shipping, mismatch errors, deterministic resume."""

import json

import pytest
import torch
from safetensors.torch import load_file

from fmlog.errors import CheckpointError, ConfigError
from fmlog.seed import make_initializer
from fmlog.seed.checkpoint import build_network, load_checkpoint, save_checkpoint
from fmlog.seed.config import MODEL_PRESETS, ModelConfig
from fmlog.seed.normalizer import JointNormalizer
from fmlog.seed.train import TrainConfig, TrainingSet, train


def _randomized(kind):
    torch.manual_seed(0)
    net = build_network(kind, MODEL_PRESETS["tiny"])
    with torch.no_grad():  # non-zero AdaLN / heads so outputs depend on every weight
        for p in net.parameters():
            p.add_(0.05 * torch.randn_like(p))
    return net.eval()


@pytest.mark.parametrize("kind", ["fm", "transformer"])
def test_round_trip_is_bit_identical(kind, tmp_path):
    net, norm = _randomized(kind), JointNormalizer(torch.arange(6.0), torch.full((6,), 0.5))
    save_checkpoint(tmp_path, net, norm, train_config={"preset": "tiny"}, epoch=3, history=[{"epoch": 0}])
    ck = load_checkpoint(tmp_path, expect_kind=kind, expect_model_config=MODEL_PRESETS["tiny"])
    pts, s, g = torch.rand(2, 128, 4).round(), torch.randn(2, 6), torch.randn(2, 6)
    with torch.no_grad():
        if kind == "fm":
            x, t = torch.randn(2, 128, 6), torch.rand(2)
            a, b = net(x=x, t=t, cond=net.encode(pts, s, g)), ck.model(x=x, t=t, cond=ck.model.encode(pts, s, g))
        else:
            a, b = net(cond=net.encode(pts, s, g)), ck.model(cond=ck.model.encode(pts, s, g))
    assert torch.equal(a, b) and a.abs().sum() > 0
    assert torch.equal(ck.normalizer.mean_rad, norm.mean_rad) and ck.meta["epoch"] == 3
    assert ModelConfig.from_dict(ck.meta["model_config"]) == MODEL_PRESETS["tiny"] and ck.meta["git_revision"]


def test_fp16_shipping_halves_weights_and_stays_close(tmp_path):
    net, norm = _randomized("fm"), JointNormalizer(torch.zeros(6), torch.ones(6))
    save_checkpoint(tmp_path, net, norm, train_config={}, epoch=1, history=[], weights_dtype="float16")
    assert all(v.dtype == torch.float16 for v in load_file(tmp_path / "weights.safetensors").values())
    ck = load_checkpoint(tmp_path)
    for k, v in net.state_dict().items():
        assert torch.allclose(ck.model.state_dict()[k], v, rtol=2e-3, atol=1e-4)


def test_mismatches_name_file_and_field(tmp_path):
    save_checkpoint(tmp_path, _randomized("fm"), JointNormalizer(torch.zeros(6), torch.ones(6)),
                    train_config={"preset": "tiny"}, epoch=1, history=[])
    with pytest.raises(CheckpointError, match=r"checkpoint.json: field 'model_kind' is 'fm' but 'transformer'"):
        make_initializer("transformer-batch", tmp_path)
    other = ModelConfig(**{**MODEL_PRESETS["tiny"].to_dict(), "latent_dim": 64})
    with pytest.raises(CheckpointError, match=r"checkpoint.json: field 'model_config.latent_dim' is 32 but 64"):
        load_checkpoint(tmp_path, expect_model_config=other)
    with pytest.raises(CheckpointError, match=r"train_config.preset"):
        load_checkpoint(tmp_path, expect_train_config={"preset": "cpu"})
    meta = json.loads((tmp_path / "checkpoint.json").read_text())
    (tmp_path / "checkpoint.json").write_text(json.dumps({**meta, "schema_version": 99}))
    with pytest.raises(CheckpointError, match=r"checkpoint.json: field 'schema_version' is 99 but 1"):
        load_checkpoint(tmp_path)


def test_weights_of_another_shape_are_rejected(tmp_path):
    save_checkpoint(tmp_path, _randomized("fm"), JointNormalizer(torch.zeros(6), torch.ones(6)),
                    train_config={}, epoch=1, history=[])
    meta = json.loads((tmp_path / "checkpoint.json").read_text())
    meta["model_config"]["mlp_ratio"] = 4.0
    (tmp_path / "checkpoint.json").write_text(json.dumps(meta))
    with pytest.raises(CheckpointError, match=r"weights.safetensors: field 'tensor .*mlp"):
        load_checkpoint(tmp_path)


class Interrupt(Exception):
    pass


def test_resume_continues_bit_identically(overfit_data, tmp_path):
    cfg = TrainConfig(preset="tiny", epochs=4, batch_size=4, lr=3e-3, warmup_epochs=1, progress=False)
    full = train("transformer", overfit_data, {"v": overfit_data}, cfg, tmp_path / "full")

    def stop_after_1(epoch, metrics):
        if epoch == 1:
            raise Interrupt

    with pytest.raises(Interrupt):
        train("transformer", overfit_data, {"v": overfit_data}, cfg, tmp_path / "cut", on_epoch=stop_after_1)
    seen = []
    resumed = train("transformer", overfit_data, {"v": overfit_data}, cfg, tmp_path / "cut",
                    on_epoch=lambda e, m: seen.append(e))
    assert resumed.start_epoch == 2 and seen == [2, 3] and len(resumed.history) == 4
    a, b = load_file(tmp_path / "full/weights.safetensors"), load_file(tmp_path / "cut/weights.safetensors")
    assert all(torch.equal(a[k], b[k]) for k in a)
    assert [h["train_loss"] for h in full.history] == [h["train_loss"] for h in resumed.history]
    with pytest.raises(CheckpointError, match="train_config.lr"):
        train("transformer", overfit_data, {}, TrainConfig(**{**cfg.to_dict(), "lr": 1e-3, "progress": False}),
              tmp_path / "cut")


def test_training_set_and_config_are_validated(overfit_data):
    d = overfit_data
    with pytest.raises(ConfigError, match=r"TrainingSet.clouds has shape \(8, 1024, 4\)"):
        TrainingSet(d.trajectories_rad, d.start_rad, d.goal_rad, torch.zeros(8, 1024, 4), d.env)
    with pytest.raises(ConfigError, match="unknown model preset 'huge'"):
        TrainConfig(preset="huge")
    with pytest.raises(ConfigError, match="model_kind='diffusion'"):
        train("diffusion", d, {}, TrainConfig(preset="tiny", progress=False), "/nonexistent")


def test_a_shipped_guidance_is_what_fm_k_samples_with(tmp_path):
    """`sampling.guidance` in checkpoint.json: `fm-2` then samples exactly as `fm-2-g2` does (the same
    draws), `fm-2-g1` still samples without guidance, and a network without cloud dropout refuses it."""
    import dataclasses

    import numpy as np

    from fmlog.seed import SeedCondition
    from fmlog.seed.checkpoint import checkpoint_provenance

    torch.manual_seed(0)
    net = build_network("fm", dataclasses.replace(MODEL_PRESETS["tiny"], null_cloud=True))
    with torch.no_grad():
        for p in net.parameters():
            p.add_(0.05 * torch.randn_like(p))
    norm = JointNormalizer(torch.zeros(6), torch.ones(6))
    save_checkpoint(tmp_path / "g2", net.eval(), norm, train_config={}, epoch=1, history=[], sampling={"guidance": 2.0})
    save_checkpoint(tmp_path / "plain", net.eval(), norm, train_config={}, epoch=1, history=[])
    rng = np.random.default_rng(0)
    pts = np.concatenate([rng.uniform(-0.5, 0.5, (256, 3)), rng.integers(0, 2, (256, 1))], axis=1).astype(np.float32)
    cond = SeedCondition(rng.uniform(-1, 1, 6), rng.uniform(-1, 1, 6), pts)

    def seeds(name, folder):
        init = make_initializer(name, checkpoint_dir=tmp_path / folder)
        return init.sample(cond, 4, torch.Generator().manual_seed(3)).trajectories_rad

    assert torch.equal(seeds("fm-2", "g2"), seeds("fm-2-g2", "plain"))  # the default is the shipped weight
    assert torch.equal(seeds("fm-2-g1", "g2"), seeds("fm-2", "plain"))  # an explicit weight wins
    assert not torch.equal(seeds("fm-2", "g2"), seeds("fm-2", "plain"))
    assert checkpoint_provenance(tmp_path / "g2")["sampling_guidance"] == 2.0
    assert checkpoint_provenance(tmp_path / "g2")["content_hash"] != checkpoint_provenance(tmp_path / "plain")["content_hash"]

    save_checkpoint(tmp_path / "bad", _randomized("fm"), norm, train_config={}, epoch=1, history=[],
                    sampling={"guidance": 2.0})
    with pytest.raises(CheckpointError, match="sampling.guidance.*cloud dropout"):
        load_checkpoint(tmp_path / "bad")


def test_guided_sampling_reuses_the_encoding_for_its_no_cloud_branch():
    """The "no cloud" condition built from a problem's encoding equals encoding it with drop_cloud (bit for
    bit), so the guided velocity is v_u + w (v_c - v_u) with v_u from a second PointNet++ pass, bit for bit;
    with w = 1 the velocity is the conditional one alone."""
    import dataclasses

    from fmlog.seed.initializers import LearnedInitializer

    torch.manual_seed(0)
    net = build_network("fm", dataclasses.replace(MODEL_PRESETS["tiny"], null_cloud=True))
    with torch.no_grad():
        for p in net.parameters():
            p.add_(0.05 * torch.randn_like(p))
    net = net.eval()
    pts = torch.cat([torch.rand(1, 256, 3) - 0.5, torch.randint(0, 2, (1, 256, 1)).float()], dim=-1)
    start, goal = torch.rand(1, 6), torch.rand(1, 6)
    with torch.inference_mode():
        enc = net.encode(pts, start, goal)
        dropped = net.encode(pts, start, goal, torch.ones(1, dtype=torch.bool))
        built = net.encoder.without_cloud(enc)
        for a, b in zip(dataclasses.astuple(dropped), dataclasses.astuple(built)):
            assert torch.equal(a, b)
        w, s = 2.5, 4
        init = LearnedInitializer("fm-1", net, JointNormalizer(torch.zeros(6), torch.ones(6)), 1, True, guidance=w)
        x, t = torch.randn(s, net.cfg.num_tokens, 6), torch.full((s,), 0.3)
        cond = enc.repeat(s)
        want = (1 - w) * net(x=x, t=t, cond=dropped.repeat(s)) + w * net(x=x, t=t, cond=cond)
        got = init._velocity(enc)(x=x, t=t, cond=cond)
        assert torch.equal(got, want)
        assert not torch.allclose(got, net(x=x, t=t, cond=cond), atol=1e-3)  # guidance changes the velocity
        plain = LearnedInitializer("fm-1", net, JointNormalizer(torch.zeros(6), torch.ones(6)), 1, True)
        assert torch.equal(plain._velocity(enc)(x=x, t=t, cond=cond), net(x=x, t=t, cond=cond))
