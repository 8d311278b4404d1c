"""Forward passes, action bounds and input dependence of the MMRL, ALVO and RGL networks."""

import pytest
import torch

import drlth.models.baselines  # noqa: F401  (registers the baselines)
from drlth.errors import ConfigError
from drlth.models import MODELS, ModelConfig, build_model
from drlth.models.baselines import ALVO, MMRL, RGLNetwork


def _obs(b, t, seed=0):
    g = torch.Generator().manual_seed(seed)
    return {
        "fpv": torch.randint(0, 2, (b, t, 84, 84), generator=g, dtype=torch.uint8),
        "bev": torch.randint(0, 2, (b, t, 64, 64), generator=g, dtype=torch.uint8),
        "velocity": torch.rand(b, 2, generator=g) * torch.tensor([2.0, 2.0]) - torch.tensor([0, 1]),
        "goal": torch.cat([torch.rand(b, 1, generator=g) * 50, torch.randn(b, 2, generator=g)], 1),
    }


def test_registered_names():
    assert MODELS["mmrl"] is MMRL and MODELS["alvo"] is ALVO and MODELS["rgl"] is RGLNetwork


@pytest.mark.parametrize("name,t", [("mmrl", 1), ("alvo", 6)])
def test_forward_shapes_and_action_bounds(name, t):
    torch.manual_seed(0)
    m = build_model(ModelConfig(name=name, history=t))
    # push the actor to saturation: the bounded means must still lie inside the action box
    with torch.no_grad():
        m.head.actor.weight.mul_(1e4)
        m.head.actor.bias.copy_(torch.tensor([50.0, -50.0]))
    out = m(_obs(5, t))
    assert out.mean.shape == (5, 2) and out.value.shape == (5,)
    v, w = out.mean[:, 0], out.mean[:, 1]
    assert torch.all((v >= 0) & (v <= 2.0)) and torch.all((w >= -1.0) & (w <= 1.0))
    assert torch.allclose(v, torch.full_like(v, 2.0)) and torch.allclose(w, -torch.ones_like(w))


def test_mmrl_is_single_frame():
    with pytest.raises(ConfigError, match="single-frame"):
        build_model(ModelConfig(name="mmrl", history=6))


def test_mmrl_uses_both_modalities():
    torch.manual_seed(0)
    m = build_model(ModelConfig(name="mmrl", history=1)).eval()
    o = _obs(2, 1)
    base = m(o).value
    for key in ("fpv", "bev"):
        o2 = dict(o)
        o2[key] = 1 - o[key]
        assert not torch.allclose(m(o2).value, base), key


def test_alvo_ignores_fpv_but_sees_the_whole_bev_history():
    torch.manual_seed(0)
    m = build_model(ModelConfig(name="alvo", history=6)).eval()
    o = _obs(2, 6)
    base = m(o)
    o_fpv = dict(o, fpv=1 - o["fpv"])
    assert torch.equal(m(o_fpv).value, base.value)
    bev = o["bev"].clone()
    bev[:, 0] = 1 - bev[:, 0]  # only the oldest frame changes
    assert not torch.allclose(m(dict(o, bev=bev)).value, base.value)
    att = base.extras["attention_bev"]
    assert att.shape == (2, 2, 6, 6)
    assert torch.allclose(att.sum(-1), torch.ones(2, 2, 6))


def test_alvo_incremental_contract_matches_full_forward():
    torch.manual_seed(0)
    m = build_model(ModelConfig(name="alvo", history=6)).eval()
    o = _obs(3, 6)
    fr, fl = m.encode(o["fpv"].flatten(0, 1), o["bev"].flatten(0, 1))
    assert fr.shape == (18, 1) and fl.shape == (18, 256)
    out = m.forward_features(fr.view(3, 6, 1), fl.view(3, 6, -1), o["velocity"], o["goal"])
    assert torch.allclose(out.value, m(o).value, atol=1e-6)


def test_rgl_network_shapes_adjacency_and_masking():
    torch.manual_seed(0)
    net = RGLNetwork()
    robot, agents = torch.randn(3, 9), torch.randn(3, 6, 5)
    mask = torch.tensor([[1, 1, 0, 0, 0, 0], [1, 1, 1, 1, 1, 1], [0, 0, 0, 0, 0, 0]], dtype=bool)
    out = net(robot, agents, mask)
    assert out.value.shape == (3,) and out.next_agents.shape == (3, 6, 5)
    assert out.adjacency.shape == (3, 7, 7)
    assert torch.allclose(out.adjacency.sum(-1), torch.ones(3, 7))
    # masked columns carry no weight: row 0 attends to the robot and agents 0, 1 only
    assert torch.all(out.adjacency[0, :, 3:] < 1e-6)
    assert torch.allclose(out.adjacency[2, :, 0], torch.ones(7))
    # changing a masked agent changes nothing
    a2 = agents.clone()
    a2[0, 4] += 100.0
    assert torch.equal(net(robot, a2, mask).value[0], out.value[0])
    a2[0, 1] += 1.0  # a valid one does
    assert not torch.allclose(net(robot, a2, mask).value[0], out.value[0])


def test_rgl_layer_sizes_are_the_papers():
    net = RGLNetwork()
    sizes = [(m.in_features, m.out_features) for m in net.value_mlp if hasattr(m, "in_features")]
    assert sizes == [(32, 32), (32, 100), (100, 100), (100, 1)]
    emb = [(m.in_features, m.out_features) for m in net.robot_mlp if hasattr(m, "in_features")]
    hum = [(m.in_features, m.out_features) for m in net.human_mlp if hasattr(m, "in_features")]
    pred = [(m.in_features, m.out_features) for m in net.predictor if hasattr(m, "in_features")]
    assert emb == [(9, 64), (64, 32)] and hum == [(5, 64), (64, 32)]
    assert pred == [(32, 64), (64, 5)] and net.w_a.shape == (32, 32) and len(net.gcn) == 2
