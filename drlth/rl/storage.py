"""Frame-aware rollout storage (DESIGN.md section 5).

Consecutive observations share ``T - 1`` of their ``T`` frames, so the storage
keeps each frame once (uint8) and, per step, the frame's age in its episode;
the window of step ``t`` is found by :func:`drlth.history.window_offsets`.

Layout per environment ``e`` (P = T - 1 prefix frames carried over from the
previous rollout, S = n_steps):

* ``fpv[e, P + t]`` [84, 84] uint8 is the newest FPV frame of step ``t``;
  ``fpv[e, 0:P]`` are the frames of the P steps before the rollout.
* the window of step ``t`` is ``fpv[e, P + t - window_offsets(age[t, e])]``
  [T, 84, 84], oldest first (padding repeats the episode's first frame).

Minibatches are lists of contiguous chunks ``(e, t0)`` of ``L`` steps; a chunk
needs frames ``t0 .. t0 + L + P - 1`` only, so a minibatch of ``B`` samples
encodes ``B / L * (L + P)`` frames instead of ``B * T``; the 6-frame windows of
embeddings are then gathered by index. Since gathering is linear, the
gradients equal those of encoding stacked frames (tests/rl/test_storage.py).
"""

from __future__ import annotations

import numpy as np

from drlth.history import window_offsets


