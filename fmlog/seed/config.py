"""Named model sizes of the seed networks (`tiny`, `cpu`, `paper`), shared by both learned initializers.

Sits under `fmlog.seed`: `train` builds a network from a `ModelConfig`, the checkpoint stores it,
and `make_initializer` rebuilds the same network from the stored copy.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass

from fmlog.configs import from_dict
from fmlog.errors import ConfigError
from fmlog.scene.types import NUM_WAYPOINTS

DOF = 6  # D joints
# Bounds on every size a checkpoint.json may ask for, checked before any tensor is allocated (the
# paper's model is far inside them: latent 512, 9 blocks, 1,024 points).
MAX_SIZE = {"latent_dim": 4096, "num_heads": 64, "cloud_dim": 4096, "start_dim": 4096, "goal_dim": 4096,
            "time_dim": 4096, "num_points": 4096, "horizon": 1024, "dof": 64, "se_reduction": 1024,
            "tf_encoder_layers": 64, "tf_decoder_layers": 64, "num_layers": 63}
MAX_WIDTH = 4096  # of a set-abstraction MLP layer
MAX_MLP_RATIO = 16.0
MAX_PARAMETERS = 500_000_000  # ~2 GB of float32 weights


@dataclass(frozen=True)
class ModelConfig:
    """Sizes of the FM velocity network and of the Transformer regressor (same condition encoders).

    num_layers: SE-Transformer blocks of the FM net (odd: (L-1)/2 input, 1 middle, (L-1)/2 output).
    tf_encoder_layers / tf_decoder_layers: the deterministic Transformer's depth, chosen per preset so its
    per-token trunk compute matches the FM stack (a decoder layer ~ 10-14 C^2 MACs/token, an FM block
    ~ 8-12 C^2); the FM net has more parameters because AdaLN regresses 6C values per block from
    the condition (cheap: once per sequence, not per token).
    num_points: points the cloud is subsampled to before PointNet++ (paper 1024).
    sa_npoints / sa_radii_m / sa_nsample / sa_mlp: the two set-abstraction levels; then a global SA
    to `cloud_dim`.
    representation: what the network generates, "waypoints" (T = horizon tokens, the paper's) or
    "bspline" (num_control_points tokens: the optimizer's clamped cubic B-spline control points).
    residual: generate the deviation from linear interpolation (in that space) instead of q itself.
    cross_attention: trajectory tokens also cross-attend to the level-1 set-abstraction tokens
    (sa_npoints[0] local centres + features) in every block, beside the pooled AdaLN vector.
    dropout: inside the Transformer regressor's layers (the FM net has none).
    Defaults are the paper's (and what checkpoints written before these fields were added hold).
    """

    preset: str = "custom"
    latent_dim: int = 128
    num_layers: int = 5
    num_heads: int = 4
    mlp_ratio: float = 4.0
    se_reduction: int = 8
    cloud_dim: int = 256
    start_dim: int = 64
    goal_dim: int = 64
    time_dim: int = 128
    num_points: int = 512
    sa_npoints: tuple[int, int] = (128, 32)
    sa_radii_m: tuple[float, float] = (0.15, 0.4)
    sa_nsample: tuple[int, int] = (16, 16)
    sa_mlp: tuple[tuple[int, ...], tuple[int, ...], tuple[int, ...]] = ((32, 32, 64), (64, 64, 128), (128, 256))
    tf_encoder_layers: int = 2
    tf_decoder_layers: int = 3
    horizon: int = NUM_WAYPOINTS
    dof: int = DOF
    representation: str = "waypoints"
    residual: bool = False
    num_control_points: int = 16
    cross_attention: bool = False
    dropout: float = 0.0
    encoder: str = "v1"
    sa_norm: str = "layer"
    per_token_target: bool = False
    null_cloud: bool = False

    def __post_init__(self):
        def bad(field: str, value, allowed: str):
            raise ConfigError(f"ModelConfig.{field}={value!r} is invalid; allowed: {allowed}")

        for name in ("latent_dim", "num_heads", "cloud_dim", "start_dim", "goal_dim", "time_dim",
                     "num_points", "horizon", "dof", "se_reduction", "tf_encoder_layers", "tf_decoder_layers"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= MAX_SIZE[name]:
                bad(name, v, f"an int in 1..{MAX_SIZE[name]:,}")
        if isinstance(self.num_layers, bool) or not isinstance(self.num_layers, int) or self.num_layers > MAX_SIZE["num_layers"]:
            bad("num_layers", self.num_layers, f"an odd int in 1..{MAX_SIZE['num_layers']}")
        if not isinstance(self.mlp_ratio, (int, float)) or not 0 < self.mlp_ratio <= MAX_MLP_RATIO:
            bad("mlp_ratio", self.mlp_ratio, f"a number in (0, {MAX_MLP_RATIO:g}]")
        for name in ("sa_npoints", "sa_radii_m", "sa_nsample", "sa_mlp"):
            if not isinstance(getattr(self, name), tuple):
                bad(name, getattr(self, name), "a list")
        widths = [w for level in self.sa_mlp if isinstance(level, tuple) for w in level]
        if not all(isinstance(level, tuple) and 1 <= len(level) <= 8 for level in self.sa_mlp) or \
                not all(isinstance(w, int) and not isinstance(w, bool) and 1 <= w <= MAX_WIDTH for w in widths):
            bad("sa_mlp", self.sa_mlp, f"3 lists of 1..8 ints in 1..{MAX_WIDTH:,}")
        if not all(isinstance(n, int) and not isinstance(n, bool) and 1 <= n <= MAX_SIZE["num_points"]
                   for n in (*self.sa_npoints, *self.sa_nsample)):
            bad("sa_npoints/sa_nsample", (self.sa_npoints, self.sa_nsample), f"ints in 1..{MAX_SIZE['num_points']:,}")
        if self.approx_parameters > MAX_PARAMETERS:  # before any tensor: a 51 GB network is refused, not allocated
            bad("sizes", f"~{self.approx_parameters:,} parameters", f"at most {MAX_PARAMETERS:,} (~2 GB of float32 "
                f"weights; the paper's model has ~90 million)")
        if self.num_layers < 1 or self.num_layers % 2 == 0:
            bad("num_layers", self.num_layers, "an odd positive int (input blocks, middle block, output blocks)")
        if self.latent_dim % self.num_heads:
            bad("latent_dim", self.latent_dim, f"a multiple of num_heads={self.num_heads}")
        if self.time_dim % 2:
            bad("time_dim", self.time_dim, "an even int (sin and cos halves)")
        if self.representation not in ("waypoints", "bspline"):
            bad("representation", self.representation, "'waypoints' or 'bspline'")
        if not isinstance(self.residual, bool) or not isinstance(self.cross_attention, bool):
            bad("residual/cross_attention", (self.residual, self.cross_attention), "booleans")
        if not isinstance(self.num_control_points, int) or not 4 <= self.num_control_points < self.horizon:
            bad("num_control_points", self.num_control_points, f"an int in 4..{self.horizon - 1}")
        if self.encoder not in ("v1", "v2"):
            bad("encoder", self.encoder, "'v1' or 'v2'")
        if self.sa_norm not in ("layer", "none"):
            bad("sa_norm", self.sa_norm, "'layer' or 'none'")
        if not isinstance(self.per_token_target, bool) or not isinstance(self.null_cloud, bool):
            bad("per_token_target/null_cloud", (self.per_token_target, self.null_cloud), "booleans")
        if not 0.0 <= self.dropout < 1.0:
            bad("dropout", self.dropout, "a float in [0, 1)")
        if self.num_tokens // self.se_reduction < 1:
            bad("se_reduction", self.se_reduction, f"<= the number of tokens {self.num_tokens}")
        if self.mlp_ratio <= 0:
            bad("mlp_ratio", self.mlp_ratio, "> 0")
        if len(self.sa_npoints) != 2 or len(self.sa_radii_m) != 2 or len(self.sa_nsample) != 2 or len(self.sa_mlp) != 3:
            bad("sa_*", (self.sa_npoints, self.sa_radii_m, self.sa_nsample), "2 SA levels + 1 global MLP")
        if not (self.num_points >= self.sa_npoints[0] >= self.sa_npoints[1] >= 1):
            bad("sa_npoints", self.sa_npoints, f"decreasing and <= num_points={self.num_points}")
        if self.sa_mlp[2][-1] != self.cloud_dim:
            bad("sa_mlp", self.sa_mlp, f"the global MLP must end at cloud_dim={self.cloud_dim}")

    @property
    def approx_parameters(self) -> int:
        """An upper estimate of both networks' weights from the sizes alone (no tensor built): per block
        attention 4C^2 (8C^2 with cross-attention), MLP 2rC^2, AdaLN 6C x cond_dim, plus the set abstraction."""
        c, blocks = self.latent_dim, self.num_layers + self.tf_encoder_layers + self.tf_decoder_layers
        per_block = (8 if self.cross_attention else 4) * c * c + 2 * self.mlp_ratio * c * c + 6 * c * self.cond_dim
        widths = [3, *[w for level in self.sa_mlp for w in level]]
        sa = sum(a * b for a, b in zip(widths, widths[1:])) + 3 * sum(widths)
        return int(blocks * per_block + sa + c * (self.cond_dim + 4 * self.dof) + self.horizon * c)

    @property
    def num_tokens(self) -> int:
        """K: tokens the networks generate (horizon waypoints or num_control_points)."""
        return self.horizon if self.representation == "waypoints" else self.num_control_points

    @property
    def cond_dim(self) -> int:
        """Width of the concatenated condition embedding [cloud, start, goal, time]."""
        return self.cloud_dim + self.start_dim + self.goal_dim + self.time_dim

    def to_dict(self) -> dict:
        return asdict(self)

    @classmethod
    def from_dict(cls, d: dict, where: str = "model_config") -> "ModelConfig":
        return from_dict(cls, d, where)


MODEL_PRESETS: dict[str, ModelConfig] = {
    "tiny": ModelConfig(
        preset="tiny", latent_dim=32, num_layers=3, num_heads=2, mlp_ratio=2.0, se_reduction=8,
        cloud_dim=32, start_dim=16, goal_dim=16, time_dim=16, num_points=128,
        sa_npoints=(32, 8), sa_radii_m=(0.2, 0.5), sa_nsample=(8, 8),
        sa_mlp=((16, 16), (32, 32), (32,)), tf_encoder_layers=1, tf_decoder_layers=2,
        encoder="v2", sa_norm="none",
    ),
    "cpu": ModelConfig(
        preset="cpu", latent_dim=128, num_layers=3, num_heads=4, mlp_ratio=2.0, se_reduction=8,
        cloud_dim=128, start_dim=64, goal_dim=64, time_dim=64, num_points=256,
        sa_npoints=(64, 16), sa_radii_m=(0.15, 0.4), sa_nsample=(16, 16),
        sa_mlp=((32, 32, 64), (64, 128), (128,)), tf_encoder_layers=1, tf_decoder_layers=2,
        encoder="v2", sa_norm="none",
    ),
    "paper": ModelConfig(
        preset="paper", latent_dim=512, num_layers=9, num_heads=8, mlp_ratio=4.0, se_reduction=8,
        cloud_dim=256, start_dim=64, goal_dim=64, time_dim=128, num_points=1024,
        sa_npoints=(512, 128), sa_radii_m=(0.1, 0.3), sa_nsample=(32, 32),
        sa_mlp=((64, 64, 128), (128, 128, 256), (256, 512, 256)), tf_encoder_layers=2, tf_decoder_layers=8,
        encoder="v2", sa_norm="none",
    ),
}


def model_preset(name: str) -> ModelConfig:
    """The named model size; ConfigError listing the presets for an unknown name."""
    if name not in MODEL_PRESETS:
        raise ConfigError(f"unknown model preset {name!r}; valid: {sorted(MODEL_PRESETS)}")
    return MODEL_PRESETS[name]
