"""Training the seed networks (`fm` velocity field or deterministic `transformer`) from a `TrainingSet`.

Sits between the dataset (built from recordings by the pipeline) and the checkpoints that
`make_initializer` loads. AdamW, linear warm-up then cosine decay (per step), one random camera
and a random point subset per sample per epoch, validation loss per split each epoch, a checkpoint
after every epoch, resume from the last one. Prints nothing but the tqdm progress bar; metrics go
to the returned history and to `on_epoch(epoch, metrics)`.
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Callable

import torch
from tqdm import tqdm

from fmlog.errors import CheckpointError, ConfigError
from fmlog.scene.types import NUM_WAYPOINTS
from fmlog.seed.checkpoint import META_FILE, build_network, load_checkpoint, save_checkpoint
from fmlog.seed.augment import rotate_points_z, sample_phi, shift_joint0
from fmlog.seed.cloud import random_subsample, strided_subsample
from fmlog.seed.config import DOF, model_preset
from fmlog.seed.loss import fm_loss, regression_loss
from fmlog.seed.normalizer import JointNormalizer
from fmlog.seed.representation import TrajectoryCodec

LOSSES = {"fm": fm_loss, "transformer": regression_loss}


@dataclass(frozen=True)
class TrainConfig:
    """preset: ModelConfig preset name; warmup_epochs then cosine decay to lr * min_lr_ratio (if cosine).

    representation / residual / cross_attention / num_points / num_layers / dropout / encoder /
    sa_norm / per_token_target: change the preset's ModelConfig (None / 0 = the preset's value; see
    `ModelConfig`). patience: stop when the seen validation loss has not improved for that many
    epochs (0 = train every epoch: the cosine runs to its end).
    ema_decay: exponential moving average of the weights (0 = none); validation, `best/` and
    shipping use the EMA weights. Weight decay applies to matrices only (not to norms, biases,
    embeddings of size (C,)).
    rotate_aug: turn each sample's cloud by phi about the base z axis and add phi to joint 0 of
    start, goal and trajectory (`fmlog.seed.augment`; exact, within joint 0's limits).
    cloud_dropout: share of samples trained with the learned "no cloud" condition (builds the
    network with `null_cloud`; classifier-free guidance at sampling needs it).
    """

    preset: str = "cpu"
    epochs: int = 40
    batch_size: int = 64
    lr: float = 1e-3
    warmup_epochs: int = 2
    cosine: bool = True
    min_lr_ratio: float = 0.01
    weight_decay: float = 0.01
    grad_clip: float = 1.0
    seed: int = 0
    device: str = "cpu"
    progress: bool = True
    representation: str | None = None
    residual: bool | None = None
    cross_attention: bool | None = None
    num_points: int = 0
    num_layers: int = 0
    dropout: float | None = None
    patience: int = 0
    encoder: str | None = None
    sa_norm: str | None = None
    per_token_target: bool | None = None
    ema_decay: float = 0.0
    rotate_aug: bool = False
    cloud_dropout: float = 0.0

    def __post_init__(self):
        self.model_config()  # validates the preset and the model options
        if not isinstance(self.patience, int) or self.patience < 0:
            raise ConfigError(f"TrainConfig.patience={self.patience!r}; must be an int >= 0 (0 = no early stopping)")
        for name in ("epochs", "batch_size"):
            if not isinstance(getattr(self, name), int) or getattr(self, name) < 1:
                raise ConfigError(f"TrainConfig.{name}={getattr(self, name)!r}; must be an int >= 1")
        if not 0 <= self.warmup_epochs < self.epochs + 1:
            raise ConfigError(f"TrainConfig.warmup_epochs={self.warmup_epochs}; allowed 0..epochs={self.epochs}")
        if not 0.0 <= self.ema_decay < 1.0 or not 0.0 <= self.cloud_dropout < 1.0:
            raise ConfigError(f"TrainConfig ema_decay={self.ema_decay}, cloud_dropout={self.cloud_dropout}: both in [0, 1)")
        if self.lr <= 0 or not 0 <= self.min_lr_ratio <= 1 or self.weight_decay < 0 or self.grad_clip <= 0:
            raise ConfigError(f"TrainConfig lr={self.lr}, min_lr_ratio={self.min_lr_ratio}, weight_decay="
                              f"{self.weight_decay}, grad_clip={self.grad_clip}: need lr>0, 0<=min_lr_ratio<=1, wd>=0, clip>0")

    def model_config(self):
        """The preset's ModelConfig with this config's model options applied."""
        import dataclasses

        changes = {k: getattr(self, k) for k in ("representation", "residual", "cross_attention", "dropout", "encoder",
                                                  "sa_norm", "per_token_target") if getattr(self, k) is not None}
        if self.cloud_dropout > 0:
            changes["null_cloud"] = True
        if self.num_points:
            changes["num_points"] = self.num_points
        if self.num_layers:
            changes["num_layers"] = self.num_layers
        return dataclasses.replace(model_preset(self.preset), **changes)

    def to_dict(self) -> dict:
        return {k: v for k, v in asdict(self).items() if k != "progress"}


TRAIN_PRESETS: dict[str, TrainConfig] = {
    "tiny": TrainConfig(preset="tiny", epochs=5, batch_size=16, lr=2e-3, warmup_epochs=1, progress=False),
    # cpu: sized for the `cpu` dataset (336 training problems x 6 cameras, 6 steps of 64 per epoch):
    # measured ~3 s (FM) and ~2.5 s (Transformer) per epoch on one core, so 250 epochs train in
    # ~13 and ~10 minutes side by side on the 2 cores (figures in the checkpoints' PROVENANCE.json).
    "cpu": TrainConfig(preset="cpu", epochs=250, batch_size=64, lr=1e-3, warmup_epochs=4),
    "paper": TrainConfig(preset="paper", epochs=1000, batch_size=64, lr=3e-4, warmup_epochs=100, device="auto"),
}


@dataclass
class TrainingSet:
    """M expert problems. trajectories_rad (M, T, D), start_rad / goal_rad (M, D) [rad],
    clouds (M, C, N, 4) float32 [m + label] (C cameras per problem), env (M,) int64 environment id."""

    trajectories_rad: torch.Tensor
    start_rad: torch.Tensor
    goal_rad: torch.Tensor
    clouds: torch.Tensor
    env: torch.Tensor

    def __post_init__(self):
        m = self.trajectories_rad.shape[0]
        want = {"trajectories_rad": (m, NUM_WAYPOINTS, DOF), "start_rad": (m, DOF), "goal_rad": (m, DOF), "env": (m,)}
        for name, shape in want.items():
            if tuple(getattr(self, name).shape) != shape:
                raise ConfigError(f"TrainingSet.{name} has shape {tuple(getattr(self, name).shape)}; expected {shape}")
        c = self.clouds
        if c.ndim != 4 or c.shape[0] != m or c.shape[-1] != 4 or c.shape[1] < 1 or c.shape[2] < 1:
            raise ConfigError(f"TrainingSet.clouds has shape {tuple(c.shape)}; expected ({m}, C, N, 4)")
        if m < 1:
            raise ConfigError("TrainingSet is empty (M = 0)")
        for f in fields(self):
            v = getattr(self, f.name)
            if v.is_floating_point() and not bool(torch.isfinite(v).all()):
                raise ConfigError(f"TrainingSet.{f.name} contains NaN or inf")

    def __len__(self) -> int:
        return self.trajectories_rad.shape[0]

    def to(self, device) -> "TrainingSet":
        return TrainingSet(*(getattr(self, f.name).to(device) for f in fields(self)))


@dataclass(frozen=True)
class TrainResult:
    """out_dir: the checkpoint folder; history: one flat metrics dict per epoch (all epochs, incl. resumed)."""

    out_dir: Path
    model_kind: str
    history: list[dict] = field(default_factory=list)
    start_epoch: int = 0
    time_s: float = 0.0

    def summary(self) -> dict[str, float | int | bool | str]:
        last = self.history[-1] if self.history else {}
        return {"model_kind": self.model_kind, "epochs": len(self.history), "resumed_at_epoch": self.start_epoch,
                "time_s": self.time_s, **{k: v for k, v in last.items() if k.endswith("loss")}}


def lr_at(step: int, steps_per_epoch: int, cfg: TrainConfig) -> float:
    """Learning rate of optimizer step `step` (0-based): linear warm-up, then cosine (or constant)."""
    warm, total = cfg.warmup_epochs * steps_per_epoch, cfg.epochs * steps_per_epoch
    if step < warm:
        return cfg.lr * (step + 1) / warm
    if not cfg.cosine:
        return cfg.lr
    progress = (step - warm) / max(1, total - warm)
    return cfg.lr * (cfg.min_lr_ratio + (1 - cfg.min_lr_ratio) * 0.5 * (1 + math.cos(math.pi * progress)))


def make_batch(data: TrainingSet, idx: torch.Tensor, num_points: int, norm: JointNormalizer,
               generator: torch.Generator | None, codec=None,
               rotate: bool = False) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """Rows idx -> (x1 (b, K, D), points (b, n, 4), start (b, D), goal (b, D)), all normalized.

    codec: the `TrajectoryCodec` making the target x1 (None: waypoints normalized by `norm`).

    generator given: one random camera and random point subset per row (and, with `rotate`, a
    random turn about the base z axis, `fmlog.seed.augment`); None: camera 0, strided points.
    """
    b, cams = idx.shape[0], data.clouds.shape[1]
    if generator is None:
        pts = torch.stack([strided_subsample(c, num_points) for c in data.clouds[idx, 0]])
    else:
        cam = torch.randint(cams, (b,), generator=generator, device=idx.device)
        pts = random_subsample(data.clouds[idx, cam], num_points, generator)
    q, s, g = data.trajectories_rad[idx], data.start_rad[idx], data.goal_rad[idx]
    if rotate and generator is not None:
        phi = sample_phi(q, generator)  # (b,)
        pts, q, s, g = rotate_points_z(pts, phi), shift_joint0(q, phi), shift_joint0(s, phi), shift_joint0(g, phi)
    x1 = norm.normalize(q) if codec is None else codec.encode(q, s, g)
    return x1, pts, norm.normalize(s), norm.normalize(g)


def evaluate(model, data: TrainingSet, norm: JointNormalizer, batch_size: int, seed: int, codec=None) -> float:
    """Mean loss over a split with fixed noise (comparable across epochs)."""
    loss_fn, gen = LOSSES[model.kind], torch.Generator(data.start_rad.device).manual_seed(seed)
    total, count = 0.0, 0
    with torch.no_grad():
        for i in range(0, len(data), batch_size):
            idx = torch.arange(i, min(i + batch_size, len(data)), device=data.start_rad.device)
            x1, pts, s, g = make_batch(data, idx, model.cfg.num_points, norm, None, codec)
            total += float(loss_fn(model, x1, model.encode(pts, s, g), gen)) * len(idx)
            count += len(idx)
    return total / count


BEST_DIR = "best"  # the checkpoint with the lowest validation loss so far lives in out_dir/best
EMA_DIR = "ema"  # with ema_decay > 0: the EMA weights after the last epoch (what a resume continues)


def param_groups(model: torch.nn.Module, weight_decay: float) -> list[dict]:
    """AdamW groups: weight decay on matrices (ndim >= 2) only; norms, biases, (C,) embeddings none."""
    decay = [p for p in model.parameters() if p.requires_grad and p.ndim >= 2]
    rest = [p for p in model.parameters() if p.requires_grad and p.ndim < 2]
    return [{"params": decay, "weight_decay": weight_decay}, {"params": rest, "weight_decay": 0.0}]


def make_ema(model: torch.nn.Module, decay: float):
    """torch's AveragedModel with an EMA of `decay` per step (None when decay == 0)."""
    if decay <= 0:
        return None
    from torch.optim.swa_utils import AveragedModel, get_ema_multi_avg_fn

    return AveragedModel(model, multi_avg_fn=get_ema_multi_avg_fn(decay), use_buffers=True)
BEST_SPLIT = "seen"
SELECTION_RULE = "lowest val_seen_loss"


def _is_best(history: list[dict], split: str) -> bool:
    """Whether the last epoch has the lowest `val_<split>_loss` (the first val split if absent)."""
    keys = [k for k in history[-1] if k.startswith("val_") and k.endswith("_loss")]
    if not keys:
        return False
    key = f"val_{split}_loss" if f"val_{split}_loss" in keys else sorted(keys)[0]
    return history[-1][key] <= min(h.get(key, float("inf")) for h in history)


def _resume_keys(config: TrainConfig, out: Path) -> dict:
    """The train-config entries a resumed checkpoint must match: all of them, except options added
    after it was written (absent from its checkpoint.json) that keep their default here."""
    import json

    stored = json.loads((out / META_FILE).read_text()).get("train_config") or {}
    defaults = {f.name: f.default for f in fields(TrainConfig)}
    return {k: v for k, v in config.to_dict().items() if k in stored or v != defaults.get(k)}


def _stale_epochs(history: list[dict], split: str) -> int:
    """Epochs since the lowest `val_<split>_loss` (0 when the last epoch is the best; 0 without val)."""
    key = f"val_{split}_loss"
    losses = [h[key] for h in history if key in h]
    return len(losses) - 1 - min(range(len(losses)), key=losses.__getitem__) if losses else 0


def train(model_kind: str, train_set: TrainingSet, val_sets: dict[str, TrainingSet], config: TrainConfig,
          out_dir: str | Path, on_epoch: Callable[[int, dict], None] | None = None,
          provenance: dict | None = None) -> TrainResult:
    """Train `model_kind` ('fm' or 'transformer'); resumes from out_dir's checkpoint if there is one.

    provenance: stored in every checkpoint written (dataset path and content hash, command).
    """
    from fmlog.device import resolve_device

    if model_kind not in LOSSES:
        raise ConfigError(f"model_kind={model_kind!r}; valid: {sorted(LOSSES)}")
    t_start, out = time.perf_counter(), Path(out_dir)
    dev = resolve_device(config.device)
    mcfg = config.model_config()
    train_set, val_sets = train_set.to(dev), {k: v.to(dev) for k, v in val_sets.items()}
    with torch.random.fork_rng(devices=[]):
        torch.manual_seed(config.seed)
        model = build_network(model_kind, mcfg).to(dev)
    opt = torch.optim.AdamW(param_groups(model, config.weight_decay), lr=config.lr)
    ema = make_ema(model, config.ema_decay)
    norm, history, start = JointNormalizer.fit(train_set.trajectories_rad.cpu()), [], 0
    codec = TrajectoryCodec(mcfg).fit(train_set.trajectories_rad.cpu(), train_set.start_rad.cpu(), train_set.goal_rad.cpu())
    if (out / META_FILE).is_file():
        ck = load_checkpoint(out, expect_kind=model_kind, expect_model_config=mcfg,
                             expect_train_config=_resume_keys(config, out), device=str(dev), with_optimizer=True)
        stored = (ck.meta.get("provenance") or {}).get("dataset_hash")
        wanted = (provenance or {}).get("dataset_hash")
        if stored and wanted and stored != wanted:
            raise CheckpointError(f"{out / META_FILE}: field 'provenance.dataset_hash' is {stored!r} but this "
                                  f"dataset hashes to {wanted!r}; resume on the same data or use another --out")
        model.load_state_dict(ck.model.state_dict())
        if ck.optimizer_state is not None:
            opt.load_state_dict(ck.optimizer_state)
        norm, history, start = ck.normalizer, list(ck.meta["history"]), int(ck.meta["epoch"])
        codec = ck.codec
        if ema is not None:
            if not (out / EMA_DIR / META_FILE).is_file():
                raise CheckpointError(f"{out / EMA_DIR}: missing the EMA weights this run needs to resume "
                                      f"(ema_decay={config.ema_decay}); use another --out")
            ema.module.load_state_dict(load_checkpoint(out / EMA_DIR, expect_kind=model_kind, device=str(dev)).model.state_dict())
            ema.n_averaged.fill_(start * math.ceil(len(train_set) / config.batch_size))
    loss_fn, steps = LOSSES[model_kind], math.ceil(len(train_set) / config.batch_size)
    stopped = bool(config.patience and history and _stale_epochs(history, BEST_SPLIT) >= config.patience)
    bar = tqdm(range(start, start if stopped else config.epochs), desc=f"train {model_kind}", disable=not config.progress,
               initial=start, total=config.epochs)
    for epoch in bar:
        model.train()
        gen = torch.Generator(dev).manual_seed(config.seed * 1_000_003 + epoch)
        perm, t_ep, run_loss = torch.randperm(len(train_set), generator=gen, device=dev), time.perf_counter(), 0.0
        for i in range(steps):
            for group in opt.param_groups:
                group["lr"] = lr_at(epoch * steps + i, steps, config)
            x1, pts, s, g = make_batch(train_set, perm[i * config.batch_size:(i + 1) * config.batch_size],
                                       mcfg.num_points, norm, gen, codec, rotate=config.rotate_aug)
            drop = None
            if config.cloud_dropout > 0:
                drop = torch.rand(x1.shape[0], generator=gen, device=dev) < config.cloud_dropout
            loss = loss_fn(model, x1, model.encode(pts, s, g, drop), gen)
            opt.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), config.grad_clip)
            opt.step()
            if ema is not None:
                ema.update_parameters(model)
            run_loss += loss.item()
        model.eval()
        judged = model if ema is None else ema.module.eval()  # the weights validated, kept as best and shipped
        metrics = {"epoch": epoch, "train_loss": run_loss / steps, "lr": opt.param_groups[0]["lr"],
                   "epoch_time_s": time.perf_counter() - t_ep}
        for name, vs in val_sets.items():
            metrics[f"val_{name}_loss"] = evaluate(judged, vs, norm, config.batch_size, config.seed + 7919, codec)
        history.append(metrics)
        if ema is not None:
            save_checkpoint(out / EMA_DIR, judged, norm, train_config=config.to_dict(), epoch=epoch + 1, history=history,
                            provenance={**(provenance or {}), "selection": "last epoch (EMA)"}, target_normalizer=codec.target)
        save_checkpoint(out, model, norm, train_config=config.to_dict(), epoch=epoch + 1, history=history, optimizer=opt,
                        provenance={**(provenance or {}), "selection": "last epoch"}, target_normalizer=codec.target)
        if _is_best(history, BEST_SPLIT):  # model selection on the seen validation split
            save_checkpoint(out / BEST_DIR, judged, norm, train_config=config.to_dict(), epoch=epoch + 1, history=history,
                            provenance={**(provenance or {}), "selection": SELECTION_RULE + (" (EMA weights)" if ema else "")},
                            target_normalizer=codec.target)
        bar.set_postfix(loss=f"{metrics['train_loss']:.4f}")
        if on_epoch is not None:
            on_epoch(epoch, metrics)
        if config.patience and _stale_epochs(history, BEST_SPLIT) >= config.patience:
            break  # early stopping; the best epoch is in out_dir/best
    bar.close()
    return TrainResult(out, model_kind, history, start, time.perf_counter() - t_start)
