"""RGL training: imitation warm start from a classical planner, then DQN-style value learning.

1. **Demonstrations** (:func:`collect_demonstrations`): a ``drlth.planners`` planner (DWA or
   ORCA) drives the vector env; every decision-period block (``action_repeat`` control steps
   from the episode start) gives a state and its block reward R_j.
2. **Imitation** (:func:`imitate`): V(s_j) regressed (MSE, Adam) on the discounted
   returns :math:`G_j = R_j + \\bar\\gamma G_{j+1}` of the demonstrations (RGL / CrowdNav's
   warm start). Blocks of unfinished episodes within ``horizon`` blocks of the cut are dropped.
3. **Value learning** (:func:`RGLTrainer.train`): act by lookahead, epsilon-greedy; replay of
   (s, R, s', terminated); target :math:`y = R + \\bar\\gamma V_{target}(s')(1 - d)`; the target
   network is copied every ``target_update`` decisions (RGL's DQN-style value learning).

The env is the same one PPO trains on (``drlth.envs.make_vec``), with ``extra_obs``
``agents`` (and ``ranges`` for the demonstrator).
"""

from __future__ import annotations

import copy
import csv
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch

import drlth
from drlth.config import dump_yaml, to_dict
from drlth.models.baselines.rgl import RGLNetwork
from drlth.rl.rgl.config import RGLConfig
from drlth.rl.rgl.lookahead import action_set, select_actions, to_torch
from drlth.rl.rgl.policy import ALGO, _robot_kw
from drlth.rl.rgl.state import GraphState, featurize

EnvFactory = Callable[..., Any]
PlannerFactory = Callable[[str], Any]


def default_env_factory(env_id: str, num_envs: int, seed: int, **kwargs):
    """``drlth.envs.make_vec`` with single frames and the keys RGL and the planners read."""
    from drlth.envs import make_vec

    return make_vec(
        env_id, num_envs=num_envs, seed=seed, history=1, extra_obs=("ranges", "agents"), **kwargs
    )


def default_planner_factory(name: str):
    """A classical planner from ``drlth.planners``."""
    from drlth.planners import make_planner

    return make_planner(name)


class Replay:
    """Ring buffer of transitions (s, R, s', terminated) of graph states, numpy."""

    def __init__(self, capacity: int, nodes: int, robot_dim: int = 9) -> None:
        self.capacity, self.size, self.pos = capacity, 0, 0
        self.s = _alloc(capacity, nodes, robot_dim)
        self.s2 = _alloc(capacity, nodes, robot_dim)
        self.r = np.zeros(capacity, np.float32)
        self.term = np.zeros(capacity, np.float32)

    def add(self, s: GraphState, r: np.ndarray, s2: GraphState, term: np.ndarray) -> None:
        """Append B transitions."""
        for i in range(len(r)):
            p = self.pos
            for buf, st in ((self.s, s), (self.s2, s2)):
                buf["robot"][p], buf["nodes"][p], buf["mask"][p] = (
                    st.robot[i],
                    st.nodes[i],
                    st.mask[i],
                )
            self.r[p], self.term[p] = r[i], term[i]
            self.pos = (p + 1) % self.capacity
            self.size = min(self.size + 1, self.capacity)

    def sample(self, n: int, rng: np.random.Generator) -> dict[str, torch.Tensor]:
        """A random minibatch of n transitions as tensors."""
        idx = rng.integers(0, self.size, n)
        out = {f"s_{k}": torch.from_numpy(v[idx]) for k, v in self.s.items()}
        out.update({f"s2_{k}": torch.from_numpy(v[idx]) for k, v in self.s2.items()})
        out["r"] = torch.from_numpy(self.r[idx])
        out["term"] = torch.from_numpy(self.term[idx])
        return out


def _alloc(n: int, nodes: int, robot_dim: int) -> dict[str, np.ndarray]:
    return {
        "robot": np.zeros((n, robot_dim), np.float32),
        "nodes": np.zeros((n, nodes, 5), np.float32),
        "mask": np.zeros((n, nodes), bool),
    }


def _rows(obs: dict[str, np.ndarray], rows: np.ndarray) -> dict[str, np.ndarray]:
    return {k: np.asarray(v)[rows] for k, v in obs.items()}


