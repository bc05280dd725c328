"""Seed-network checkpoints: safetensors weights + JSON metadata, nothing unpickled.

Sits between `train` (writes, resumes) and `make_initializer` (reads). A checkpoint is a folder:
`weights.safetensors` (float32, or float16 for shipping), `optimizer.safetensors` (AdamW moments,
optional) and `checkpoint.json` (schema version, model kind, ModelConfig, TrainConfig, normalizer,
epoch, history, optimizer hyper-parameters, fmlog version, git revision).
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass
from pathlib import Path

import torch
from safetensors import SafetensorError
from safetensors.torch import load_file, save_file

import fmlog
from fmlog.errors import CheckpointError
from fmlog.inputs import read_json
from fmlog.revision import git_revision
from fmlog.seed.config import ModelConfig
from fmlog.seed.fm_model import FlowMatchingNet
from fmlog.seed.normalizer import JointNormalizer
from fmlog.seed.transformer_model import TransformerNet

SCHEMA_VERSION = 1
META_FILE, WEIGHTS_FILE, OPTIM_FILE = "checkpoint.json", "weights.safetensors", "optimizer.safetensors"
NETWORKS = {"fm": FlowMatchingNet, "transformer": TransformerNet}


def build_network(kind: str, cfg: ModelConfig) -> torch.nn.Module:
    """A freshly initialized network of `kind` ('fm' or 'transformer')."""
    if kind not in NETWORKS:
        from fmlog.outputs import shown

        raise CheckpointError(f"unknown model kind {shown(repr(kind))}; valid: {sorted(NETWORKS)}")
    return NETWORKS[kind](cfg)


@dataclass(frozen=True)
class Checkpoint:
    """A loaded checkpoint: the network (eval mode, float32), its normalizer and the raw metadata."""

    model: torch.nn.Module
    normalizer: JointNormalizer
    meta: dict
    path: Path
    optimizer_state: dict | None = None  # torch optimizer state_dict, or None if not saved
    target_normalizer: JointNormalizer | None = None  # of the generated objects; None: `normalizer` (older checkpoints)

    @property
    def codec(self):
        """The `TrajectoryCodec` that maps this network's outputs to trajectories [rad]."""
        from fmlog.seed.representation import TrajectoryCodec

        return TrajectoryCodec(self.model.cfg, self.target_normalizer or self.normalizer)

    @property
    def sampling_guidance(self) -> float:
        """The classifier-free guidance weight `fm-K` samples with when its name sets none (`fm-K-gW`
        does): the shipped checkpoint's `sampling.guidance`, 1.0 (no guidance) when it records none."""
        return float((self.meta.get("sampling") or {}).get("guidance", 1.0))


def _optim_to_tensors(state: dict) -> tuple[dict[str, torch.Tensor], list]:
    tensors = {f"state.{i}.{k}": v.detach().cpu().contiguous() if torch.is_tensor(v) else torch.tensor(v)
               for i, s in state["state"].items() for k, v in s.items()}
    return tensors, state["param_groups"]


def _optim_from_tensors(tensors: dict[str, torch.Tensor], groups: list) -> dict:
    state: dict[int, dict] = {}
    for key, v in tensors.items():
        _, i, k = key.split(".", 2)
        state.setdefault(int(i), {})[k] = v
    return {"state": state, "param_groups": groups}


