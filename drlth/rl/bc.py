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
``runs/bc/model`` (``config.json`` + ``model.safetensors``). The one-command recipe
(:mod:`drlth.rl.recipe`) calls the same functions: :func:`collect_demos`, :func:`fit_bc`,
:func:`dagger_student`, and keeps the data sets with :func:`save_demos` / :func:`load_demos`
(``.npz`` read with ``allow_pickle=False``).
"""

from __future__ import annotations

import argparse
import json
import os
import time
import uuid
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

from drlth.errors import CheckpointError
from drlth.rl.alloc import keep_freed_memory
from drlth.rl.augment import mirror_batch
from drlth.rl.ppo import action_bounds, evaluate_batch
from drlth.rl.storage import FrameRolloutStorage, compute_gae
from drlth.rl.vecinfo import final_info_value

__all__ = [
    "BatchedStudent",
    "collect_demos",
    "dagger_student",
    "fit_bc",
    "load_demos",
    "save_demos",
]

#: Arrays of a FrameRolloutStorage that a demonstrations file holds.
DEMO_ARRAYS = ("fpv", "bev", "age", "velocity", "goal", "actions", "rewards", "dones", "returns")


def collect_demos(
    env,
    expert_factory,
    n_steps: int,
    noise_std: tuple[float, float] = (0.2, 0.2),
    seed: int = 0,
    gamma: float = 0.99,
    teacher=None,
    student_factory=None,
    student=None,
    history: int = 6,
    progress: Callable[[int], None] | None = None,
) -> tuple[FrameRolloutStorage, dict]:
    """Run ``expert`` (+ noise) in a VectorEnv (history 1) for ``n_steps`` steps per env.

    :param expert_factory: ``() -> Policy`` (one per env; ``act(obs_row) -> (2,)``).
    :param noise_std: std of the Gaussian noise added to (v, w) before the env step.
    :param teacher: a batched teacher (``act() -> [E, 2]``, e.g.
        :class:`drlth.rl.teacher.PrivilegedTeacher`) used instead of ``expert_factory``.
    :param student_factory: ``() -> Policy`` (one per env): when given, the *student's*
        action (+ noise) is executed and the teacher's is the label (DAgger, Ross et al.
        2011), so the data covers the states the student drives into.
    :param student: a batched student instead (:class:`BatchedStudent`: ``act(obs) -> [E, 2]``,
        ``episodes_ended(rows)``), one network call per step for all envs.
    :param history: T of the storage's windows (the network's history).
    :param progress: called with the env steps of each step (a progress bar's ``update``).
    :returns: (storage with obs, ``actions`` = clean expert labels, ``returns`` = discounted
        returns of the executed actions; summary dict: episodes, success rate, seconds).
    """
    rng = np.random.default_rng(seed)
    obs, _ = env.reset(seed=seed)
    E = env.num_envs
    experts = [expert_factory() for _ in range(E)] if teacher is None else []
    students = [student_factory() for _ in range(E)] if student_factory is not None else []
    st = FrameRolloutStorage(E, n_steps, history, obs["fpv"].shape[2:], obs["bev"].shape[2:])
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
        if student is not None:
            base = np.asarray(student.act(obs), np.float32)
        elif students:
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
            if student is not None:
                student.episodes_ended(rows)
            for e in rows:
                if experts:
                    experts[e].reset()
                if students:
                    students[e].reset()
        age = np.where(done, 0, age + 1)
        if progress is not None:
            progress(E)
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
    progress: Callable[[int], None] | None = None,
    deadline: float | None = None,
    mirror: float = 0.0,
) -> list[dict]:
    """Fit mean and value of ``model`` to the labels in ``st`` (module docstring's loss).

    :param st: one storage or a list of them (DAgger's aggregated data sets).
    :param progress: called with 1 after each minibatch (a progress bar's ``update``).
    :param deadline: a ``time.perf_counter()`` value: no epoch starts after it (the first
        always runs).
    :param mirror: probability that a chunk of a minibatch is mirrored left to right
        (:func:`drlth.rl.augment.mirror_batch`); 0 (the default) draws nothing from the
        seed's generator, so a fit without it is the same as before the option existed.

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
        if ep > 0 and deadline is not None and t0 >= deadline:
            break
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
            if mirror > 0.0:
                mirror_batch(b, rng.random(len(ch)) < mirror)
            out = evaluate_batch(model, b)
            dev = out.mean.device
            da = (out.mean - torch.from_numpy(b["actions"]).to(dev)) ** 2  # [B, 2]
            dv = (out.value - torch.from_numpy(b["returns"]).to(dev)) ** 2  # [B]
            loss = (da / a_var.to(dev)).mean() + dv.mean() / g_var
            opt.zero_grad(set_to_none=True)
            loss.backward()
            torch.nn.utils.clip_grad_norm_(model.parameters(), 1.0)
            opt.step()
            a_err += da.mean().item()
            v_err += dv.mean().item()
            n += 1
            if progress is not None:
                progress(1)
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


class BatchedStudent:
    """The deterministic policy (mean action) of ``model`` for all ``E`` envs of a VectorEnv
    at once, with the incremental encoder's windows as in validation
    (:mod:`drlth.rl.validation`): one network call per step instead of ``E``.

    :param model: a ``drlth.models`` network (any device).
    :param num_envs: E.
    :param history: T of the model's windows.
    :param threads: torch threads while acting.
    """

    def __init__(self, model: torch.nn.Module, num_envs: int, history: int, threads: int = 1):
        from drlth.history import FrameHistory

        self.model = model.eval()
        self.threads = threads
        p = next(model.parameters(), None)
        self.device = p.device if p is not None else torch.device("cpu")
        self.fr, self.fl = FrameHistory(history), FrameHistory(history)
        self.new_ep = np.ones(num_envs, bool)  # the next frame starts an episode

    def act(self, obs: dict[str, np.ndarray]) -> np.ndarray:
        """Mean actions [E, 2] of the observations (newest frame of each env)."""
        from drlth.rl.ppo import torch_threads

        dev = self.device

        def t(x):
            return torch.from_numpy(np.ascontiguousarray(x)).to(dev)

        with torch_threads(self.threads), torch.inference_mode():
            fr, fl = self.model.encode(t(obs["fpv"][:, -1]), t(obs["bev"][:, -1]))
            out = self.model.forward_features(
                self.fr.push(fr, self.new_ep),
                self.fl.push(fl, self.new_ep),
                t(obs["velocity"]),
                t(obs["goal"]),
            )
        self.new_ep[:] = False
        return out.mean.float().cpu().numpy()

    def episodes_ended(self, rows: np.ndarray) -> None:
        """Envs ``rows`` start a new episode with their next observation."""
        self.new_ep[rows] = True


def dagger_student(model: torch.nn.Module, threads: int = 1) -> Callable[[], object]:
    """A ``student_factory`` for :func:`collect_demos`: one deterministic
    :class:`~drlth.rl.policy.TrainedPolicy` of ``model`` (on the CPU) per env."""
    from drlth.rl.policy import TrainedPolicy

    return lambda: TrainedPolicy(model, threads=threads)


def save_demos(st: FrameRolloutStorage, path: str | Path, summary: dict | None = None) -> Path:
    """Write a data set to ``path`` (``.npz``, compressed; no object arrays), atomically
    (a temporary sibling, fsync'ed, then renamed).

    :param summary: JSON-able dict stored beside the arrays (episodes, success rate...).
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    arrays = {k: np.ascontiguousarray(getattr(st, k)) for k in DEMO_ARRAYS}
    arrays["history"] = np.array(st.history, np.int64)
    arrays["summary_json"] = np.frombuffer(json.dumps(summary or {}).encode(), np.uint8)
    tmp = path.with_name(f".{path.name}.tmp-{uuid.uuid4().hex[:8]}")
    try:
        with open(tmp, "wb") as f:
            np.savez_compressed(f, **arrays)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    finally:
        tmp.unlink(missing_ok=True)
    return path


def load_demos(path: str | Path) -> tuple[FrameRolloutStorage, dict]:
    """Read a data set of :func:`save_demos` (never unpickles).

    :raises CheckpointError: a missing, unreadable or incomplete file.
    """
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as z:
            data = {k: z[k] for k in z.files}
    except (OSError, ValueError) as exc:
        raise CheckpointError(f"demonstrations {path} cannot be read: {exc}") from None
    missing = [k for k in (*DEMO_ARRAYS, "history") if k not in data]
    if missing:
        raise CheckpointError(f"demonstrations {path} lack the array(s) {', '.join(missing)}")
    S, E = data["age"].shape
    st = FrameRolloutStorage(
        E, S, int(data["history"]), data["fpv"].shape[2:], data["bev"].shape[2:]
    )
    for k in DEMO_ARRAYS:
        if getattr(st, k).shape != data[k].shape:
            raise CheckpointError(
                f"demonstrations {path}: {k} has shape {data[k].shape}, expected "
                f"{getattr(st, k).shape}"
            )
        getattr(st, k)[...] = data[k]
    summary = json.loads(bytes(data.get("summary_json", np.zeros(0, np.uint8))) or b"{}")
    return st, summary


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
                student_factory=dagger_student(student, threads=a.threads),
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
