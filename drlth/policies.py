"""The one seam between trained (or classical) policies and the code that runs them.

Evaluation (:mod:`drlth.eval`, ``drlth eval``) and deployment (:mod:`drlth.deploy`,
``drlth deploy``) get their policies from here and import neither :mod:`drlth.rl` nor
:mod:`drlth.models` themselves (``tests/test_layering.py`` checks it). Every policy follows
the protocol of docs/ARCHITECTURE.md: ``name``, ``obs_keys``, ``reset(seed)``,
``act(obs) -> (2,) float32``.

- :func:`load_policy` reads a checkpoint directory (or a run directory: its newest intact
  checkpoint) and dispatches on the algorithm that wrote it
  (:func:`drlth.checkpoint.checkpoint_algo`) through :data:`POLICY_LOADERS`:

  ========  =====================================================================
  ``ppo``   the PPO model family (DRL-TH, DRL-T, DRL-H, MMRL, ALVO): a shipped network
            (``config.json`` + ``model.safetensors``) or a trainer checkpoint, as
            :class:`drlth.rl.policy.TrainedPolicy`; a checkpoint naming no algorithm is this
  ``rgl``   an RGL checkpoint, as :class:`drlth.rl.rgl.RGLPolicy`
  ``dwa``,  a classical planner (:data:`drlth.planners.PLANNERS`) whose ``config.json`` is
  ``orca``, ``{"algo": NAME, "config": {...}}`` (tuned parameters; :func:`save_planner`)
  ``route``
  ========  =====================================================================

- :func:`make_policy` builds a classical planner by name (``drlth eval --policy NAME``).
- :func:`load_network` gives the torch network of a PPO-family checkpoint (for the ONNX
  export of ``drlth deploy`` and ``drlth export``).

A new algorithm registers its loader with :func:`register_policy_loader`.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from pathlib import Path
from typing import Any

from drlth.checkpoint import DEFAULT_ALGO, checkpoint_algo
from drlth.errors import CheckpointError, ConfigError
from drlth.planners import PLANNERS, make_planner

__all__ = [
    "POLICY_LOADERS",
    "load_network",
    "load_policy",
    "make_policy",
    "register_policy_loader",
    "save_planner",
]

#: ``(path, threads) -> policy`` of a checkpoint directory, by the algorithm that wrote it.
PolicyLoader = Callable[[Path, int], Any]

#: Algorithm name -> loader. Extend with :func:`register_policy_loader`.
POLICY_LOADERS: dict[str, PolicyLoader] = {}


def register_policy_loader(algo: str) -> Callable[[PolicyLoader], PolicyLoader]:
    """Decorator registering ``loader(path, threads) -> policy`` for checkpoints of ``algo``.

    :raises ConfigError: when ``algo`` already has another loader.
    """

    def deco(loader: PolicyLoader) -> PolicyLoader:
        if POLICY_LOADERS.get(algo, loader) is not loader:
            raise ConfigError(f"policy algorithm {algo!r} already has a loader")
        POLICY_LOADERS[algo] = loader
        return loader

    return deco


@register_policy_loader(DEFAULT_ALGO)
def _load_ppo(path: Path, threads: int):
    from drlth.rl.policy import load_trained_policy

    return load_trained_policy(path, threads=threads)


@register_policy_loader("rgl")
def _load_rgl(path: Path, threads: int):
    from drlth.rl.rgl.policy import load_rgl_policy

    return load_rgl_policy(path)


def _planner_loader(name: str) -> PolicyLoader:
    def load(path: Path, threads: int):
        f = Path(path) / "config.json"
        if not f.is_file():
            raise CheckpointError(f"planner checkpoint {path} has no config.json")
        try:
            doc = json.loads(f.read_text())
        except (UnicodeDecodeError, json.JSONDecodeError) as exc:
            raise CheckpointError(f"planner checkpoint {f}: invalid JSON ({exc})") from None
        config = doc.get("config", {})
        if not isinstance(config, dict):
            raise CheckpointError(f"planner checkpoint {f}: 'config' must be a mapping")
        return make_planner(name, **config)

    return load


for _name in PLANNERS:
    register_policy_loader(_name)(_planner_loader(_name))


def load_policy(path: str | Path, threads: int = 1):
    """The deterministic policy of a checkpoint directory (or of a run: its newest intact
    checkpoint), built by the loader of the algorithm that wrote it. Never unpickles.

    :param threads: torch threads while acting (for torch policies; one frame per call is
        fastest on 1).
    :raises CheckpointError: no usable checkpoint there, or an algorithm without a loader.
    """
    path = Path(path)
    algo = checkpoint_algo(path)
    loader = POLICY_LOADERS.get(algo)
    if loader is None:
        raise CheckpointError(
            f"checkpoint {path} was written by algorithm {algo!r}, which has no policy loader; "
            f"known: {', '.join(sorted(POLICY_LOADERS))}"
        )
    return loader(path, threads)


def make_policy(name: str, **config):
    """The classical planner ``name`` (``dwa``, ``orca``, ``route``) with config overrides.

    :raises ConfigError: an unknown planner or config key.
    """
    return make_planner(name, **config)


def save_planner(name: str, out_dir: str | Path, **config) -> Path:
    """Write a planner checkpoint ``out_dir/config.json`` (``{"algo": name, "config": ...}``)
    that :func:`load_policy` loads as ``make_policy(name, **config)``.

    :raises ConfigError: an unknown planner or config key (checked before writing).
    """
    make_planner(name, **config)
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    (out / "config.json").write_text(json.dumps({"algo": name, "config": config}, indent=2))
    return out


def load_network(path: str | Path):
    """The torch network (eval mode) of a PPO-family checkpoint or run directory.

    :raises CheckpointError: no usable network there (RGL and planner checkpoints have none
        to export).
    """
    algo = checkpoint_algo(path)
    if algo != DEFAULT_ALGO:
        raise CheckpointError(
            f"checkpoint {path} was written by {algo!r}: only PPO-family networks export"
        )
    from drlth.models.checkpoint import load_model

    return load_model(path).eval()