def save_checkpoint(out_dir: str | Path, model: torch.nn.Module, normalizer: JointNormalizer, *, train_config: dict,
                    epoch: int, history: list[dict], optimizer: torch.optim.Optimizer | None = None,
                    weights_dtype: str = "float32", provenance: dict | None = None,
                    target_normalizer: JointNormalizer | None = None, sampling: dict | None = None) -> Path:
    """Write the checkpoint folder atomically-per-file (tmp + rename, metadata last). Returns out_dir.

    sampling: how the shipped network samples by default, {"guidance": W} (FM with cloud dropout:
    `fm-K` then samples with classifier-free guidance weight W; `fm-K-g1` still samples without).

    provenance: where the weights came from (dataset path and content hash, command, selection rule,
    shipped epoch), stored as `checkpoint.json["provenance"]` so every copy of a checkpoint carries it.
    """
    if weights_dtype not in ("float32", "float16"):
        raise CheckpointError(f"weights_dtype={weights_dtype!r}; allowed: float32, float16")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    dtype = getattr(torch, weights_dtype)
    weights = {k: v.detach().to("cpu", dtype).contiguous() for k, v in model.state_dict().items()}
    save_file(weights, out / (WEIGHTS_FILE + ".tmp"))
    os.replace(out / (WEIGHTS_FILE + ".tmp"), out / WEIGHTS_FILE)
    groups = None
    if optimizer is not None:
        tensors, groups = _optim_to_tensors(optimizer.state_dict())
        save_file(tensors, out / (OPTIM_FILE + ".tmp"))
        os.replace(out / (OPTIM_FILE + ".tmp"), out / OPTIM_FILE)
    meta = {
        "schema_version": SCHEMA_VERSION, "model_kind": model.kind, "model_config": model.cfg.to_dict(),
        "train_config": train_config, "normalizer": normalizer.to_dict(), "epoch": epoch, "history": history,
        "optimizer_param_groups": groups, "weights_dtype": weights_dtype,
        "fmlog_version": fmlog.__version__, "git_revision": git_revision(), "provenance": dict(provenance or {}),
    }
    if target_normalizer is not None:
        meta["target_normalizer"] = target_normalizer.to_dict()
    if sampling:
        meta["sampling"] = {"guidance": float(sampling.get("guidance", 1.0))}
    (out / (META_FILE + ".tmp")).write_text(json.dumps(meta, indent=1))
    os.replace(out / (META_FILE + ".tmp"), out / META_FILE)
    return out


PROVENANCE_FILE = "PROVENANCE.json"


def checkpoint_provenance(path: str | Path) -> dict:
    """What a checkpoint folder says about its origin, flat: path, model kind, epoch stored, git
    revision of the training code, content_hash (sha256 of the weights file, model config and
    normalizers: two folders with the same hash seed identically), and (when recorded) dataset,
    dataset_hash, shipped_epoch, selection, command. Reads checkpoint.json and, if present, PROVENANCE.json (which wins)."""
    path = Path(path)
    meta = read_meta(path)
    prov = meta.get("provenance") or {}
    if not isinstance(prov, dict):
        raise CheckpointError(f"{path / META_FILE}: field 'provenance' must be a JSON object, not a {type(prov).__name__}")
    prov = dict(prov)
    side = path / PROVENANCE_FILE
    if side.is_file():
        side_prov = read_json(side, "PROVENANCE.json file", CheckpointError)
        if not isinstance(side_prov, dict):
            raise CheckpointError(f"{side}: must hold a JSON object (command, dataset, ...), not a "
                                  f"{type(side_prov).__name__}")
        prov.update(side_prov)
    content = hashlib.sha256((path / WEIGHTS_FILE).read_bytes() if (path / WEIGHTS_FILE).is_file() else b"")
    content.update(json.dumps([meta.get("model_config"), meta.get("normalizer"), meta.get("target_normalizer")]
                              + ([meta["sampling"]] if meta.get("sampling") else []), sort_keys=True).encode())
    out = {"path": str(path), "model_kind": meta.get("model_kind"), "epoch": meta.get("epoch"),
           "git_revision": prov.get("git_revision", meta.get("git_revision", meta.get("git_rev"))),  # git_rev: before 0.1
           "content_hash": "sha256:" + content.hexdigest()}
    if meta.get("sampling"):
        out["sampling_guidance"] = float(meta["sampling"].get("guidance", 1.0))
    for k in ("dataset", "dataset_hash", "shipped_epoch", "selection", "command", "representation"):
        if k in prov:
            out[k] = prov[k]
    return out


def _mismatch(path: Path, field: str, found, expected) -> CheckpointError:
    from fmlog.outputs import shown

    return CheckpointError(f"{path}: field {shown(repr(field))} is {shown(repr(found))} but {shown(repr(expected))} "
                           f"was expected")


def read_meta(path: Path) -> dict:
    """checkpoint.json of folder `path`, checked for schema version; CheckpointError if absent or bad."""
    meta_path = path / META_FILE
    if not meta_path.is_file():
        raise CheckpointError(f"no checkpoint at {path} (missing {META_FILE}); train one with "
                              f"`fmlog train --model {{fm,transformer}} --out {path} ...`")
    meta = read_json(meta_path, "checkpoint.json file", CheckpointError)  # bounded: size, depth, numbers, keys
    if not isinstance(meta, dict):
        raise CheckpointError(f"{meta_path}: must hold a JSON object (schema_version, model_kind, model_config, ...), "
                              f"not a {type(meta).__name__}")
    if meta.get("schema_version") != SCHEMA_VERSION:
        raise _mismatch(meta_path, "schema_version", meta.get("schema_version"), SCHEMA_VERSION)
    return meta


