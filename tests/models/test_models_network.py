"""The whole network: registry, config, shapes, bounds, gradients, incremental inference."""

from __future__ import annotations

import pytest
import torch
from models_helpers import make_obs

from drlth.config import load_dataclass
from drlth.errors import CheckpointError, ConfigError
from drlth.models import DRLTH, MODELS, FrameCache, ModelConfig, build_model
from drlth.models.gham import GHAM, MLPFusion
from drlth.models.graph import PlainGNN
from drlth.models.tggat import TGGAT

NAMES = ("drlth", "drl-t", "drl-h")


def seeded(name: str, seed: int = 0, **kw) -> DRLTH:
    torch.manual_seed(seed)  # parameter init only
    return build_model(ModelConfig(name=name, **kw))


def test_registry_and_ablation_structure():
    assert {"drlth", "drl-t", "drl-h"} <= set(MODELS)
    full, t, h = (seeded(n) for n in NAMES)
    assert isinstance(full.temporal_fpv, TGGAT) and isinstance(full.fusion, GHAM)
    assert isinstance(t.temporal_fpv, TGGAT) and isinstance(t.fusion, MLPFusion)
    assert isinstance(h.temporal_fpv, PlainGNN) and isinstance(h.fusion, GHAM)
    assert isinstance(t, DRLTH) and isinstance(h, DRLTH)  # one implementation, two hooks


def test_config_is_strict():
    with pytest.raises(ConfigError, match="unknown config key"):
        load_dataclass(ModelConfig, {"name": "drlth", "heads": 2})
    with pytest.raises(ConfigError, match="unknown model"):
        build_model("nope")
    with pytest.raises(ConfigError, match="gat_heads"):
        ModelConfig(gat_heads=3)
    with pytest.raises(ConfigError, match="alpha_init"):
        ModelConfig(alpha_init=1.0)
    m = build_model({"name": "drl-h", "edge_threshold": 0.5})
    assert m.cfg.edge_threshold == 0.5 and m.cfg.name == "drl-h"


@pytest.mark.parametrize("name", NAMES)
def test_shapes_and_extras(name):
    model = seeded(name)
    out = model(make_obs(0, b=3))
    assert out.mean.shape == (3, 2) and out.value.shape == (3,)
    assert model.log_std.shape == (2,) and model.log_std.requires_grad
    ex = out.extras
    assert ex["adjacency_fpv"].shape == (3, 6, 6) and ex["adjacency_fpv"].dtype == torch.bool
    if name != "drl-h":
        assert ex["attention_fpv"].shape == (3, 2, 6, 6)
        assert ex["attention_bev"].shape == (3, 2, 6, 6)
    else:
        assert "attention_fpv" not in ex
    if name != "drl-t":
        torch.testing.assert_close(ex["alphas"], torch.full((3, 3), 0.5))  # [B, 3]
    else:
        assert "alphas" not in ex


def test_action_means_inside_bounds_even_when_saturated():
    model = seeded("drlth")
    with torch.no_grad():
        model.head.actor.bias.copy_(torch.tensor([50.0, -50.0]))
        out_hi = model(make_obs(1))
        model.head.actor.bias.copy_(torch.tensor([-50.0, 50.0]))
        out_lo = model(make_obs(1))
    for out in (out_hi, out_lo):
        assert (out.mean[:, 0] >= 0).all() and (out.mean[:, 0] <= 2).all()
        assert (out.mean[:, 1] >= -1).all() and (out.mean[:, 1] <= 1).all()
    torch.testing.assert_close(out_hi.mean, torch.tensor([[2.0, -1.0]]).expand(3, 2))
    # at initialisation the actor weights are small: means near (1, 0)
    out0 = seeded("drlth")(make_obs(1))
    torch.testing.assert_close(
        out0.mean, torch.tensor([[1.0, 0.0]]).expand(3, 2), atol=0.05, rtol=0
    )


def test_accepts_float_masks_like_uint8():
    model = seeded("drlth")
    obs = make_obs(2)
    obs_f = dict(obs, fpv=obs["fpv"].float(), bev=obs["bev"].float())
    torch.testing.assert_close(model(obs).mean, model(obs_f).mean)


@pytest.mark.parametrize("name", NAMES)
def test_gradients_reach_every_trainable_parameter(name):
    model = seeded(name, seed=3)
    obs = make_obs(3, b=4, flip=0.02)
    out = model(obs)
    off_diag = out.extras["adjacency_fpv"].sum() - 4 * 6
    assert off_diag > 0  # the attention parameters only learn through real edges
    logp = model.distribution(out).log_prob(torch.tensor([[1.2, 0.3]])).sum()
    loss = -logp + out.value.pow(2).mean()
    loss.backward()
    missing = [n for n, p in model.named_parameters() if p.grad is None or p.grad.abs().sum() == 0]
    assert not missing, f"no gradient for {missing}"


