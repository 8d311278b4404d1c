"""A tiny goal-reaching VectorEnv with every observation key the baselines read, for tests.

Unicycle robots (dt 0.5 s) drive to a goal 2-4 m away in a random direction; reward
progress - 0.1 per step + 5 on success (< 0.6 m); truncated after ``max_steps``. The FPV
frame is a vertical stripe at the goal bearing, the BEV is all free ground, ``agents`` is
empty and ``ranges`` are at the maximum. Same-step autoreset with ``final_obs`` /
``final_info`` as in ``drlth.envs.make_vec``.
"""

from __future__ import annotations

import numpy as np

DT = 0.5


class GoalVecEnv:
    """E fake environments (see module docstring)."""

    def __init__(self, num_envs=4, seed=0, max_steps=16, **_):
        self.num_envs = E = num_envs
        self.max_steps = max_steps
        self.rng = np.random.default_rng(seed)
        self.pos = np.zeros((E, 2))
        self.yaw = np.zeros(E)
        self.goal = np.zeros((E, 2))
        self.t = np.zeros(E, np.int64)
        self.v = np.zeros(E)
        self.w = np.zeros(E)

    def _reset_rows(self, rows):
        n = len(rows)
        self.pos[rows] = 0.0
        self.yaw[rows] = 0.0
        ang = self.rng.uniform(-np.pi, np.pi, n)
        dist = self.rng.uniform(2.0, 4.0, n)
        self.goal[rows] = np.stack([dist * np.cos(ang), dist * np.sin(ang)], 1)
        self.t[rows] = 0
        self.v[rows] = 0.0
        self.w[rows] = 0.0

    def _obs(self):
        E = self.num_envs
        d = self.goal - self.pos
        dist = np.hypot(d[:, 0], d[:, 1])
        bearing = np.arctan2(d[:, 1], d[:, 0]) - self.yaw
        fpv = np.zeros((E, 1, 84, 84), np.uint8)
        for e in range(E):
            c = int(np.clip(42 - 26 * np.sin(bearing[e]), 0, 83))
            fpv[e, 0, :, max(0, c - 4) : c + 4] = 1
            fpv[e, 0, :4, :] = 1 if np.cos(bearing[e]) > 0 else 0
        return {
            "fpv": fpv,
            "bev": np.ones((E, 1, 64, 64), np.uint8),
            "velocity": np.stack([self.v, self.w], 1).astype(np.float32),
            "goal": np.stack([dist, np.cos(bearing), np.sin(bearing)], 1).astype(np.float32),
            "agents": np.zeros((E, 32, 7), np.float32),
            "ranges": np.full((E, 360), 15.0, np.float32),
        }

    def reset(self, seed=None):
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        self._reset_rows(np.arange(self.num_envs))
        return self._obs(), {}

    def step(self, action):
        a = np.clip(np.asarray(action, np.float64), [0.0, -1.0], [2.0, 1.0])
        d_old = np.hypot(*(self.goal - self.pos).T)
        self.v, self.w = a[:, 0].copy(), a[:, 1].copy()
        self.yaw = self.yaw + self.w * DT
        self.pos = self.pos + DT * self.v[:, None] * np.stack(
            [np.cos(self.yaw), np.sin(self.yaw)], 1
        )
        self.t += 1
        d_new = np.hypot(*(self.goal - self.pos).T)
        term = d_new < 0.6
        trunc = (self.t >= self.max_steps) & ~term
        reward = d_old - d_new - 0.1 + np.where(term, 5.0, 0.0)
        outcome = np.where(term, "success", np.where(trunc, "timeout", "")).astype(object)
        step_info = {
            "is_success": term.copy(),
            "outcome": outcome,
            "r_time": np.full(len(term), -0.1),
        }
        obs = self._obs()
        done = term | trunc
        info = dict(step_info)
        if done.any():
            info["final_obs"], info["_final_obs"] = obs, done.copy()
            info["final_info"], info["_final_info"] = step_info, done.copy()
            self._reset_rows(np.flatnonzero(done))
            new = self._obs()
            obs = {
                k: np.where(done.reshape(-1, *[1] * (v.ndim - 1)), new[k], v)
                for k, v in obs.items()
            }
        return obs, reward.astype(np.float32), term, trunc, info

    def close(self):
        pass


def goal_env_factory(env_id, num_envs, seed, history=1, **kwargs):
    """Env factory for the PPO Trainer and the RGL trainer (env_id ignored)."""
    return GoalVecEnv(num_envs=num_envs, seed=seed, **kwargs)


def mean_return(act, episodes=24, seed=123, max_steps=16):
    """Mean undiscounted return of ``act(obs_batch) -> actions [E, 2]`` over fixed episodes."""
    env = GoalVecEnv(num_envs=episodes, seed=seed, max_steps=max_steps)
    obs, _ = env.reset(seed=seed)
    ret = np.zeros(episodes)
    alive = np.ones(episodes, bool)
    for _ in range(max_steps):
        obs, r, te, tr, _ = env.step(act(obs))
        ret += np.where(alive, r, 0.0)
        alive &= ~(te | tr)
        if not alive.any():
            break
    return float(ret.mean())