class FrameRolloutStorage:
    """One rollout of ``E`` envs x ``S`` steps, frames stored once.

    :param num_envs: E.
    :param n_steps: S.
    :param history: T.
    :param fpv_shape: (Y, X) of an FPV frame (84, 84).
    :param bev_shape: (Y, X) of a BEV frame (64, 64).
    """

    def __init__(
        self,
        num_envs: int,
        n_steps: int,
        history: int = 6,
        fpv_shape: tuple[int, int] = (84, 84),
        bev_shape: tuple[int, int] = (64, 64),
    ) -> None:
        E, S, T = num_envs, n_steps, history
        self.num_envs, self.n_steps, self.history = E, S, T
        self.prefix = P = T - 1
        self.fpv = np.zeros((E, P + S, *fpv_shape), np.uint8)  # [E, P+S, Y, X]
        self.bev = np.zeros((E, P + S, *bev_shape), np.uint8)  # [E, P+S, Y, X]
        self.age = np.zeros((S, E), np.int64)  # steps since the episode's first frame
        self.velocity = np.zeros((S, E, 2), np.float32)  # (v [m/s], w [rad/s])
        self.goal = np.zeros((S, E, 3), np.float32)  # (distance [m], cos, sin)
        self.actions = np.zeros((S, E, 2), np.float32)  # sampled, before clipping
        self.logp = np.zeros((S, E), np.float32)
        self.values = np.zeros((S, E), np.float32)
        self.rewards = np.zeros((S, E), np.float32)  # incl. truncation bootstrap
        self.dones = np.zeros((S, E), np.float32)  # episode ended after step t
        self.advantages = np.zeros((S, E), np.float32)
        self.returns = np.zeros((S, E), np.float32)
        self.teacher_actions = np.zeros((S, E, 2), np.float32)  # labels of the imitation term

    # ------------------------------------------------------------------ writing
    def put_obs(self, t: int, obs: dict[str, np.ndarray], age: np.ndarray) -> None:
        """Store the observation acted upon at step ``t``.

        :param obs: fpv [E, T', 84, 84], bev [E, T', 64, 64] (the newest frame,
            index -1, is kept), velocity [E, 2], goal [E, 3].
        :param age: int [E], age of this frame in its episode.
        """
        P = self.prefix
        self.fpv[:, P + t] = obs["fpv"][:, -1]
        self.bev[:, P + t] = obs["bev"][:, -1]
        self.velocity[t] = obs["velocity"]
        self.goal[t] = obs["goal"]
        self.age[t] = age

    def put_step(self, t, action, logp, value, reward, done) -> None:
        """Store the outcome of step ``t`` (arrays [E, 2] / [E])."""
        self.actions[t] = action
        self.logp[t] = logp
        self.values[t] = value
        self.rewards[t] = reward
        self.dones[t] = done

    def set_prefix(self, fpv: np.ndarray, bev: np.ndarray) -> None:
        """Set the P frames before the rollout: fpv [E, P, 84, 84], bev [E, P, 64, 64]."""
        self.fpv[:, : self.prefix] = fpv
        self.bev[:, : self.prefix] = bev

    def roll_prefix(self) -> None:
        """After an update: the rollout's last P frames become the next prefix."""
        P, S = self.prefix, self.n_steps
        if P:
            self.fpv[:, :P] = self.fpv[:, S : S + P].copy()
            self.bev[:, :P] = self.bev[:, S : S + P].copy()

    # ------------------------------------------------------------------ reading
    def window_index(self, env: np.ndarray, t: np.ndarray) -> np.ndarray:
        """Frame positions [B, T] (into ``fpv[env]``) of the windows of samples (env, t)."""
        return self.prefix + t[:, None] - window_offsets(self.age[t, env], self.history)

    def stacked(self, env: np.ndarray, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Naive stacked windows: fpv [B, T, 84, 84], bev [B, T, 64, 64] uint8."""
        idx = self.window_index(env, t)
        return self.fpv[env[:, None], idx], self.bev[env[:, None], idx]

    def chunks(self, chunk_len: int) -> np.ndarray:
        """All chunks as int [C, 2] = (env, t0), in env-major order."""
        starts = np.arange(0, self.n_steps, chunk_len)
        env, t0 = np.meshgrid(np.arange(self.num_envs), starts, indexing="ij")
        return np.stack([env.ravel(), t0.ravel()], axis=1)

    def chunk_batch(self, chunks: np.ndarray, chunk_len: int) -> dict[str, np.ndarray]:
        """The arrays of a minibatch made of ``chunks`` [C, 2].

        :returns: dict with
            ``fpv`` [C*(L+P), 84, 84] and ``bev`` [C*(L+P), 64, 64]: distinct frames;
            ``window`` int64 [C*L, T]: rows of those frames forming each sample's window;
            ``env``, ``t`` int64 [C*L]: the samples (chunk-major, time inside);
            and the per-sample arrays ``velocity``, ``goal``, ``actions``, ``logp``,
            ``values``, ``advantages``, ``returns``.
        """
        L, P = chunk_len, self.prefix
        env = chunks[:, 0]
        t0 = chunks[:, 1]
        pos = t0[:, None] + np.arange(L + P)  # [C, L+P] frame positions needed
        fpv = self.fpv[env[:, None], pos].reshape(-1, *self.fpv.shape[2:])
        bev = self.bev[env[:, None], pos].reshape(-1, *self.bev.shape[2:])
        s_env = np.repeat(env, L)  # [C*L]
        s_t = (t0[:, None] + np.arange(L)).ravel()  # [C*L]
        # position of each window frame relative to its chunk's first frame
        local = self.window_index(s_env, s_t) - np.repeat(t0, L)[:, None]  # [C*L, T]
        base = np.repeat(np.arange(len(chunks)) * (L + P), L)[:, None]
        out = {"fpv": fpv, "bev": bev, "window": base + local, "env": s_env, "t": s_t}
        out.update(self.samples(s_env, s_t))
        return out

    def samples(self, env: np.ndarray, t: np.ndarray) -> dict[str, np.ndarray]:
        """Per-sample arrays (no frames) of samples (env, t)."""
        return {
            "velocity": self.velocity[t, env],
            "goal": self.goal[t, env],
            "actions": self.actions[t, env],
            "logp": self.logp[t, env],
            "values": self.values[t, env],
            "advantages": self.advantages[t, env],
            "returns": self.returns[t, env],
            "teacher_actions": self.teacher_actions[t, env],
        }


def compute_gae(
    rewards: np.ndarray,
    values: np.ndarray,
    dones: np.ndarray,
    last_value: np.ndarray,
    gamma: float,
    gae_lambda: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Generalised advantage estimation (Schulman et al. 2016).

    .. math::
        \\delta_t = r_t + \\gamma V(s_{t+1}) (1 - d_t) - V(s_t), \\quad
        A_t = \\delta_t + \\gamma \\lambda (1 - d_t) A_{t+1}

    Time-limit truncation is handled before: the caller adds
    :math:`\\gamma V(s_{final})` to the reward of a truncated step and marks it done.

    :param rewards: [S, E].
    :param values: [S, E], V(s_t).
    :param dones: [S, E], 1 where the episode ended after step t.
    :param last_value: [E], V of the observation after the last step.
    :returns: advantages [S, E], returns = advantages + values [S, E] (float32).
    """
    S = rewards.shape[0]
    adv = np.zeros_like(rewards, dtype=np.float64)
    last = np.zeros(rewards.shape[1:], np.float64)
    for t in range(S - 1, -1, -1):
        next_value = last_value if t == S - 1 else values[t + 1]
        nonterminal = 1.0 - dones[t]
        delta = rewards[t] + gamma * next_value * nonterminal - values[t]
        last = delta + gamma * gae_lambda * nonterminal * last
        adv[t] = last
    adv = adv.astype(np.float32)
    return adv, (adv + values).astype(np.float32)