def test_forward_equals_encode_then_forward_features():
    model = seeded("drlth").eval()
    obs = make_obs(4, b=2)
    with torch.no_grad():
        full = model(obs)
        fr, fl = model.encode(obs["fpv"].flatten(0, 1), obs["bev"].flatten(0, 1))
        part = model.forward_features(
            fr.view(2, 6, -1), fl.view(2, 6, -1), obs["velocity"], obs["goal"]
        )
    torch.testing.assert_close(full.mean, part.mean)
    torch.testing.assert_close(full.value, part.value)


def test_frame_cache_padding_and_rolling():
    cache = FrameCache(2, history=3, dim=1)
    e = lambda a, b: torch.tensor([[a], [b]], dtype=torch.float32)  # [E, F]
    cache.push(e(1, 10), e(1, 10))
    assert cache.fr[:, :, 0].tolist() == [[1, 1, 1], [10, 10, 10]]
    cache.push(e(2, 20), e(2, 20))
    cache.push(e(3, 30), e(3, 30), reset=torch.tensor([False, True]))
    assert cache.fr[:, :, 0].tolist() == [[1, 2, 3], [30, 30, 30]]
    cache.reset([0])
    cache.push(e(4, 40), e(4, 40))
    assert cache.fr[:, :, 0].tolist() == [[4, 4, 4], [30, 30, 40]]


@pytest.mark.parametrize("name", NAMES)
def test_incremental_equals_full_recomputation(name):
    """Step E envs for 9 steps with episode resets; compare with stacks built from the frames."""
    model = seeded(name, seed=5).eval()
    g = torch.Generator().manual_seed(5)
    e, steps, t = 3, 9, 6
    fpv = (torch.rand(e, 1, 84, 84, generator=g) < 0.5) ^ (
        torch.rand(e, steps, 84, 84, generator=g) < 0.03
    )
    bev = (torch.rand(e, 1, 64, 64, generator=g) < 0.5) ^ (
        torch.rand(e, steps, 64, 64, generator=g) < 0.03
    )
    fpv, bev = fpv.to(torch.uint8), bev.to(torch.uint8)
    vel = torch.rand(e, steps, 2, generator=g)
    goal = torch.rand(e, steps, 3, generator=g) * 10
    resets = torch.zeros(e, steps, dtype=torch.bool)
    resets[1, 4] = True  # env 1 starts a new episode at step 4
    resets[2, 7] = True
    cache = model.new_cache(e)
    start = torch.zeros(e, dtype=torch.long)
    n_edges = 0
    with torch.no_grad():
        for k in range(steps):
            inc = model.step(cache, fpv[:, k], bev[:, k], vel[:, k], goal[:, k], resets[:, k])
            start = torch.where(resets[:, k], torch.full_like(start, k), start)
            # the environment's stack: frames k-5..k, clamped at the episode's first frame
            idx = torch.stack([(torch.arange(k - t + 1, k + 1)).clamp_min(int(s)) for s in start])
            rows = torch.arange(e).unsqueeze(1)
            obs = {"fpv": fpv[rows, idx], "bev": bev[rows, idx], "velocity": vel[:, k]}
            obs["goal"] = goal[:, k]
            full = model(obs)
            torch.testing.assert_close(inc.mean, full.mean, atol=1e-5, rtol=1e-5)
            torch.testing.assert_close(inc.value, full.value, atol=1e-5, rtol=1e-5)
            assert torch.equal(inc.extras["adjacency_bev"], full.extras["adjacency_bev"])
            n_edges += int(full.extras["adjacency_bev"].sum())
    assert n_edges > e * steps * t  # graphs had edges besides the self-loops


def test_checkpoint_roundtrip_and_errors(tmp_path):
    from drlth.models.checkpoint import load_model, save_model

    model = seeded("drl-h", seed=7, edge_threshold=0.7).eval()
    save_model(model, tmp_path / "ck")
    loaded = load_model(tmp_path / "ck")
    assert loaded.cfg == model.cfg and type(loaded) is type(model)
    obs = make_obs(7, b=2)
    with torch.no_grad():
        torch.testing.assert_close(loaded(obs).mean, model(obs).mean, atol=0, rtol=0)
    with pytest.raises(CheckpointError, match="no config.json"):
        load_model(tmp_path / "missing")
    (tmp_path / "ck" / "config.json").write_text('{"model": {"name": "drlth"}}')
    with pytest.raises(CheckpointError, match="do not match"):
        load_model(tmp_path / "ck")


