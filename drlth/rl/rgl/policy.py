"""The RGL policy behind the evaluation protocol, and its checkpoint format.

A checkpoint is a standard ``drlth-checkpoint`` directory (:mod:`drlth.checkpoint`:
safetensors + JSON, never pickles) whose ``state.json`` has ``"algo": "rgl"`` and the
resolved :class:`~drlth.rl.rgl.config.RGLConfig` under ``"config"``; :func:`load_rgl_policy`
reads it, and :func:`drlth.policies.load_policy` dispatches here when ``algo == "rgl"``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from drlth.checkpoint import checkpoint_algo, find_latest, load_checkpoint
from drlth.config import load_dataclass
from drlth.errors import CheckpointError
from drlth.models.baselines.rgl import RGLNetwork
from drlth.rl.rgl.config import RGLActConfig, RGLConfig
from drlth.rl.rgl.lookahead import action_set, select_actions, to_torch
from drlth.rl.rgl.state import featurize

#: ``state.json`` marker of an RGL checkpoint.
ALGO = "rgl"


class RGLPolicy:
    """RGL acting by one-step lookahead; holds each choice for ``action_repeat`` steps.

    Follows the Policy protocol (docs/ARCHITECTURE.md): ``name``, ``obs_keys``,
    ``reset(seed)``, ``act(obs) -> (2,) float32``.
    """

    name = "rgl"
    obs_keys: tuple[str, ...] = ("goal", "velocity", "agents", "bev")

    def __init__(self, net: RGLNetwork, cfg: RGLActConfig | None = None) -> None:
        self.net = net.eval()
        self.cfg = cfg or RGLActConfig()
        self.actions = torch.from_numpy(action_set(self.cfg))
        self._held = np.zeros(2, np.float32)
        self._age = 0

    def reset(self, seed: int | None = None) -> None:
        """Forget the held action (deterministic policy: the seed is unused)."""
        self._age = 0

    def act(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        """(2,) float32 (v [m/s], w [rad/s]) inside the action bounds."""
        if self._age % self.cfg.action_repeat == 0:
            batch = {k: np.asarray(obs[k])[None] for k in self.obs_keys}
            st = to_torch(featurize(batch, self.cfg.edge_rays, **_robot_kw(self.cfg)))
            idx = select_actions(self.net, st, self.actions, self.cfg)[0]
            self._held = self.actions[idx].numpy().astype(np.float32)
        self._age += 1
        return self._held.copy()


def _robot_kw(cfg: RGLActConfig) -> dict:
    return {
        "v_max": cfg.v_max,
        "w_max": cfg.w_max,
        "radius": cfg.robot_radius,
        "v_pref": cfg.v_pref,
    }


def is_rgl_checkpoint(path: str | Path) -> bool:
    """True when ``path`` (a checkpoint dir, or a run dir with ``checkpoints/``) is RGL's."""
    try:
        return checkpoint_algo(path) == ALGO
    except CheckpointError:
        return False


def load_rgl_policy(path: str | Path) -> RGLPolicy:
    """Load an RGL checkpoint (or the newest one of a run directory) as an :class:`RGLPolicy`.

    :raises CheckpointError: when it is not an RGL checkpoint or does not fit the network.
    """
    path = Path(path)
    if not (path / "state.json").is_file():
        path = find_latest(path)
    ckpt = load_checkpoint(path)
    if ckpt.state.get("algo") != ALGO:
        raise CheckpointError(f"checkpoint {path} is not an RGL checkpoint (algo != 'rgl')")
    cfg = load_dataclass(RGLConfig, ckpt.state["config"], "rgl checkpoint config")
    net = RGLNetwork(cfg.net)
    try:
        net.load_state_dict(ckpt.model)
    except RuntimeError as exc:
        raise CheckpointError(f"checkpoint {path} does not fit the RGL network: {exc}") from None
    return RGLPolicy(net, cfg.act)