def _final_obs(info: dict, rows: np.ndarray) -> dict[str, np.ndarray]:
    """Stack ``info['final_obs']`` of ``rows`` (an object array of dicts or a dict of arrays)."""
    fo = info["final_obs"]
    if isinstance(fo, dict):
        return {k: np.asarray(v)[rows] for k, v in fo.items()}
    return {k: np.stack([np.asarray(fo[r][k]) for r in rows]) for k in fo[rows[0]]}


def _final_value(info: dict, key: str, rows: np.ndarray, default):
    fi = info.get("final_info")
    if fi is None:
        return [default] * len(rows)
    if isinstance(fi, dict):
        return [np.asarray(fi.get(key, [default] * (max(rows) + 1)))[r] for r in rows]
    return [fi[r].get(key, default) for r in rows]


def collect_demonstrations(
    cfg: RGLConfig, env_factory: EnvFactory, planner_factory: PlannerFactory
) -> tuple[GraphState, np.ndarray, dict[str, float]]:
    """Run the demonstrator for ``cfg.imitation.env_steps`` control steps.

    :returns: (states of the kept blocks, their discounted returns G [K], stats).
    """
    a, E = cfg.act, cfg.num_envs
    env = env_factory(cfg.env_id, E, cfg.seed + 7777, **dict(cfg.env_kwargs))
    obs, _ = env.reset(seed=cfg.seed + 7777)
    planners = [planner_factory(cfg.imitation.planner) for _ in range(E)]
    for i, p in enumerate(planners):
        p.reset(cfg.seed + i)
    kw = _robot_kw(a)
    ep_states: list[list[GraphState]] = [[] for _ in range(E)]
    ep_rewards: list[list[float]] = [[] for _ in range(E)]
    age = np.zeros(E, np.int64)
    kept_s: list[GraphState] = []
    kept_g: list[float] = []
    outcomes: list[str] = []
    horizon = int(np.ceil(np.log(0.05) / np.log(a.gamma_bar)))  # gamma_bar^h < 5 %

    def flush(e: int, finished: bool) -> None:
        R = ep_rewards[e]
        G, g = np.zeros(len(R)), 0.0
        for j in range(len(R) - 1, -1, -1):
            g = R[j] + a.gamma_bar * g
            G[j] = g
        n = len(R) if finished else max(0, len(R) - horizon)
        kept_s.extend(ep_states[e][:n])
        kept_g.extend(G[:n].tolist())
        ep_states[e], ep_rewards[e] = [], []

    steps = max(1, cfg.imitation.env_steps // E)
    for _ in range(steps):
        block = age % a.action_repeat == 0
        if block.any():
            st = featurize(_rows(obs, np.flatnonzero(block)), a.edge_rays, **kw)
            for i, e in enumerate(np.flatnonzero(block)):
                ep_states[e].append(
                    GraphState(st.robot[i], st.nodes[i], st.mask[i], st.goal[i], st.vel[i])
                )
                ep_rewards[e].append(0.0)
        acts = np.stack([planners[e].act({k: v[e] for k, v in obs.items()}) for e in range(E)])
        obs, rew, term, trunc, info = env.step(acts.astype(np.float32))
        for e in range(E):
            ep_rewards[e][-1] += float(rew[e])
        done = np.asarray(term, bool) | np.asarray(trunc, bool)
        rows = np.flatnonzero(done)
        if rows.size:
            outs = _final_value(info, "outcome", rows, "")
            for e, o in zip(rows, outs):
                flush(int(e), finished=bool(term[e]))
                outcomes.append(str(o))
                planners[e].reset(cfg.seed + 1000 + len(outcomes))
        age = np.where(done, 0, age + 1)
    for e in range(E):
        flush(e, finished=False)
    env.close()
    stats = {
        "demo_episodes": float(len(outcomes)),
        "demo_success": float(np.mean([o == "success" for o in outcomes])) if outcomes else 0.0,
        "demo_samples": float(len(kept_g)),
    }
    if not kept_s:
        return (
            GraphState(*(np.zeros((0,) + x.shape[1:], x.dtype) for x in _empty_like(cfg))),
            np.zeros(0, np.float32),
            stats,
        )
    stacked = GraphState(*(np.stack([getattr(s, k) for s in kept_s]) for k in _FIELDS))
    return stacked, np.asarray(kept_g, np.float32), stats


_FIELDS = ("robot", "nodes", "mask", "goal", "vel")


def _empty_like(cfg: RGLConfig):
    n = 32 + cfg.act.edge_rays
    return (
        np.zeros((1, 9), np.float32),
        np.zeros((1, n, 5), np.float32),
        np.zeros((1, n), bool),
        np.zeros((1, 2), np.float32),
        np.zeros((1, 2), np.float32),
    )


def imitate(
    net: RGLNetwork,
    states: GraphState,
    returns: np.ndarray,
    cfg: RGLConfig,
    rng: np.random.Generator,
) -> list[float]:
    """Regress V on demonstration returns; returns the mean loss of each epoch."""
    c = cfg.imitation
    opt = torch.optim.Adam(net.parameters(), lr=c.learning_rate)
    robot, nodes = torch.from_numpy(states.robot), torch.from_numpy(states.nodes)
    mask, target = torch.from_numpy(states.mask), torch.from_numpy(returns)
    losses = []
    n = len(returns)
    for _ in range(c.epochs if n else 0):
        order = rng.permutation(n)
        tot = 0.0
        for s in range(0, n, c.batch_size):
            i = torch.from_numpy(order[s : s + c.batch_size])
            loss = torch.nn.functional.mse_loss(net.value(robot[i], nodes[i], mask[i]), target[i])
            opt.zero_grad(set_to_none=True)
            loss.backward()
            opt.step()
            tot += loss.item() * len(i)
        losses.append(tot / n)
    return losses


class RGLTrainer:
    """One RGL run in ``run_dir``: demonstrations, imitation, value learning, checkpoint.

    :param env_factory: ``(env_id, num_envs, seed, **env_kwargs) -> VectorEnv`` giving
        ``goal``, ``velocity``, ``agents``, ``bev`` (and ``ranges`` for the demonstrator).
    :param planner_factory: ``name -> planner`` of the demonstrator.
    """

    def __init__(
        self,
        cfg: RGLConfig,
        run_dir: str | Path,
        env_factory: EnvFactory | None = None,
        planner_factory: PlannerFactory | None = None,
    ) -> None:
        self.cfg = cfg
        self.run_dir = Path(run_dir)
        self.env_factory = env_factory or default_env_factory
        self.planner_factory = planner_factory or default_planner_factory
        if cfg.torch_threads:
            torch.set_num_threads(cfg.torch_threads)
        with torch.random.fork_rng():
            torch.manual_seed(cfg.seed)
            self.net = RGLNetwork(cfg.net)
        self.target = copy.deepcopy(self.net)
        self.optimizer = torch.optim.Adam(self.net.parameters(), lr=cfg.rl.learning_rate)
        self.rng = np.random.default_rng(cfg.seed)
        self.actions = torch.from_numpy(action_set(cfg.act))
        self.rows: list[dict[str, float]] = []
        self.env_steps = 0
        self.decisions = 0

    def warm_start(self) -> dict[str, float]:
        """Demonstrations + imitation; the target network starts from the result."""
        t0 = time.perf_counter()
        states, returns, stats = collect_demonstrations(
            self.cfg, self.env_factory, self.planner_factory
        )
        losses = imitate(self.net, states, returns, self.cfg, self.rng)
        self.target.load_state_dict(self.net.state_dict())
        stats.update(
            il_loss_first=losses[0] if losses else float("nan"),
            il_loss_last=losses[-1] if losses else float("nan"),
            il_seconds=time.perf_counter() - t0,
        )
        return stats

    def epsilon(self, decision: int, total: int) -> float:
        """Linear decay from epsilon_start to epsilon_end over the first fraction of decisions."""
        c = self.cfg.rl
        span = max(1.0, c.epsilon_decay_fraction * total)
        f = min(1.0, decision / span)
        return c.epsilon_start + f * (c.epsilon_end - c.epsilon_start)

    def _learn(self, replay: Replay) -> float:
        c, g = self.cfg.rl, self.cfg.act.gamma_bar
        b = replay.sample(c.batch_size, self.rng)
        with torch.no_grad():
            v2 = self.target.value(b["s2_robot"], b["s2_nodes"], b["s2_mask"])
            y = b["r"] + g * v2 * (1.0 - b["term"])
        loss = torch.nn.functional.mse_loss(
            self.net.value(b["s_robot"], b["s_nodes"], b["s_mask"]), y
        )
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        torch.nn.utils.clip_grad_norm_(self.net.parameters(), 10.0)
        self.optimizer.step()
        return loss.item()

    def train(self, progress: bool = False) -> list[dict[str, float]]:
        """Value learning for ``cfg.rl.env_steps`` control steps; returns the logged rows."""
        cfg, a, c = self.cfg, self.cfg.act, self.cfg.rl
        E = cfg.num_envs
        kw = _robot_kw(a)
        env = self.env_factory(cfg.env_id, E, cfg.seed, **dict(cfg.env_kwargs))
        obs, _ = env.reset(seed=cfg.seed)
        st = featurize(obs, a.edge_rays, **kw)
        replay = Replay(c.replay_size, st.nodes.shape[1])
        total = max(1, c.env_steps // (E * a.action_repeat))
        ep_ret = np.zeros(E)
        window: list[tuple[float, bool]] = []
        losses: list[float] = []
        t0 = time.perf_counter()
        for d in range(total):
            eps = self.epsilon(d, total)
            idx = select_actions(self.net, to_torch(st), self.actions, a, eps, self.rng)
            act = self.actions[idx].numpy()
            R = np.zeros(E)
            done = np.zeros(E, bool)
            term = np.zeros(E, bool)
            final: dict[int, dict[str, np.ndarray]] = {}
            for _ in range(a.action_repeat):
                obs, rew, te, tr, info = env.step(act)
                rew = np.asarray(rew, np.float64)
                R += np.where(done, 0.0, rew)
                ep_ret += rew
                ended = (np.asarray(te, bool) | np.asarray(tr, bool)) & ~done
                rows = np.flatnonzero(np.asarray(te, bool) | np.asarray(tr, bool))
                if rows.size:
                    fo = _final_obs(info, rows)
                    succ = _final_value(info, "is_success", rows, False)
                    for i, e in enumerate(rows):
                        if ended[e]:
                            final[int(e)] = {k: v[i] for k, v in fo.items()}
                        window.append((float(ep_ret[e]), bool(succ[i])))
                    ep_ret[rows] = 0.0
                term |= np.asarray(te, bool) & ~done
                done |= ended
                self.env_steps += E
            nxt = featurize(obs, a.edge_rays, **kw)
            s2 = copy.deepcopy(nxt)
            if final:
                rows = np.array(sorted(final))
                fst = featurize(
                    {k: np.stack([final[e][k] for e in rows]) for k in final[rows[0]]},
                    a.edge_rays,
                    **kw,
                )
                for name in _FIELDS:
                    getattr(s2, name)[rows] = getattr(fst, name)
            replay.add(st, R.astype(np.float32), s2, term.astype(np.float32))
            st = nxt
            self.decisions += 1
            if replay.size >= c.warmup and d % c.train_every == 0:
                for _ in range(c.gradient_steps):
                    losses.append(self._learn(replay))
            if self.decisions % c.target_update == 0:
                self.target.load_state_dict(self.net.state_dict())
            if (d + 1) % cfg.log_every == 0 or d == total - 1:
                recent = window[-50:]
                row = {
                    "decision": float(self.decisions),
                    "env_steps": float(self.env_steps),
                    "episodes": float(len(window)),
                    "return_mean": float(np.mean([r for r, _ in recent])) if recent else np.nan,
                    "sr": float(np.mean([s for _, s in recent])) if recent else np.nan,
                    "epsilon": eps,
                    "loss": float(np.mean(losses[-200:])) if losses else np.nan,
                    "seconds": time.perf_counter() - t0,
                }
                self.rows.append(row)
                if progress:
                    print(", ".join(f"{k} {v:.3g}" for k, v in row.items()), flush=True)
        env.close()
        return self.rows

    def save(self) -> Path:
        """Write the checkpoint ``run_dir/checkpoints/final`` (drlth-checkpoint format)."""
        from drlth.checkpoint import save_checkpoint

        self.run_dir.mkdir(parents=True, exist_ok=True)
        dump_yaml(self.cfg, self.run_dir / "config.yaml")
        if self.rows:
            with open(self.run_dir / "progress.csv", "w", newline="") as f:
                wr = csv.DictWriter(f, fieldnames=list(self.rows[0]))
                wr.writeheader()
                wr.writerows(self.rows)
        state = {
            "algo": ALGO,
            "drlth_version": drlth.__version__,
            "torch_version": torch.__version__,
            "config": to_dict(self.cfg),
            "env_steps": self.env_steps,
            "decisions": self.decisions,
        }
        return save_checkpoint(
            self.run_dir / "checkpoints",
            "final",
            self.net.state_dict(),
            self.optimizer.state_dict(),
            {"action_set": action_set(self.cfg.act)},
            state,
        )
