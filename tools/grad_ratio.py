"""How much of the shared trunk's gradient comes from the value loss (issue 13).

Collects one rollout of the DRL-TH network on the real env, takes one minibatch, and
measures the gradient norms that the value term (``vf_coef * value_loss``) and the policy
term (``-L^CLIP - ent_coef * entropy``) send into the shared parameters (everything but the
actor and critic layers and the log-std), with and without return normalisation. The same
seeds give the same rollout both times, so only the learner's rewards differ.

With ``--checkpoint`` a third row is the trainer's own start from it: normalised returns and
``--warmup`` critic warm-up updates first. The ratio scales linearly with ``vf_coef``; the rows
give it per unit ``vf_coef``.

``python tools/grad_ratio.py [--checkpoint DIR] [--num-envs 4] [--steps 128]`` prints JSON.
"""

from __future__ import annotations

import argparse
import json

import numpy as np
import torch

from drlth.rl.config import PPOConfig
from drlth.rl.normalize import ReturnNormalizer
from drlth.rl.ppo import (
    RolloutState,
    advantages,
    collect,
    evaluate_batch,
    gaussian_logp_entropy,
    policy_log_std,
)
from drlth.rl.storage import FrameRolloutStorage

HEAD_ONLY = ("head.actor.", "head.critic.", "log_std")


def _norm(grads) -> float:
    return float(torch.sqrt(sum((g.double() ** 2).sum() for g in grads if g is not None)))


