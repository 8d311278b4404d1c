"""A small synthetic VectorEnv and a tiny network with the drlth contracts, for tests.

``FakeNavVecEnv`` has the spaces and info keys of ``drlth.envs.make_vec``
(same-step autoreset, ``final_obs`` / ``final_info`` as dicts of arrays with
``_final_obs`` masks) and offers ``get_state`` / ``set_state``. ``TinyNet``
follows the ``drlth.models`` contract (``encode``, ``forward_features``,
``log_std``) with a small feature size.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import torch
from torch import nn

FPV, BEV = (84, 84), (64, 64)


class FakeNavVecEnv:
    """Unicycle robots driving to a goal; frames are stripes that encode the goal.

    Terminated on reaching the goal (< 0.6 m), truncated after ``max_steps``.
    """

    def __init__(self, num_envs=2, seed=0, history=1, max_steps=9, nan_at_step=None, **_):
        assert history == 1
        self.num_envs = num_envs
        self.max_steps = max_steps
        self.nan_at_step = nan_at_step
        self.rng = np.random.default_rng(seed)
        E = num_envs
        self.pos = np.zeros((E, 2))
        self.yaw = np.zeros(E)
        self.goal = np.zeros((E, 2))
        self.t = np.zeros(E, np.int64)
        self.v = np.zeros(E)
        self.w = np.zeros(E)
        self.total_steps = 0

    def _reset_rows(self, rows):
        n = len(rows)
        self.pos[rows] = 0.0
        self.yaw[rows] = self.rng.uniform(-np.pi, np.pi, n)
        ang = self.rng.uniform(-np.pi, np.pi, n)
        dist = self.rng.uniform(1.0, 2.5, n)
        self.goal[rows] = np.stack([dist * np.cos(ang), dist * np.sin(ang)], 1)
        self.t[rows] = 0
        self.v[rows] = 0.0
        self.w[rows] = 0.0

    def _obs(self):
        E = self.num_envs
        d = self.goal - self.pos
        dist = np.hypot(d[:, 0], d[:, 1])
        bearing = np.arctan2(d[:, 1], d[:, 0]) - self.yaw
        fpv = np.zeros((E, 1, *FPV), np.uint8)
        bev = np.zeros((E, 1, *BEV), np.uint8)
        cols = np.arange(FPV[1])
        rows = np.arange(BEV[0])
        for e in range(E):
            c = int(42 + 40 * np.sin(bearing[e]))
            fpv[e, 0, :, cols < c] = 1
            r = int(min(dist[e], 3.0) * 20)
            bev[e, 0, rows < r, :] = 1
            bev[e, 0, :, : int(self.t[e]) % 64] ^= 1
        vel = np.stack([self.v, self.w], 1).astype(np.float32)
        goal = np.stack([dist, np.cos(bearing), np.sin(bearing)], 1).astype(np.float32)
        if self.nan_at_step is not None and self.total_steps >= self.nan_at_step:
            goal[0, 0] = np.nan
        return {"fpv": fpv, "bev": bev, "velocity": vel, "goal": goal}

    def reset(self, seed=None):
        if seed is not None:
            self.rng = np.random.default_rng(seed)
        self._reset_rows(np.arange(self.num_envs))
        return self._obs(), {}

    def step(self, action):
        action = np.asarray(action, np.float64)
        self.total_steps += 1
        d_old = np.hypot(*(self.goal - self.pos).T)
        self.v, self.w = action[:, 0].copy(), action[:, 1].copy()
        dt = 0.5
        self.yaw = self.yaw + self.w * dt
        self.pos = self.pos + dt * self.v[:, None] * np.stack(
            [np.cos(self.yaw), np.sin(self.yaw)], 1
        )
        self.t += 1
        d_new = np.hypot(*(self.goal - self.pos).T)
        terminated = d_new < 0.6
        truncated = (self.t >= self.max_steps) & ~terminated
        r_d1 = d_old - d_new
        r_time = np.full(self.num_envs, -0.1)
        r_d2 = np.where(terminated, 5.0, 0.0)
        reward = (r_d1 + r_time + r_d2).astype(np.float32)
        step_info = {
            "r_d1": r_d1,
            "r_d2": r_d2,
            "r_time": r_time,
            "is_success": terminated.copy(),
            "outcome": np.where(terminated, "success", np.where(truncated, "timeout", "")),
        }
        obs = self._obs()
        done = terminated | truncated
        info = dict(step_info)
        if done.any():
            info["final_obs"] = obs
            info["_final_obs"] = done.copy()
            info["final_info"] = step_info
            info["_final_info"] = done.copy()
            self._reset_rows(np.flatnonzero(done))
            new = self._obs()
            obs = {
                k: np.where(done.reshape(-1, *[1] * (v.ndim - 1)), new[k], v)
                for k, v in obs.items()
            }
        return obs, reward, terminated, truncated, info

    def get_state(self):
        return {
            "pos": self.pos.copy(),
            "yaw": self.yaw.copy(),
            "goal": self.goal.copy(),
            "t": self.t.copy(),
            "v": self.v.copy(),
            "w": self.w.copy(),
            "total_steps": self.total_steps,
            "rng": self.rng.bit_generator.state,
        }

    def set_state(self, s):
        self.pos, self.yaw, self.goal = s["pos"].copy(), s["yaw"].copy(), s["goal"].copy()
        self.t, self.v, self.w = s["t"].copy(), s["v"].copy(), s["w"].copy()
        self.total_steps = int(s["total_steps"])
        self.rng.bit_generator.state = s["rng"]

    def close(self):
        pass


def fake_env_factory(env_id, num_envs, seed, history=1, **kwargs):
    """Env factory for the Trainer (ignores env_id except for ``max_steps`` per stage)."""
    return FakeNavVecEnv(num_envs=num_envs, seed=seed, history=history, **kwargs)


class TinyNet(nn.Module):
    """A small network with the drlth.models contract (feature size F, history T)."""

    def __init__(self, history: int = 6, features: int = 16, hidden: int = 32):
        super().__init__()
        F = features
        self.fpv_enc = nn.Sequential(nn.AvgPool2d(12), nn.Flatten(), nn.Linear(49, F), nn.Tanh())
        self.bev_enc = nn.Sequential(nn.AvgPool2d(8), nn.Flatten(), nn.Linear(64, F), nn.Tanh())
        self.head = nn.Sequential(nn.Linear(2 * history * F + 5, hidden), nn.Tanh())
        self.mu = nn.Linear(hidden, 2)
        self.v = nn.Linear(hidden, 1)
        self.log_std = nn.Parameter(torch.zeros(2))

    def value_parameters(self):
        """The critic layer's parameters."""
        return list(self.v.parameters())

    def encode(self, fpv, bev):
        """fpv [N, 84, 84], bev [N, 64, 64] -> ([N, F], [N, F])."""
        dt = self.mu.weight.dtype
        return self.fpv_enc(fpv.to(dt).unsqueeze(1)), self.bev_enc(bev.to(dt).unsqueeze(1))

    def forward_features(self, fr_seq, fl_seq, velocity, goal):
        """[B, T, F] x2, [B, 2], [B, 3] -> mean [B, 2] in bounds, value [B]."""
        dt = self.mu.weight.dtype
        x = torch.cat([fr_seq.flatten(1), fl_seq.flatten(1), velocity.to(dt), goal.to(dt)], 1)
        h = self.head(x)
        m = self.mu(h)
        mean = torch.stack([2.0 * torch.sigmoid(m[:, 0]), torch.tanh(m[:, 1])], 1)
        return SimpleNamespace(mean=mean, value=self.v(h).squeeze(-1), extras={})

    def forward(self, obs):
        """obs with stacked fpv [B, T, 84, 84], bev [B, T, 64, 64], velocity, goal."""
        B, T = obs["fpv"].shape[:2]
        fr, fl = self.encode(obs["fpv"].flatten(0, 1), obs["bev"].flatten(0, 1))
        return self.forward_features(
            fr.view(B, T, -1), fl.view(B, T, -1), obs["velocity"], obs["goal"]
        )


def tiny_model_factory(model_cfg: dict):
    """Model factory for the Trainer."""
    return TinyNet(features=int(model_cfg.get("features", 16)))


class GoalSeekerNet(TinyNet):
    """TinyNet whose mean action is a fixed controller that drives to the goal (v, w from
    the goal's distance and bearing): the deterministic policy succeeds, a noisy one rarely.

    The learnable part only adds ``0 *`` its own mean, so updates keep the controller."""

    def forward_features(self, fr_seq, fl_seq, velocity, goal):
        """As TinyNet, with the controller's mean."""
        out = super().forward_features(fr_seq, fl_seq, velocity, goal)
        g = goal.to(out.mean.dtype)
        bearing = torch.atan2(g[:, 2], g[:, 1])
        v = torch.where(torch.abs(bearing) < 0.3, torch.clamp(g[:, 0], 0.2, 1.0), 0.0)
        w = torch.clamp(2.0 * bearing, -1.0, 1.0)
        out.mean = torch.stack([v, w], 1) + 0.0 * out.mean
        return out


def seeker_model_factory(model_cfg: dict):
    """Model factory of :class:`GoalSeekerNet`."""
    return GoalSeekerNet(features=int(model_cfg.get("features", 16)))