def test_loads_the_trainer_checkpoint_layout(tmp_path):
    from drlth.checkpoint import save_checkpoint
    from drlth.models.checkpoint import load_model

    model = seeded("drl-t", seed=8).eval()
    opt = torch.optim.Adam(model.parameters(), lr=1e-4)
    state = {"config": {"model": {"name": "drl-t"}}}
    root = tmp_path / "checkpoints"
    save_checkpoint(root, "step-1", model.state_dict(), opt.state_dict(), {}, state)
    obs = make_obs(8, b=2)
    for where in (tmp_path / "checkpoints" / "step-1", tmp_path):  # checkpoint, then run dir
        loaded = load_model(where)
        assert type(loaded) is type(model)
        with torch.no_grad():
            torch.testing.assert_close(loaded(obs).mean, model(obs).mean, atol=0, rtol=0)


@pytest.mark.parametrize("name", NAMES)
def test_forward_indexed_equals_gathered_windows(name, gen):
    """The frame-aware update's path (per-frame TG-GAT terms once per distinct frame) gives
    the outputs and gradients of gathering the windows first."""
    model = seeded(name, feature_dim=32, fusion_hidden=32)
    fr = torch.randn(11, 32, generator=gen, requires_grad=True)
    fl = torch.randn(11, 32, generator=gen, requires_grad=True)
    fl.data[4] = fl.data[3] * 2.0  # parallel frames: a cosine edge for the graph
    window = torch.tensor([[0, 0, 1, 2, 3, 4], [5, 6, 7, 8, 9, 10], [3, 4, 4, 4, 4, 4]])
    vel, goal = torch.rand(3, 2, generator=gen), torch.rand(3, 3, generator=gen)
    a = model.forward_indexed(fr, fl, window, vel, goal)
    b = model.forward_features(fr[window], fl[window], vel, goal)
    torch.testing.assert_close(a.mean, b.mean, atol=1e-6, rtol=1e-5)
    torch.testing.assert_close(a.value, b.value, atol=1e-6, rtol=1e-5)
    assert torch.equal(a.extras["adjacency_bev"], b.extras["adjacency_bev"])
    assert a.extras["adjacency_bev"][2, 0, 1]  # the edge exists
    params = [fr, fl, *model.parameters()]
    ga = torch.autograd.grad(a.mean.sum() + a.value.sum(), params, allow_unused=True)
    gb = torch.autograd.grad(b.mean.sum() + b.value.sum(), params, allow_unused=True)
    for x, y in zip(ga, gb, strict=True):
        assert (x is None) == (y is None)
        if x is not None:
            torch.testing.assert_close(x, y, atol=1e-5, rtol=1e-4)


@pytest.mark.parametrize("name", ("drlth", "drl-t"))
def test_encoder_channels_set_the_cnn_widths_and_survive_a_checkpoint(name, tmp_path):
    from drlth.models.checkpoint import load_model, save_model

    narrow = seeded(name, encoder_channels=(8, 12, 4)).eval()
    default = seeded(name).eval()
    convs = [m for m in narrow.bev_encoder.conv if isinstance(m, torch.nn.Conv2d)]
    assert [c.out_channels for c in convs] == [8, 12, 4]
    assert narrow.bev_encoder.fc.in_features == 4 * 8 * 8
    assert [m.out_channels for m in default.bev_encoder.conv if hasattr(m, "out_channels")] == [
        16, 32, 32,
    ]  # fmt: skip
    n = sum(p.numel() for p in narrow.parameters())
    assert n < sum(p.numel() for p in default.parameters())
    obs = make_obs(3, b=2)
    with torch.no_grad():
        out = narrow(obs)
    assert out.mean.shape == (2, 2) and torch.isfinite(out.mean).all()
    save_model(narrow, tmp_path / "ck")
    loaded = load_model(tmp_path / "ck")
    assert loaded.cfg.encoder_channels == (8, 12, 4)
    with torch.no_grad():
        torch.testing.assert_close(loaded(obs).mean, out.mean, atol=0, rtol=0)


@pytest.mark.parametrize("name,history", [("mmrl", 1), ("alvo", 6)])
def test_baselines_take_the_encoder_channels(name, history):
    model = seeded(name, history=history, encoder_channels=(8, 12, 4))
    convs = [m for m in model.bev_encoder.conv if isinstance(m, torch.nn.Conv2d)]
    assert [c.out_channels for c in convs] == [8, 12, 4]


def test_encoder_channels_are_checked():
    with pytest.raises(ConfigError, match="encoder_channels"):
        ModelConfig(encoder_channels=(16, 0, 32))
    with pytest.raises(ConfigError, match="encoder_channels"):
        load_dataclass(ModelConfig, {"name": "drlth", "encoder_channels": [16, 32]})