def grad_norms(model, st: FrameRolloutStorage, cfg: PPOConfig, seed: int = 0) -> dict:
    """Gradient norms of the two terms into the shared parameters, on one minibatch of ``st``
    (GAE already filled): 8 chunks of 32 steps drawn with ``seed``."""
    chunks = st.chunks(cfg.chunk_len)
    order = np.random.default_rng(seed).permutation(len(chunks))[: 256 // cfg.chunk_len]
    b = st.chunk_batch(chunks[order], cfg.chunk_len)
    shared = [p for n, p in model.named_parameters() if not n.startswith(HEAD_ONLY)]
    encoders = [
        p for n, p in model.named_parameters() if n.startswith(("fpv_encoder.", "bev_encoder."))
    ]
    model.train()
    out = evaluate_batch(model, b)
    log_std = policy_log_std(model, out)
    logp, ent = gaussian_logp_entropy(out.mean, log_std, torch.from_numpy(b["actions"]))
    adv = torch.from_numpy(b["advantages"])
    adv = (adv - adv.mean()) / (adv.std() + 1e-8)
    ratio = torch.exp(logp - torch.from_numpy(b["logp"]))
    clip = torch.clamp(ratio, 1 - cfg.clip_range, 1 + cfg.clip_range)
    policy = -torch.min(adv * ratio, adv * clip).mean() - cfg.ent_coef * ent.mean()
    value_mse = torch.mean((torch.from_numpy(b["returns"]) - out.value) ** 2)
    g_pi = torch.autograd.grad(policy, shared + encoders, retain_graph=True, allow_unused=True)
    g_v = torch.autograd.grad(value_mse, shared + encoders, allow_unused=True)
    n = len(shared)
    return {
        "returns_std": float(np.std(st.returns)),
        "value_mse": float(value_mse),
        "policy_grad_shared": _norm(g_pi[:n]),
        "value_mse_grad_shared": _norm(g_v[:n]),
        "policy_grad_encoders": _norm(g_pi[n:]),
        "value_mse_grad_encoders": _norm(g_v[n:]),
        "ratio_shared_per_vf_coef": _norm(g_v[:n]) / _norm(g_pi[:n]),
        "ratio_encoders_per_vf_coef": _norm(g_v[n:]) / _norm(g_pi[n:]),
    }


def measure(model, env_id: str, num_envs: int, steps: int, normalize: bool, seed: int = 0):
    """One rollout from a fresh env and normaliser, then :func:`grad_norms`."""
    from drlth.envs import make_vec

    cfg = PPOConfig(n_steps=steps, chunk_len=32, minibatch_size=256)
    env = make_vec(env_id, num_envs=num_envs, seed=seed, history=1)
    obs, _ = env.reset(seed=seed)
    st = FrameRolloutStorage(num_envs, steps, 6, obs["fpv"].shape[2:], obs["bev"].shape[2:])
    norm = ReturnNormalizer(num_envs, cfg.gamma) if normalize else None
    gen = torch.Generator().manual_seed(seed)
    last, episodes = collect(env, model, st, RolloutState.start(obs, 6), cfg.gamma, gen, 1, norm)
    env.close()
    advantages(st, last, cfg)
    r = grad_norms(model, st, cfg, seed)
    r.update(normalize_returns=normalize, return_scale=norm.scale if norm else 1.0)
    r["episodes"] = len(episodes)
    return r


def measure_after_warmup(
    checkpoint: str, env_id: str, num_envs: int, steps: int, warmup: int, seed: int, out_dir
):
    """The trainer's own start from ``checkpoint`` (normalised returns, ``warmup`` critic
    warm-up updates), then :func:`grad_norms` on the next rollout."""
    from drlth.config import load_dataclass
    from drlth.rl.config import TrainConfig
    from drlth.rl.trainer import Trainer

    cfg = load_dataclass(
        TrainConfig,
        {
            "seed": seed,
            "num_envs": num_envs,
            "init_weights": checkpoint,
            "critic_warmup_updates": warmup,
            "torch_threads": 1,
            "ppo": {"n_steps": steps, "chunk_len": 32, "minibatch_size": 256},
            "curriculum": {"stages": [env_id]},
            "log": {"progress_bar": False, "tensorboard": False, "csv": False},
        },
    )
    tr = Trainer.create(cfg, out_dir)
    value_mse = [tr.train_update()["value_loss"] for _ in range(warmup)]
    last, _episodes = collect(
        tr.env, tr.model, tr.storage, tr.state, cfg.ppo.gamma, tr.torch_gen, 1, tr.normalizer
    )
    advantages(tr.storage, last, cfg.ppo)
    r = grad_norms(tr.model, tr.storage, cfg.ppo, seed)
    r.update(normalize_returns=True, return_scale=tr.normalizer.scale, warmup_value_loss=value_mse)
    tr.close()
    return r


def main(argv: list[str] | None = None) -> int:
    """Command line (module docstring)."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--checkpoint", help="start from this network (default: a random init)")
    ap.add_argument("--env", default="DRLTH/Town02-Stage1-v0")
    ap.add_argument("--num-envs", type=int, default=4)
    ap.add_argument("--steps", type=int, default=128)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--warmup", type=int, default=5, help="critic warm-up updates (checkpoint)")
    a = ap.parse_args(argv)
    torch.set_num_threads(1)
    from drlth.models import ModelConfig, build_model
    from drlth.models.checkpoint import load_model
    from drlth.sim import set_numba_threads

    set_numba_threads(1)
    rows = []
    for normalize in (False, True):
        if a.checkpoint:
            model = load_model(a.checkpoint)
        else:
            torch.manual_seed(a.seed)
            model = build_model(ModelConfig())
        r = measure(model, a.env, a.num_envs, a.steps, normalize, a.seed)
        r["start"] = a.checkpoint or "random init"
        rows.append(r)
        print(json.dumps(r), flush=True)
    if a.checkpoint and a.warmup:
        import tempfile

        with tempfile.TemporaryDirectory() as d:
            r = measure_after_warmup(
                a.checkpoint, a.env, a.num_envs, a.steps, a.warmup, a.seed, f"{d}/run"
            )
        r["start"] = f"{a.checkpoint} + {a.warmup} critic warm-up updates"
        rows.append(r)
        print(json.dumps(r), flush=True)
    summary = {}
    for r, tag in zip(rows, ("raw", "normalised", "normalised_warmup")):
        for part in ("shared", "encoders"):
            summary[f"{tag}_{part}_ratio_at_vf1"] = r[f"ratio_{part}_per_vf_coef"]
    print(json.dumps(summary))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
