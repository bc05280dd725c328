"""`make_initializer(name)`: the initializer called `name`, built from the registry.

Sits above the contract (`fmlog.seed.interface`) and the concrete initializers
(`fmlog.seed.initializers`), which import only the contract, so no module of the seed stage imports
one that imports it back. Learned initializers read their checkpoint folder (default: the shipped
ones inside this package, `CHECKPOINT_ROOT`).
"""

from __future__ import annotations

from pathlib import Path

from fmlog.seed.interface import Initializer

CHECKPOINT_ROOT = Path(__file__).parent / "checkpoints"


def checkpoint_folder(kind: str, checkpoint_dir: str | Path | None) -> Path:
    """Accept either the checkpoint folder itself or a root holding `fm/` and `transformer/`."""
    root = CHECKPOINT_ROOT if checkpoint_dir is None else Path(checkpoint_dir)
    return root if (root / "checkpoint.json").is_file() else root / kind


def make_initializer(name: str, checkpoint_dir: str | Path | None = None, device: str = "cpu") -> Initializer:
    """The initializer called `name`; ConfigError listing valid names, CheckpointError if weights are missing."""
    from fmlog.device import resolve_device
    from fmlog.seed.checkpoint import load_checkpoint
    from fmlog.seed.initializers import LearnedInitializer, LinearInitializer
    from fmlog.seed.registry import initializer_spec

    spec = initializer_spec(name)
    dev = resolve_device(device)
    if spec.checkpoint is None:
        return LinearInitializer(spec.name, replicate=spec.replicate)
    ckpt = load_checkpoint(checkpoint_folder(spec.checkpoint, checkpoint_dir), expect_kind=spec.checkpoint, device=str(dev))
    return LearnedInitializer(spec.name, ckpt.model, ckpt.normalizer, num_steps=spec.num_steps, replicate=spec.replicate,
                              codec=ckpt.codec,
                              guidance=ckpt.sampling_guidance if spec.guidance is None else spec.guidance)
