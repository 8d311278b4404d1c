"""Frame-aware storage: windows and gradients equal those of stacked frames."""

import numpy as np
import pytest
import torch

from drlth.history import stack_history
from drlth.rl.config import PPOConfig
from drlth.rl.ppo import RolloutState, collect, evaluate_batch, gaussian_logp_entropy, ppo_loss
from drlth.rl.ppo import advantages as fill_advantages
from drlth.rl.storage import FrameRolloutStorage

from .fakes import FakeNavVecEnv, TinyNet

E, S, T = 2, 32, 6


def _rollout(dtype=torch.float32, rollouts=2, seed=0):
    torch.manual_seed(seed)
    model = TinyNet().to(dtype)
    env = FakeNavVecEnv(num_envs=E, seed=seed, max_steps=7)
    obs, _ = env.reset(seed=seed)
    state = RolloutState.start(obs, T)
    st = FrameRolloutStorage(E, S, T)
    gen = torch.Generator().manual_seed(seed)
    raw = {"fpv": [], "bev": [], "start": []}
    for i in range(rollouts):
        if i:
            st.roll_prefix()
        last, _eps = collect(env, model, st, state, 0.99, gen)
        P = st.prefix
        raw["fpv"].append(st.fpv[:, P:].copy())
        raw["bev"].append(st.bev[:, P:].copy())
        raw["start"].append(st.age == 0)
    fill_advantages(st, last, PPOConfig(n_steps=S, chunk_len=8, minibatch_size=32))
    raw = {
        "fpv": np.concatenate(raw["fpv"], 1),
        "bev": np.concatenate(raw["bev"], 1),
        "start": np.concatenate(raw["start"], 0),
    }
    return model, st, raw


def test_windows_equal_reference_stacking_across_rollouts():
    _, st, raw = _rollout(rollouts=2)
    assert raw["start"][0].all() and raw["start"].sum() > E  # several episodes per env
    env = np.repeat(np.arange(E), S)
    t = np.tile(np.arange(S), E)
    fpv, bev = st.stacked(env, t)
    for e in range(E):
        ref_f = stack_history(raw["fpv"][e], raw["start"][:, e], T)[S:]  # second rollout
        ref_b = stack_history(raw["bev"][e], raw["start"][:, e], T)[S:]
        np.testing.assert_array_equal(fpv[env == e], ref_f)
        np.testing.assert_array_equal(bev[env == e], ref_b)


def test_chunk_batch_encodes_each_frame_once_and_gathers_windows():
    _, st, _ = _rollout(rollouts=2)
    L = 8
    chunks = st.chunks(L)[[3, 0, 6]]
    b = st.chunk_batch(chunks, L)
    assert b["fpv"].shape == (3 * (L + T - 1), 84, 84)  # 13 frames per chunk, not 8 * 6
    fpv_naive, bev_naive = st.stacked(b["env"], b["t"])
    np.testing.assert_array_equal(b["fpv"][b["window"]], fpv_naive)
    np.testing.assert_array_equal(b["bev"][b["window"]], bev_naive)


@pytest.mark.parametrize("dtype", [torch.float64, torch.float32])
def test_gradients_equal_naive_stacked_computation(dtype):
    model, st, _ = _rollout(dtype=dtype)
    cfg = PPOConfig(n_steps=S, chunk_len=8, minibatch_size=32, clip_range=0.1)
    b = st.chunk_batch(st.chunks(8)[[1, 5, 2, 7]], 8)

    def loss_of(out):
        loss, _ = ppo_loss(
            out.mean,
            out.value,
            model.log_std,
            torch.from_numpy(b["actions"]).to(dtype),
            torch.from_numpy(b["logp"]).to(dtype) - 0.05,  # ratios away from 1: clipping active
            torch.from_numpy(b["advantages"]).to(dtype),
            torch.from_numpy(b["returns"]).to(dtype),
            cfg,
        )
        return loss

    model.zero_grad()
    loss_fast = loss_of(evaluate_batch(model, b))
    loss_fast.backward()
    g_fast = {n: p.grad.clone() for n, p in model.named_parameters()}

    model.zero_grad()
    fpv, bev = st.stacked(b["env"], b["t"])
    out = model(
        {
            "fpv": torch.from_numpy(fpv),
            "bev": torch.from_numpy(bev),
            "velocity": torch.from_numpy(b["velocity"]),
            "goal": torch.from_numpy(b["goal"]),
        }
    )
    loss_naive = loss_of(out)
    loss_naive.backward()
    tol = 1e-12 if dtype == torch.float64 else 1e-5
    assert abs(loss_fast.item() - loss_naive.item()) <= tol * max(1.0, abs(loss_naive.item()))
    for n, p in model.named_parameters():
        assert p.grad.abs().sum() > 0, n
        torch.testing.assert_close(g_fast[n], p.grad, rtol=tol * 10, atol=tol)


def test_collected_logp_and_value_match_recomputation():
    """Incremental encoding during collection gives the same numbers as the update's path."""
    model, st, _ = _rollout(dtype=torch.float64)
    b = st.chunk_batch(st.chunks(S), S)
    with torch.no_grad():
        out = evaluate_batch(model, b)
        logp, _ = gaussian_logp_entropy(
            out.mean, model.log_std, torch.from_numpy(b["actions"]).double()
        )
    np.testing.assert_allclose(out.value.numpy(), b["values"], rtol=1e-5, atol=1e-5)
    np.testing.assert_allclose(logp.numpy(), b["logp"], rtol=1e-5, atol=1e-5)


def test_truncation_bootstraps_value_of_final_obs():
    torch.manual_seed(0)
    model = TinyNet().double()
    env = FakeNavVecEnv(num_envs=1, seed=3, max_steps=4)
    obs, _ = env.reset(seed=3)
    # drive away from the goal so the episode is truncated, not terminated
    env.goal[:] = [50.0, 0.0]
    obs = env._obs()
    state = RolloutState.start(obs, T)
    st = FrameRolloutStorage(1, 8, T)
    gen = torch.Generator().manual_seed(0)
    twin = FakeNavVecEnv(num_envs=1, seed=3, max_steps=4)
    twin.set_state(env.get_state())
    collect(env, model, st, state, 0.9, gen)
    assert st.dones[3, 0] == 1 and st.dones[:3, 0].sum() == 0
    # replay the same clipped actions on the twin to get the final observation and raw reward
    frames_f, frames_b, last_obs = [], [], obs
    for t in range(4):
        frames_f.append(last_obs["fpv"][0, -1])
        frames_b.append(last_obs["bev"][0, -1])
        a = np.clip(st.actions[t], [0, -1], [2, 1])
        last_obs, r, term, trunc, info = twin.step(a)
    assert trunc[0] and not term[0]
    final = info["final_obs"]
    frames_f.append(final["fpv"][0, -1])
    frames_b.append(final["bev"][0, -1])
    starts = np.zeros(5, bool)
    starts[0] = True
    win_f = torch.from_numpy(stack_history(np.stack(frames_f), starts, T)[-1])
    win_b = torch.from_numpy(stack_history(np.stack(frames_b), starts, T)[-1])
    with torch.no_grad():
        v_final = model(
            {
                "fpv": win_f[None],
                "bev": win_b[None],
                "velocity": torch.from_numpy(final["velocity"]),
                "goal": torch.from_numpy(final["goal"]),
            }
        ).value.item()
    assert st.rewards[3, 0] == pytest.approx(float(r[0]) + 0.9 * v_final, rel=1e-5, abs=1e-5)
