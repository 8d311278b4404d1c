"""Behaviour-cloning warm start from a planner (*decision*, not in the paper).

The paper trains DRL-TH from scratch with PPO on an RTX 4090. On a shared 2-core
CPU with a 90-minute budget, PPO from scratch does not get past leaving the road
(docs/TRAINING.md has the numbers), so the shipped policy starts from a network
that imitates the route follower (:class:`drlth.planners.route.RouteFollower`,
which reads only the ``goal`` observation that DRL-TH also gets), then PPO
fine-tunes it on the paper's reward (``TrainConfig.init_weights``).

Demonstrations follow DART (Laskey et al. 2017): the executed action is the
planner's plus Gaussian noise, the label is the planner's clean action, so the
data covers the states the learner drifts into. Frames go into a
:class:`~drlth.rl.storage.FrameRolloutStorage`, and the network is fitted with
the same frame-aware chunk minibatches as the PPO update.

Loss per minibatch (both terms divided by their label variance over the data, floored at 0.01):
``mean((mu - a*)^2) / var(a*) + mean((V - G)^2) / var(G)``, with ``G`` the
discounted return of the executed demonstrations (``gamma`` = PPO's, cut at the
end of the recording); fitting V too gives PPO a useful critic from its first
update.

``python -m drlth.rl.bc --env DRLTH/Town02-Stage1-v0 --out runs/bc`` writes
``runs/bc/model`` (``config.json`` + ``model.safetensors``).
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
import torch

from drlth.rl.ppo import ACTION_HIGH, ACTION_LOW, evaluate_batch
from drlth.rl.storage import FrameRolloutStorage, compute_gae
from drlth.rl.vecinfo import final_info_value

__all__ = ["collect_demos", "fit_bc"]


def collect_demos(
    env,
    expert_factory,
    n_steps: int,
    noise_std: tuple[float, float] = (0.2, 0.2),
    seed: int = 0,
    gamma: float = 0.99,
) -> tuple[FrameRolloutStorage, dict]:
    """Run ``expert`` (+ noise) in a VectorEnv (history 1) for ``n_steps`` steps per env.

    :param expert_factory: ``() -> Policy`` (one per env; ``act(obs_row) -> (2,)``).
    :param noise_std: std of the Gaussian noise added to (v, w) before the env step.
    :returns: (storage with obs, ``actions`` = clean expert labels, ``returns`` = discounted
        returns of the executed actions; summary dict: episodes, success rate, seconds).
    """
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    E = env.num_envs
    experts = [expert_factory() for _ in range(E)]
    st = FrameRolloutStorage(E, n_steps, 6, obs["fpv"].shape[2:], obs["bev"].shape[2:])
    age = np.zeros(E, np.int64)
    succ, n_ep = 0, 0
    t0 = time.perf_counter()
    for t in range(n_steps):
        st.put_obs(t, obs, age)
        label = np.stack(
            [
                experts[e].act({"goal": obs["goal"][e], "velocity": obs["velocity"][e]})
                for e in range(E)
            ]
        ).astype(np.float32)
        act = np.clip(label + rng.normal(0.0, noise_std, (E, 2)), ACTION_LOW, ACTION_HIGH)
        obs, rew, term, trunc, info = env.step(act.astype(np.float32))
        done = np.asarray(term, bool) | np.asarray(trunc, bool)
        st.put_step(t, label, np.zeros(E), np.zeros(E), np.asarray(rew, np.float32), done)
        rows = np.flatnonzero(done)
        if rows.size:
            succ += int(np.sum(final_info_value(info, "is_success", rows, False).astype(bool)))
            n_ep += rows.size
            for e in rows:
                experts[e].reset()
        age = np.where(done, 0, age + 1)
    _, st.returns[:] = compute_gae(
        st.rewards, np.zeros_like(st.rewards), st.dones, np.zeros(E, np.float32), gamma, 1.0
    )
    summary = {
        "samples": E * n_steps,
        "episodes": n_ep,
        "success_rate": succ / n_ep if n_ep else float("nan"),
        "seconds": time.perf_counter() - t0,
    }
    return st, summary


def fit_bc(
    model: torch.nn.Module,
    st: FrameRolloutStorage,
    epochs: int = 3,
    lr: float = 5e-4,
    chunk_len: int = 32,
    minibatch_size: int = 256,
    seed: int = 0,
    log=print,
) -> list[dict]:
    """Fit mean and value of ``model`` to the labels in ``st`` (module docstring's loss).

    :returns: one dict per epoch (mean action MSE, value MSE, seconds).
    """
    rng = np.random.default_rng(seed)
    opt = torch.optim.Adam(model.parameters(), lr=lr, eps=1e-5)
    a_var = torch.from_numpy(np.maximum(st.actions.reshape(-1, 2).var(0), 1e-2))  # [2]
    g_var = float(max(st.returns.var(), 1e-2))
    chunks = st.chunks(chunk_len)
    per_mb = minibatch_size // chunk_len
    hist = []
    model.train()
    for ep in range(epochs):
        t0 = time.perf_counter()
        order = rng.permutation(len(chunks))
        a_err, v_err, n = 0.0, 0.0, 0
        for s in range(0, len(order), per_mb):
            b = st.chunk_batch(chunks[order[s : s + per_mb]], chunk_len)
            out = evaluate_batch(model, b)
            da = (out.mean - torch.from_numpy(b["actions"])) ** 2  # [B, 2]
            dv = (out.value - torch.from_numpy(b["returns"])) ** 2  # [B]
            loss = (da / a_var).mean() + dv.mean() / g_var
            opt.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
            opt.step()
            a_err += da.mean().item()
            v_err += dv.mean().item()
            n += 1
        row = {
            "epoch": ep + 1,
            "action_mse": a_err / n,
            "value_mse": v_err / n,
            "seconds": time.perf_counter() - t0,
        }
        hist.append(row)
        log(json.dumps(row))
    model.eval()
    return hist


def main(argv: list[str] | None = None) -> int:
    """Command line (module docstring)."""
    ap = argparse.ArgumentParser(description="behaviour-cloning warm start from a planner")
    ap.add_argument("--env", default="DRLTH/Town02-Stage1-v0")
    ap.add_argument("--num-envs", type=int, default=8)
    ap.add_argument("--steps", type=int, default=4096, help="steps per env")
    ap.add_argument("--epochs", type=int, default=3)
    ap.add_argument("--lr", type=float, default=5e-4)
    ap.add_argument("--log-std", type=float, default=-1.5, help="log-std written to the model")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--out", default="runs/bc")
    a = ap.parse_args(argv)
    from drlth.envs import make_vec
    from drlth.models import ModelConfig, build_model
    from drlth.models.checkpoint import save_model
    from drlth.planners.route import RouteFollower

    torch.set_num_threads(a.threads)
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    env = make_vec(a.env, num_envs=a.num_envs, seed=a.seed, history=1)
    st, summary = collect_demos(env, RouteFollower, a.steps, seed=a.seed)
    env.close()
    print(json.dumps({"demos": summary}), flush=True)
    torch.manual_seed(a.seed)
    model = build_model(ModelConfig(name="drlth", log_std_init=a.log_std))
    hist = fit_bc(model, st, epochs=a.epochs, lr=a.lr, seed=a.seed)
    save_model(model, out / "model")
    (out / "bc.json").write_text(
        json.dumps({"args": vars(a), "demos": summary, "epochs": hist}, indent=2)
    )
    print(out / "model")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
