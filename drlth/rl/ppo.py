"""A lean PPO made of importable phases: :func:`collect`, :func:`compute_gae`, :func:`update`.

The clipped surrogate objective is the paper's Eq. 1,

.. math::
    L^{CLIP}(\\theta) = \\mathbb{E}_t\\left[\\min\\left(r_t(\\theta) A_t,
    \\operatorname{clip}(r_t(\\theta), 1 - \\epsilon, 1 + \\epsilon) A_t\\right)\\right],
    \\quad r_t = \\pi_\\theta(a_t | s_t) / \\pi_{\\theta_{old}}(a_t | s_t),

with :math:`\\epsilon = 0.1`; the loss minimised is
``-L^CLIP + vf_coef * mean((V - R)^2) - ent_coef * mean(entropy)``, as
Stable-Baselines3 writes it (tests/rl/test_vs_sb3.py checks both agree).

The policy is a diagonal Gaussian around the model's bounded mean
(``out.mean`` [B, 2]) with log-std ``out.log_std`` [B, 2] when the model gives one
(``ModelConfig.state_std``), else the state-independent ``model.log_std`` [2]
(:func:`policy_log_std`); sampled actions are stored unclipped and clipped to the
env's action bounds (``env.single_action_space``; for an env without one, those of the
default ``WorldConfig``, :func:`drlth.envs.robot.action_limits`) before the env step. The
model follows the ``drlth.models`` contract: ``encode(fpv, bev)`` -> (fr, fl) [N, F] and
``forward_features(fr_seq, fl_seq, velocity, goal)`` with sequences [B, T, F].
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Iterator
from dataclasses import dataclass, field

import numpy as np
import torch

from drlth.history import FrameHistory
from drlth.rl.config import PPOConfig
from drlth.rl.guards import TrainingError, check_finite_obs
from drlth.rl.normalize import ReturnNormalizer
from drlth.rl.storage import FrameRolloutStorage, compute_gae
from drlth.rl.vecinfo import REWARD_TERMS, final_info_value, final_obs_rows, step_terms

__all__ = [
    "RolloutState",
    "collect",
    "compute_gae",
    "evaluate_batch",
    "explained_variance",
    "action_bounds",
    "gaussian_logp_entropy",
    "imitation_loss",
    "policy_log_std",
    "ppo_loss",
    "refresh_history",
    "update",
]

_LOG_SQRT_2PI = 0.5 * math.log(2.0 * math.pi)


def action_bounds(env=None) -> tuple[np.ndarray, np.ndarray]:
    """(low [2], high [2]) float32 of ``env.single_action_space``; for an env without one
    (or ``env`` None), the bounds of the default ``WorldConfig`` (the paper's robot)."""
    space = getattr(env, "single_action_space", None)
    if space is None or not hasattr(space, "low"):
        from drlth.envs.robot import action_limits

        return action_limits()
    return np.asarray(space.low, np.float32), np.asarray(space.high, np.float32)


def policy_log_std(model: torch.nn.Module, out) -> torch.Tensor:
    """The policy's log-std: ``out.log_std`` [B, 2] when the model gives one, else
    ``model.log_std`` [2]."""
    log_std = getattr(out, "log_std", None)
    return model.log_std if log_std is None else log_std


def gaussian_logp_entropy(
    mean: torch.Tensor, log_std: torch.Tensor, actions: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor]:
    """Log-probability [B] and entropy [B] of a diagonal Gaussian (summed over the 2 dims)."""
    log_std = log_std.expand_as(mean)
    z = (actions - mean) * torch.exp(-log_std)
    logp = (-0.5 * z * z - log_std - _LOG_SQRT_2PI).sum(-1)
    entropy = (0.5 + _LOG_SQRT_2PI + log_std).sum(-1)
    return logp, entropy


def explained_variance(y_pred: np.ndarray, y_true: np.ndarray) -> float:
    """``1 - Var[y_true - y_pred] / Var[y_true]`` (NaN when ``y_true`` is constant), as SB3.

    1: the critic predicts the returns exactly; 0: no better than their mean; < 0: worse.
    """
    y_true = np.asarray(y_true, np.float64).ravel()
    y_pred = np.asarray(y_pred, np.float64).ravel()
    var_y = float(np.var(y_true))
    return float("nan") if var_y == 0 else 1.0 - float(np.var(y_true - y_pred)) / var_y


@dataclass
class LossStats:
    """Scalars of one minibatch (Python floats)."""

    policy_loss: float
    value_loss: float
    entropy: float
    approx_kl: float
    clip_fraction: float
    loss: float
    std_v: float
    """Policy std of v [m/s] (mean over the minibatch)."""
    std_w: float
    """Policy std of w [rad/s] (mean over the minibatch)."""
    imitation_loss: float = float("nan")
    """Mean squared distance of the mean to the teacher's action (half-range units; NaN: off)."""


def ppo_loss(
    mean: torch.Tensor,
    value: torch.Tensor,
    log_std: torch.Tensor,
    actions: torch.Tensor,
    old_logp: torch.Tensor,
    advantages: torch.Tensor,
    returns: torch.Tensor,
    cfg: PPOConfig,
    value_only: bool = False,
) -> tuple[torch.Tensor, LossStats]:
    """The PPO loss of one minibatch (Eq. 1 + value and entropy terms).

    :param mean: [B, 2] policy mean; ``value`` [B]; ``log_std`` [2] or [B, 2];
        ``actions`` [B, 2]; ``old_logp``, ``advantages``, ``returns`` [B].
    :param value_only: the loss is ``vf_coef * value_loss`` alone (critic warm-up); the
        stats still report every term.
    :returns: (scalar loss to minimise, :class:`LossStats`).
    """
    logp, entropy = gaussian_logp_entropy(mean, log_std, actions)
    adv = advantages
    if cfg.normalize_advantage and adv.numel() > 1:
        adv = (adv - adv.mean()) / (adv.std() + 1e-8)
    log_ratio = logp - old_logp
    ratio = torch.exp(log_ratio)
    surrogate = torch.min(
        adv * ratio, adv * torch.clamp(ratio, 1 - cfg.clip_range, 1 + cfg.clip_range)
    )
    policy_loss = -surrogate.mean()
    value_loss = torch.mean((returns - value) ** 2)
    entropy_mean = entropy.mean()
    if value_only:
        loss = cfg.vf_coef * value_loss
    else:
        loss = policy_loss - cfg.ent_coef * entropy_mean + cfg.vf_coef * value_loss
    with torch.no_grad():
        approx_kl = torch.mean((ratio - 1) - log_ratio).item()
        clip_fraction = torch.mean((torch.abs(ratio - 1) > cfg.clip_range).float()).item()
        std = torch.exp(log_std.detach()).expand_as(mean).reshape(-1, 2).mean(0)
    stats = LossStats(
        policy_loss=policy_loss.item(),
        value_loss=value_loss.item(),
        entropy=entropy_mean.item(),
        approx_kl=approx_kl,
        clip_fraction=clip_fraction,
        loss=loss.item(),
        std_v=float(std[0]),
        std_w=float(std[1]),
    )
    return loss, stats


def evaluate_batch(model: torch.nn.Module, batch: dict[str, np.ndarray]):
    """Forward a frame-aware minibatch (see ``FrameRolloutStorage.chunk_batch``).

    Each distinct frame is encoded once; windows are gathered by index (by the model's
    ``forward_indexed`` when it has one, which also runs per-frame layers once per frame).

    :returns: the model output (``.mean`` [B, 2], ``.value`` [B]).
    """
    dev = _model_device(model)
    fr, fl = model.encode(_t(batch["fpv"], dev), _t(batch["bev"], dev))
    win = _t(batch["window"], dev)  # [B, T]
    velocity, goal = _t(batch["velocity"], dev), _t(batch["goal"], dev)
    if hasattr(model, "forward_indexed"):  # per-frame work once per distinct frame
        return model.forward_indexed(fr, fl, win, velocity, goal)
    return model.forward_features(fr[win], fl[win], velocity, goal)  # [B, T, F] windows


def imitation_loss(
    mean: torch.Tensor, teacher: torch.Tensor, half_range: torch.Tensor
) -> torch.Tensor:
    r"""The imitation distance :math:`\frac1B \sum_b \sum_d ((\mu_{bd} - a^*_{bd}) / h_d)^2`.

    :param mean: [B, 2] policy mean; ``teacher`` [B, 2] the teacher's actions;
        ``half_range`` [2] half the action range (the paper's: 1 m/s and 1 rad/s).
    """
    return (((mean - teacher) / half_range) ** 2).sum(-1).mean()


def minibatch_loss(
    model: torch.nn.Module,
    batch: dict[str, np.ndarray],
    cfg: PPOConfig,
    value_only: bool = False,
    imitation_coef: float = 0.0,
    half_range: np.ndarray | None = None,
) -> tuple[torch.Tensor, LossStats]:
    """Loss of a frame-aware minibatch (``value_only``: see :func:`ppo_loss`).

    With ``imitation_coef > 0`` (and not ``value_only``) the loss gains
    ``imitation_coef * imitation_loss(mean, batch["teacher_actions"], half_range)``.
    """
    out = evaluate_batch(model, batch)
    dev = out.mean.device
    loss, stats = ppo_loss(
        out.mean,
        out.value,
        policy_log_std(model, out),
        _t(batch["actions"], dev),
        _t(batch["logp"], dev),
        _t(batch["advantages"], dev),
        _t(batch["returns"], dev),
        cfg,
        value_only=value_only,
    )
    if imitation_coef > 0 and not value_only:
        if half_range is None:
            low, high = action_bounds()
            half_range = (high - low) / 2
        im = imitation_loss(
            out.mean, _t(batch["teacher_actions"], dev), _t(np.asarray(half_range, np.float32), dev)
        )
        loss = loss + imitation_coef * im
        stats.imitation_loss = im.item()
        stats.loss = loss.item()
    return loss, stats


def value_parameters(model: torch.nn.Module) -> list[torch.nn.Parameter]:
    """The parameters only the value output depends on (the critic layer of the head).

    ``model.value_parameters()`` when the model has it, else ``model.head.critic``'s. They
    must be the value's last affine layer: scaling them all scales the value (the trainer
    rescales a cloned critic so).

    :raises ValueError: for a model with neither.
    """
    if hasattr(model, "value_parameters"):
        return list(model.value_parameters())
    critic = getattr(getattr(model, "head", None), "critic", None)
    if critic is None:
        raise ValueError(f"{type(model).__name__} has no value_parameters() or head.critic")
    return list(critic.parameters())


@contextlib.contextmanager
def only_trainable(params: list[torch.nn.Parameter], model: torch.nn.Module) -> Iterator[None]:
    """Freeze every parameter of ``model`` but ``params`` inside the block (then restore)."""
    keep = {id(p) for p in params}
    frozen = [p for p in model.parameters() if p.requires_grad and id(p) not in keep]
    for p in frozen:
        p.requires_grad_(False)
    try:
        yield
    finally:
        for p in frozen:
            p.requires_grad_(True)


def update(
    model: torch.nn.Module,
    optimizer: torch.optim.Optimizer,
    storage: FrameRolloutStorage,
    cfg: PPOConfig,
    rng: np.random.Generator,
    value_only: bool = False,
    imitation_coef: float = 0.0,
    half_range: np.ndarray | None = None,
) -> dict[str, float]:
    """The PPO update over one rollout: ``n_epochs`` passes of shuffled chunk minibatches.

    Minibatch order is drawn from ``rng``. An optional target-KL stop (SB3's
    rule: approx. KL > 1.5 * target_kl, checked before the step) ends the update.
    With ``value_only`` (the critic warm-up) the loss is ``vf_coef * value_loss`` and only
    :func:`value_parameters` are trained: the policy, its std and the shared layers stay
    as they are. ``imitation_coef`` > 0 adds the imitation term towards
    ``storage.teacher_actions`` (:func:`minibatch_loss`).

    :raises TrainingError: on a non-finite loss or gradient (nothing is applied).
    :returns: means over the gradient steps of the losses, approx. KL, entropy, clip
        fraction, policy std (``std_v``, ``std_w``) and grad norm; the explained variance of
        the rollout's values; the number of gradient steps.
    """
    model.train()
    if value_only:
        params = value_parameters(model)
        with only_trainable(params, model):
            return _update(model, optimizer, storage, cfg, rng, params, True, 0.0, None)
    params = [p for p in model.parameters() if p.requires_grad]
    return _update(model, optimizer, storage, cfg, rng, params, False, imitation_coef, half_range)


def _update(model, optimizer, storage, cfg, rng, params, value_only, imitation_coef, half_range):
    chunks = storage.chunks(cfg.chunk_len)
    per_mb = cfg.minibatch_size // cfg.chunk_len
    hist: dict[str, list[float]] = {}
    stop = False
    steps = 0
    for _epoch in range(cfg.n_epochs):
        order = rng.permutation(len(chunks))
        for s in range(0, len(order), per_mb):
            batch = storage.chunk_batch(chunks[order[s : s + per_mb]], cfg.chunk_len)
            loss, st = minibatch_loss(
                model, batch, cfg, value_only, imitation_coef=imitation_coef, half_range=half_range
            )
            if not math.isfinite(st.loss):
                raise TrainingError(
                    f"the PPO loss is not finite ({st.loss}; policy {st.policy_loss}, value "
                    f"{st.value_loss}); stopping without writing a checkpoint"
                )
            if cfg.target_kl is not None and st.approx_kl > 1.5 * cfg.target_kl:
                stop = True
                break
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            grad_norm = torch.nn.utils.clip_grad_norm_(params, cfg.max_grad_norm)
            if not torch.isfinite(grad_norm):
                raise TrainingError(
                    f"the gradient norm is not finite ({grad_norm.item()}); stopping without "
                    "applying it or writing a checkpoint"
                )
            optimizer.step()
            steps += 1
            for k, v in vars(st).items():
                hist.setdefault(k, []).append(v)
            hist.setdefault("grad_norm", []).append(float(grad_norm))
        if stop:
            break
    out = {k: float(np.mean(v)) for k, v in hist.items()}
    out["gradient_steps"] = float(steps)
    out["kl_stopped"] = float(stop)
    # of the rollout's values (before this update) against its GAE returns, as SB3
    out["explained_variance"] = explained_variance(storage.values, storage.returns)
    return out


@dataclass
class RolloutState:
    """What carries over between rollouts: current obs, episode ages, embedding windows.

    :attr:`fr_hist` / :attr:`fl_hist` hold the FPV / BEV embeddings [E, T, F] of
    the frames before the current observation was pushed (incremental encoding).
    """

    obs: dict[str, np.ndarray]  # current observation, fpv [E, T', 84, 84] ...
    age: np.ndarray  # int64 [E], age of the current obs's frame
    fr_hist: FrameHistory
    fl_hist: FrameHistory
    ep_return: np.ndarray  # float64 [E]
    ep_length: np.ndarray  # int64 [E]
    ep_terms: dict[str, np.ndarray] = field(default_factory=dict)  # float64 [E] per term

    @classmethod
    def start(cls, obs: dict[str, np.ndarray], history: int) -> RolloutState:
        """State right after ``env.reset``."""
        E = obs["velocity"].shape[0]
        check_finite_obs(obs)
        return cls(
            obs=obs,
            age=np.zeros(E, np.int64),
            fr_hist=FrameHistory(history),
            fl_hist=FrameHistory(history),
            ep_return=np.zeros(E),
            ep_length=np.zeros(E, np.int64),
            ep_terms={k: np.zeros(E) for k in REWARD_TERMS},
        )


@dataclass
class Episode:
    """One finished episode."""

    ret: float
    length: int
    success: bool
    outcome: str
    terms: dict[str, float]
    env: int = -1
    """Index of the env (row of the VectorEnv) it ran in."""


def _t(x, device: torch.device) -> torch.Tensor:
    """A numpy array as a tensor on ``device`` (shares memory on the CPU)."""
    return torch.from_numpy(np.ascontiguousarray(x)).to(device)


def _np(x: torch.Tensor) -> np.ndarray:
    return x.detach().cpu().numpy()


def _encode_newest(model, obs: dict[str, np.ndarray]) -> tuple[torch.Tensor, torch.Tensor]:
    dev = _model_device(model)
    return model.encode(_t(obs["fpv"][:, -1], dev), _t(obs["bev"][:, -1], dev))


@contextlib.contextmanager
def torch_threads(n: int) -> Iterator[None]:
    """Run the block with ``torch.set_num_threads(n)`` (``n <= 0``: leave as is), then restore.

    Acting encodes only E frames per step; on a small shared CPU such small
    kernels run fastest on one thread (OpenMP barriers dominate otherwise, and
    cost far more when another process holds a core: measured in docs/TRAINING.md).
    """
    old = torch.get_num_threads()
    if n > 0 and n != old:
        torch.set_num_threads(n)
    try:
        yield
    finally:
        if n > 0 and n != old:
            torch.set_num_threads(old)


def collect(
    env,
    model: torch.nn.Module,
    storage: FrameRolloutStorage,
    state: RolloutState,
    gamma: float,
    generator: torch.Generator,
    threads: int = 0,
    normalizer: ReturnNormalizer | None = None,
    teacher=None,
) -> tuple[np.ndarray, list[Episode]]:
    """Fill ``storage`` with one rollout, encoding only the newest frame per step.

    On time-limit truncation the value of ``info["final_obs"]`` is bootstrapped
    into the reward (``r += gamma * V(s_final)``), as SB3 does. Runs under
    :func:`torch.inference_mode` (no autograd bookkeeping).

    :param env: a VectorEnv with same-step autoreset.
    :param generator: torch RNG of the action noise.
    :param threads: torch threads while collecting (0: leave the current setting).
    :param normalizer: when given, it observes every reward, and the stored rewards (the
        learner's) are the env's divided by its scale after the rollout (plus the truncation
        bootstrap, already in the critic's units); the episodes' returns stay the env's own.
    :param teacher: when given (``act() -> [E, 2]`` for the env's current state, e.g.
        :func:`drlth.rl.teacher.make_teacher`), its actions are stored as
        ``storage.teacher_actions``, the labels of the imitation term.
    :returns: (last_value [E] for GAE, finished episodes).
    :raises SensorDataError: on a non-finite observation.
    """
    with torch_threads(threads), torch.inference_mode():
        return _collect(env, model, storage, state, gamma, generator, normalizer, teacher)


def _collect(env, model, storage, state, gamma, generator, normalizer, teacher):
    model.eval()
    dev = _model_device(model)
    E = storage.num_envs
    episodes: list[Episode] = []
    low, high = action_bounds(env)
    raw = np.zeros((storage.n_steps, E))  # the env's rewards
    bootstrap = np.zeros((storage.n_steps, E))  # gamma V(final obs) on truncation
    for t in range(storage.n_steps):
        obs = state.obs
        storage.put_obs(t, obs, state.age)
        fr, fl = _encode_newest(model, obs)
        new_ep = state.age == 0
        fr_seq = state.fr_hist.push(fr, new_ep)  # [E, T, F]
        fl_seq = state.fl_hist.push(fl, new_ep)
        out = model.forward_features(fr_seq, fl_seq, _t(obs["velocity"], dev), _t(obs["goal"], dev))
        log_std = policy_log_std(model, out)
        # the noise is drawn on the CPU generator whatever the device (same actions on both)
        noise = torch.randn(out.mean.shape, generator=generator, dtype=out.mean.dtype)
        action = out.mean + torch.exp(log_std) * noise.to(dev)
        logp, _ = gaussian_logp_entropy(out.mean, log_std, action)
        action_np = _np(action).astype(np.float32)
        if teacher is not None:  # the label of the state acted upon, before the step
            storage.teacher_actions[t] = np.asarray(teacher.act(), np.float32)
        next_obs, reward, terminated, truncated, info = env.step(np.clip(action_np, low, high))
        check_finite_obs(next_obs)
        terminated = np.asarray(terminated, bool)
        truncated = np.asarray(truncated, bool)
        done = terminated | truncated
        reward = np.asarray(reward, np.float64)
        if not np.all(np.isfinite(reward)):
            raise TrainingError(f"the env returned a non-finite reward at step {t}: {reward}")
        raw[t] = reward
        if normalizer is not None:
            normalizer.observe(reward, done)
        boot = np.zeros(E)
        trunc_rows = np.flatnonzero(truncated & ~terminated)
        if trunc_rows.size:
            fo = final_obs_rows(info, trunc_rows)
            check_finite_obs(fo)
            ffr, ffl = _encode_newest(model, fo)
            v_final = model.forward_features(
                state.fr_hist.peek(ffr, trunc_rows),
                state.fl_hist.peek(ffl, trunc_rows),
                _t(np.asarray(fo["velocity"], np.float32), dev),
                _t(np.asarray(fo["goal"], np.float32), dev),
            ).value
            boot[trunc_rows] = gamma * _np(v_final)
        bootstrap[t] = boot
        storage.put_step(t, action_np, _np(logp), _np(out.value), reward + boot, done)

        # episode bookkeeping (undiscounted return of the env's own reward)
        state.ep_return += reward
        state.ep_length += 1
        for k, v in step_terms(info, done, E).items():
            state.ep_terms.setdefault(k, np.zeros(E))
            state.ep_terms[k] += v
        rows = np.flatnonzero(done)
        if rows.size:
            succ = final_info_value(info, "is_success", rows, False).astype(bool)
            outcome = final_info_value(info, "outcome", rows, "")
            for i, r in enumerate(rows):
                episodes.append(
                    Episode(
                        ret=float(state.ep_return[r]),
                        length=int(state.ep_length[r]),
                        success=bool(succ[i]),
                        outcome=str(outcome[i]),
                        terms={k: float(v[r]) for k, v in state.ep_terms.items()},
                        env=int(r),
                    )
                )
            state.ep_return[rows] = 0.0
            state.ep_length[rows] = 0
            for v in state.ep_terms.values():
                v[rows] = 0.0
        state.age = np.where(done, 0, state.age + 1)
        state.obs = next_obs

    if normalizer is not None:  # the learner's rewards (logs keep the env's)
        storage.rewards[:] = raw / normalizer.scale + bootstrap

    # value of the observation after the rollout (not pushed: the next rollout pushes it)
    obs = state.obs
    fr, fl = _encode_newest(model, obs)
    rows = np.arange(E)
    new_ep = state.age == 0
    fr_seq = state.fr_hist.peek(fr, rows, new_ep)
    fl_seq = state.fl_hist.peek(fl, rows, new_ep)
    last_value = _np(
        model.forward_features(fr_seq, fl_seq, _t(obs["velocity"], dev), _t(obs["goal"], dev)).value
    )
    return last_value, episodes


def refresh_history(
    model: torch.nn.Module,
    storage: FrameRolloutStorage,
    state: RolloutState,
    threads: int = 0,
) -> None:
    """Re-encode the embedding windows that the next rollout starts from, after an update.

    The windows in ``state.fr_hist`` / ``fl_hist`` were encoded while collecting, by the
    encoder before the update; without this the first T - 1 steps of the next rollout would
    act on (and store log-probs of) stale embeddings that the update then recomputes with
    the new encoder. The window of the rollout's last step is re-encoded from the frames in
    ``storage`` (call before :meth:`~FrameRolloutStorage.roll_prefix`).
    """
    E, S = storage.num_envs, storage.n_steps
    env = np.arange(E)
    idx = storage.window_index(env, np.full(E, S - 1))  # [E, T] frame positions
    fpv = storage.fpv[env[:, None], idx].reshape(-1, *storage.fpv.shape[2:])  # [E T, Y, X]
    bev = storage.bev[env[:, None], idx].reshape(-1, *storage.bev.shape[2:])
    device = _model_device(model)
    with torch_threads(threads), torch.inference_mode():
        model.eval()
        fr, fl = model.encode(_t(fpv, device), _t(bev, device))
    T = storage.history
    state.fr_hist.window = fr.reshape(E, T, -1)  # [E, T, F]
    state.fl_hist.window = fl.reshape(E, T, -1)


def _model_device(model: torch.nn.Module) -> torch.device:
    p = next(model.parameters(), None)
    return p.device if p is not None else torch.device("cpu")


def advantages(storage: FrameRolloutStorage, last_value: np.ndarray, cfg: PPOConfig) -> None:
    """Fill ``storage.advantages`` and ``storage.returns`` by GAE."""
    storage.advantages[:], storage.returns[:] = compute_gae(
        storage.rewards, storage.values, storage.dones, last_value, cfg.gamma, cfg.gae_lambda
    )
