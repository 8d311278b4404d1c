"""Configuration of the DRL-TH network and its ablations (DESIGN.md section 3)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from drlth.errors import ConfigError


@dataclass(frozen=True)
class ModelConfig:
    """Typed, frozen configuration of a policy network; load with ``load_dataclass``.

    Numbers are the paper's unless marked *decision*.
    """

    name: str = "drlth"
    """Registry key of the model class: ``drlth``, ``drl-t``, ``drl-h`` or a baseline."""
    history: int = 6
    """T, frames per observation stack (t-5..t)."""
    feature_dim: int = 256
    """F, width of a frame feature F_r / F_l and of the TG-GAT / GHAM node features."""
    gat_heads: int = 2
    """TG-GAT attention heads; each head maps 256 -> feature_dim / gat_heads (= 128, Eq. 12)."""
    edge_threshold: float = 0.8
    """tau of Eq. 11: an edge (i, j) exists when cos(x_i, x_j) > tau (self-loops always)."""
    temporal_beta: float = 0.3
    """beta of Eq. 13, scale of the temporal bias."""
    temporal_lambda: float = 0.5
    """lambda of Eq. 13, decay of the temporal bias with the frame interval |i - j|."""
    leaky_relu_slope: float = 0.2
    """Negative slope of the LeakyReLU in Eq. 13 (*decision*: the GAT default)."""
    clusters: int = 2
    """Clusters of the first GHAM pooling (S_1 in R^{6x2}, Eq. 16)."""
    single_cluster_softmax: Literal["nodes", "clusters"] = "nodes"
    """*Decision* for S_2 (Eq. 19, one cluster): ``nodes`` normalises over the 2 input nodes
    (a learned weighted average); ``clusters`` is the literal row-wise softmax, identically 1."""
    alpha_init: float = 0.5
    """Initial value of the fusion weights alpha_1..3 (Eq. 22-24), through a sigmoid."""
    alpha_mode: Literal["conditioned", "scalar"] = "conditioned"
    """*Decision* (DESIGN.md section 8): ``conditioned`` alphas are a sigmoid of a linear map
    of the pooled modality features (zero weights at init: alpha = alpha_init for every
    input), as the paper's Fig. 8 shows them varying; ``scalar`` is the text's three global
    weights. A checkpoint config without this key is an old one and loads as ``scalar``."""
    fusion_hidden: int = 256
    """Width of the MLP [F_rl, F_r^t, F_l^t] -> F'_rl (*decision*)."""
    encoder_channels: tuple[int, int, int] = (16, 32, 32)
    """Output channels of the three convolutions of R-CNN and L-CNN (*decision*: the paper
    gives no widths; chosen by time to competence, docs/TRAINING.md)."""
    goal_embed: int = 32
    """Width of the goal FC layer (*decision*)."""
    velocity_embed: int = 32
    """Width of the velocity FC layer (*decision*)."""
    latent_dim: int = 128
    """Width of F_z (paper: 128)."""
    log_std_init: float | tuple[float, float] = -0.5
    """Initial log-std of the Gaussian policy: one number for both actions or (v, w)
    (*decision*)."""
    state_std: bool = False
    """Make the policy's log-std depend on the state: ``log_std + FC(F_z)``, the FC layer
    zero-initialised so that it starts as the state-independent one (*decision*: off; the
    paper's Actions module outputs the two means only, docs/DECISIONS.md)."""
    v_max: float = 2.0
    """Upper bound of the linear velocity [m/s]; mean v = v_max * sigmoid(.)."""
    w_max: float = 1.0
    """Bound of the angular velocity [rad/s]; mean w = w_max * tanh(.)."""

    def __post_init__(self) -> None:
        def bad(key: str, why: str) -> None:
            raise ConfigError(f"model.{key}={getattr(self, key)!r}: {why}")

        if self.history < 1:
            bad("history", "must be at least 1")
        for key in ("feature_dim", "gat_heads", "clusters", "fusion_hidden", "goal_embed"):
            if getattr(self, key) < 1:
                bad(key, "must be a positive integer")
        if len(self.encoder_channels) != 3 or any(int(c) < 1 for c in self.encoder_channels):
            bad("encoder_channels", "must be three positive integers")
        if self.velocity_embed < 1 or self.latent_dim < 1:
            bad("latent_dim", "latent_dim and velocity_embed must be positive")
        if self.feature_dim % self.gat_heads:
            bad("gat_heads", f"must divide feature_dim={self.feature_dim}")
        if not -1.0 <= self.edge_threshold <= 1.0:
            bad("edge_threshold", "a cosine threshold must lie in [-1, 1]")
        if not 0.0 < self.alpha_init < 1.0:
            bad("alpha_init", "must lie strictly between 0 and 1 (it passes through a sigmoid)")
        if self.temporal_lambda < 0.0:
            bad("temporal_lambda", "must be non-negative")
        if self.v_max <= 0.0 or self.w_max <= 0.0:
            bad("v_max", "v_max and w_max must be positive")
        stds = self.log_std_init if isinstance(self.log_std_init, tuple) else (self.log_std_init,)
        if not all(-6.0 <= float(x) <= 1.0 for x in stds):
            bad("log_std_init", "each log-std must lie in [-6, 1]")
        if self.alpha_mode not in ("conditioned", "scalar"):
            bad("alpha_mode", "must be 'conditioned' or 'scalar'")
        if self.single_cluster_softmax not in ("nodes", "clusters"):
            bad("single_cluster_softmax", "must be 'nodes' or 'clusters'")

    @property
    def head_dim(self) -> int:
        """Per-head width of TG-GAT (128 in the paper)."""
        return self.feature_dim // self.gat_heads