def load_checkpoint(path: str | Path, *, expect_kind: str | None = None, expect_model_config: ModelConfig | None = None,
                    expect_train_config: dict | None = None, device: str = "cpu", with_optimizer: bool = False) -> Checkpoint:
    """Rebuild the network stored in folder `path`; CheckpointError naming the file and field on any mismatch."""
    path = Path(path)
    meta = read_meta(path)
    meta_path = path / META_FILE
    kind = meta.get("model_kind")
    if expect_kind is not None and kind != expect_kind:
        raise _mismatch(meta_path, "model_kind", kind, expect_kind)
    try:
        cfg = ModelConfig.from_dict(meta["model_config"])
    except (KeyError, TypeError, fmlog.ConfigError) as err:
        raise CheckpointError(f"{meta_path}: field 'model_config' is malformed ({err})") from err
    if expect_model_config is not None:
        for k, v in expect_model_config.to_dict().items():
            if cfg.to_dict()[k] != v:
                raise _mismatch(meta_path, f"model_config.{k}", cfg.to_dict()[k], v)
    if expect_train_config is not None:
        stored = meta.get("train_config") or {}
        for k, v in expect_train_config.items():
            if k != "device" and stored.get(k) != v:
                raise _mismatch(meta_path, f"train_config.{k}", stored.get(k), v)
    normalizer = JointNormalizer.from_dict(meta.get("normalizer", {}), str(meta_path))
    target = meta.get("target_normalizer")
    target = None if target is None else JointNormalizer.from_dict(target, f"{meta_path} (target_normalizer)")
    for field, norm in (("normalizer", normalizer), ("target_normalizer", target)):
        if norm is not None and norm.mean_rad.shape[-1] != cfg.dof:  # (D,) or per token (K, D)
            raise CheckpointError(f"{meta_path}: field {field!r} has {norm.mean_rad.shape[-1]} entries per joint "
                                  f"vector; the model's model_config.dof is {cfg.dof}")
    sampling = meta.get("sampling")
    if sampling is not None:
        w = sampling.get("guidance") if isinstance(sampling, dict) else None
        if isinstance(w, bool) or not isinstance(w, (int, float)) or not 0.0 <= w <= 20.0:
            raise CheckpointError(f"{meta_path}: field 'sampling' is {str(sampling)[:80]}; allowed "
                                  f"{{\"guidance\": W}} with 0 <= W <= 20")
        if w != 1.0 and not cfg.null_cloud:
            raise CheckpointError(f"{meta_path}: field 'sampling.guidance' is {w}, but the network was trained "
                                  f"without cloud dropout (model_config.null_cloud false); guidance needs it")
    model = build_network(kind, cfg)  # only now: every dimension was range-checked by ModelConfig
    try:
        weights = load_file(path / WEIGHTS_FILE)
    except (OSError, SafetensorError) as err:
        raise CheckpointError(f"{path / WEIGHTS_FILE}: cannot read weights ({err})") from err
    expected = model.state_dict()
    for k in sorted(set(expected) | set(weights)):
        if k not in weights or k not in expected or weights[k].shape != expected[k].shape:
            raise _mismatch(path / WEIGHTS_FILE, f"tensor {k}", tuple(weights[k].shape) if k in weights else None,
                            tuple(expected[k].shape) if k in expected else None)
    model.load_state_dict({k: v.float() for k, v in weights.items()})
    model.to(device).eval()
    optim = None
    if with_optimizer and (path / OPTIM_FILE).is_file() and meta.get("optimizer_param_groups"):
        try:
            optim = _optim_from_tensors(load_file(path / OPTIM_FILE), meta["optimizer_param_groups"])
        except (OSError, SafetensorError) as err:
            raise CheckpointError(f"{path / OPTIM_FILE}: cannot read optimizer state ({err})") from err
    return Checkpoint(model, normalizer, meta, path, optim, target)
