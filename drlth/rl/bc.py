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

from drlth.rl.alloc import keep_freed_memory
from drlth.rl.ppo import action_bounds, evaluate_batch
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
    teacher=None,
    student_factory=None,
) -> tuple[FrameRolloutStorage, dict]:
    """Run ``expert`` (+ noise) in a VectorEnv (history 1) for ``n_steps`` steps per env.

    :param expert_factory: ``() -> Policy`` (one per env; ``act(obs_row) -> (2,)``).
    :param noise_std: std of the Gaussian noise added to (v, w) before the env step.
    :param teacher: a batched teacher (``act() -> [E, 2]``, e.g.
        :class:`drlth.rl.teacher.PrivilegedTeacher`) used instead of ``expert_factory``.
    :param student_factory: ``() -> Policy`` (one per env): when given, the *student's*
        action (+ noise) is executed and the teacher's is the label (DAgger, Ross et al.
        2011), so the data covers the states the student drives into.
    :returns: (storage with obs, ``actions`` = clean expert labels, ``returns`` = discounted
        returns of the executed actions; summary dict: episodes, success rate, seconds).
    """
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    E = env.num_envs
    experts = [expert_factory() for _ in range(E)] if teacher is None else []
    students = [student_factory() for _ in range(E)] if student_factory is not None else []
    st = FrameRolloutStorage(E, n_steps, 6, obs["fpv"].shape[2:], obs["bev"].shape[2:])
    age = np.zeros(E, np.int64)
    low, high = action_bounds(env)
    succ, n_ep = 0, 0
    t0 = time.perf_counter()
    for t in range(n_steps):
        st.put_obs(t, obs, age)
        if teacher is not None:
            label = np.asarray(teacher.act(), np.float32)
        else:
            label = np.stack(
                [
                    experts[e].act({"goal": obs["goal"][e], "velocity": obs["velocity"][e]})
                    for e in range(E)
                ]
            ).astype(np.float32)
        base = label
        if students:
            base = np.stack(
                [students[e].act({k: obs[k][e] for k in students[e].obs_keys}) for e in range(E)]
            ).astype(np.float32)
        act = np.clip(base + rng.normal(0.0, noise_std, (E, 2)), low, high)
        obs, rew, term, trunc, info = env.step(act.astype(np.float32))
        done = np.asarray(term, bool) | np.asarray(trunc, bool)
        st.put_step(t, label, np.zeros(E), np.zeros(E), np.asarray(rew, np.float32), done)
        rows = np.flatnonzero(done)
        if rows.size:
            succ += int(np.sum(final_info_value(info, "is_success", rows, False).astype(bool)))
            n_ep += rows.size
            for e in rows:
                if experts:
                    experts[e].reset()
                if students:
                    students[e].reset()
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

    :param st: one storage or a list of them (DAgger's aggregated data sets).

    :returns: one dict per epoch (mean action MSE, value MSE, seconds).
    """
    rng = np.random.default_rng(seed)
    opt = torch.optim.Adam(model.parameters(), lr=lr, eps=1e-5)
    stores = list(st) if isinstance(st, (list, tuple)) else [st]
    all_a = np.concatenate([x.actions.reshape(-1, 2) for x in stores])
    all_g = np.concatenate([x.returns.reshape(-1) for x in stores])
    a_var = torch.from_numpy(np.maximum(all_a.var(0), 1e-2))  # [2]
    g_var = float(max(all_g.var(), 1e-2))
    per_mb = minibatch_size // chunk_len
    hist = []
    model.train()
    for ep in range(epochs):
        t0 = time.perf_counter()
        # shuffle the chunks of each storage; minibatches never mix storages, and their
        # order is shuffled too when there are several
        groups = []
        for i, x in enumerate(stores):
            ch = x.chunks(chunk_len)
            ch = ch[rng.permutation(len(ch))]
            groups += [(i, ch[j : j + per_mb]) for j in range(0, len(ch), per_mb)]
        order = range(len(groups)) if len(stores) == 1 else rng.permutation(len(groups))
        a_err, v_err, n = 0.0, 0.0, 0
        for g in order:
            i, ch = groups[g]
            b = stores[i].chunk_batch(ch, chunk_len)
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
    ap.add_argument(
        "--teacher",
        choices=("privileged", "route"),
        default="privileged",
        help="privileged: drlth.rl.teacher (reads the simulator state); route: RouteFollower",
    )
    ap.add_argument("--noise", type=float, nargs=2, default=(0.2, 0.2), help="DART noise std")
    ap.add_argument(
        "--dagger",
        metavar="POLICY",
        nargs="+",
        help="DAgger rounds: run each policy (a model or checkpoint directory, the previous "
        "rounds' results in order) with the teacher's labels, then fit the last one (its "
        "weights as the start) on the teacher's and all students' data",
    )
    ap.add_argument(
        "--dagger-steps", type=int, nargs="+", default=[4096], help="student steps per env"
    )
    ap.add_argument("--dagger-noise", type=float, nargs=2, default=(0.05, 0.05))
    a = ap.parse_args(argv)
    if a.dagger and a.teacher != "privileged":
        ap.error("--dagger needs --teacher privileged")
    from drlth.envs import make_vec
    from drlth.models import ModelConfig, build_model
    from drlth.models.checkpoint import save_model
    from drlth.planners.route import RouteFollower

    torch.set_num_threads(a.threads)
    keep_freed_memory()
    from drlth.sim import set_numba_threads

    set_numba_threads(1)  # see TrainConfig.sim_threads
    out = Path(a.out)
    out.mkdir(parents=True, exist_ok=True)
    env = make_vec(a.env, num_envs=a.num_envs, seed=a.seed, history=1)
    teacher = None
    from drlth.rl.teacher import PrivilegedTeacher

    if a.teacher == "privileged":
        teacher = PrivilegedTeacher(env)
    st, summary = collect_demos(
        env, RouteFollower, a.steps, noise_std=tuple(a.noise), seed=a.seed, teacher=teacher
    )
    print(json.dumps({"demos": summary}), flush=True)
    data, record = st, {"args": vars(a), "demos": summary}
    torch.manual_seed(a.seed)
    if a.dagger:
        from drlth.models.checkpoint import load_model
        from drlth.rl.policy import TrainedPolicy

        steps = list(a.dagger_steps) + [a.dagger_steps[-1]] * (len(a.dagger) - len(a.dagger_steps))
        data, record["student"] = [st], []
        for r, (path, n) in enumerate(zip(a.dagger, steps), start=1):
            student = load_model(path)
            st_r, summary_r = collect_demos(
                env,
                RouteFollower,
                n,
                noise_std=tuple(a.dagger_noise),
                seed=a.seed + 10_000 * r,
                teacher=PrivilegedTeacher(env),
                student_factory=lambda m=student: TrainedPolicy(m, threads=a.threads),
            )
            print(json.dumps({"student": path, **summary_r}), flush=True)
            data.append(st_r)
            record["student"].append({"policy": path, **summary_r})
        model = student.train()  # the last round's policy is fitted on all the data
        with torch.no_grad():
            model.log_std.fill_(a.log_std)
    else:
        model = build_model(ModelConfig(name="drlth", log_std_init=a.log_std))
    env.close()
    hist = fit_bc(model, data, epochs=a.epochs, lr=a.lr, seed=a.seed)
    save_model(model, out / "model")
    record["epochs"] = hist
    (out / "bc.json").write_text(json.dumps(record, indent=2))
    print(out / "model")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
