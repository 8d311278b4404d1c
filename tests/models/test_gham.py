"""GHAM (Eq. 16-25): alpha initialisation, pooled shapes, DiffPool oracle, one-cluster decision."""

from __future__ import annotations

import pytest
import torch

from drlth.models.gham import GHAM, diff_pool
from drlth.models.graph import cosine_adjacency, gcn_normalize


def seeded_gham(seed: int, **kw) -> GHAM:
    torch.manual_seed(seed)  # parameter init only
    return GHAM(**kw)


def inputs(gen: torch.Generator, b: int = 3):
    base = torch.randn(b, 1, 256, generator=gen)
    scale = torch.tensor([0.2, 0.3, 0.9, 0.4, 1.2, 0.25]).view(1, 6, 1)
    h_r = torch.relu(base + scale * torch.randn(b, 6, 256, generator=gen))
    h_l = torch.relu(torch.randn(b, 6, 256, generator=gen))
    return h_r, h_l, cosine_adjacency(h_r), cosine_adjacency(h_l)


@pytest.mark.parametrize("mode", ["conditioned", "scalar"])
def test_alpha_is_one_half_at_init_and_config_sets_it(mode):
    assert torch.equal(seeded_gham(0, alpha_mode=mode).alphas, torch.full((3,), 0.5))
    torch.testing.assert_close(
        seeded_gham(0, alpha_init=0.2, alpha_mode=mode).alphas, torch.full((3,), 0.2)
    )


def test_conditioned_alphas_start_at_one_half_for_every_input_then_vary(gen):
    gham = seeded_gham(0)
    a = gham(*inputs(gen))[1]["alphas"]
    b = gham(*inputs(gen))[1]["alphas"]
    assert a.shape == (3, 3)
    assert torch.equal(a, torch.full((3, 3), 0.5)) and torch.equal(b, a)
    with torch.no_grad():
        gham.alpha_net.weight.normal_(0.0, 0.05, generator=gen)
    a = gham(*inputs(gen))[1]["alphas"]
    b = gham(*inputs(gen))[1]["alphas"]
    assert not torch.allclose(a, b, atol=1e-3)  # different inputs, different alphas
    assert not torch.allclose(a[0], a[1], atol=1e-3)  # per sample, not one global value
    assert ((a > 0) & (a < 1)).all()


def test_scalar_weights_load_into_a_conditioned_gham_with_the_same_output(gen):
    old = seeded_gham(5, alpha_mode="scalar")
    with torch.no_grad():
        old.alpha_logit.copy_(torch.tensor([0.4, -1.0, 2.0]))
    new = seeded_gham(9)
    new.load_state_dict(old.state_dict(), strict=True)
    assert new.alpha_net.weight.abs().sum() == 0
    data = inputs(gen)
    torch.testing.assert_close(new(*data)[0], old(*data)[0])
    with pytest.raises(RuntimeError):  # a conditioned GHAM does not squeeze into scalars
        seeded_gham(1, alpha_mode="scalar").load_state_dict(new.state_dict())


def test_pooled_shapes_and_assignment_rows(gen):
    f_rl, ex = seeded_gham(0)(*inputs(gen))
    assert f_rl.shape == (3, 256)
    for m in ("fpv", "bev"):
        assert ex[f"s1_{m}"].shape == (3, 6, 2)
        assert ex[f"x2_{m}"].shape == (3, 2, 256)
        assert ex[f"a2_{m}"].shape == (3, 2, 2)
        assert ex[f"s2_{m}"].shape == (3, 2, 1)
        assert ex[f"x1_{m}"].shape == (3, 1, 256)
        assert ex[f"a1_{m}"].shape == (3, 1, 1)
        torch.testing.assert_close(ex[f"s1_{m}"].sum(-1), torch.ones(3, 6))  # row softmax
        torch.testing.assert_close(ex[f"s2_{m}"].sum(1), torch.ones(3, 1))  # over the 2 nodes
    assert ex["alphas"].shape == (3, 3)  # [B, 3]: conditioned by default
    assert seeded_gham(0, alpha_mode="scalar")(*inputs(gen))[1]["alphas"].shape == (3,)


@pytest.mark.parametrize("k", [2, 1])
def test_diff_pool_equals_pyg_dense_diff_pool(gen, k):
    from torch_geometric.nn.dense import dense_diff_pool

    x = torch.randn(4, 6, 256, generator=gen)
    adj = cosine_adjacency(x + torch.randn(4, 1, 256, generator=gen), 0.3).float()
    logits = torch.randn(4, 6, k, generator=gen)
    x_ref, adj_ref, _, _ = dense_diff_pool(x, adj, logits)
    x2, a2 = diff_pool(x, adj, torch.softmax(logits, -1))
    torch.testing.assert_close(x2, x_ref)
    torch.testing.assert_close(a2, adj_ref)


@pytest.mark.parametrize("mode", ["scalar", "conditioned"])
def test_forward_matches_a_hand_written_composition(gen, mode):
    """Eq. 16-25 written out again with plain tensor algebra from the layer's weights."""
    gham = seeded_gham(1, alpha_init=0.3, alpha_mode=mode)
    if mode == "conditioned":
        with torch.no_grad():
            gham.alpha_net.weight.normal_(0.0, 0.05, generator=gen)
    h_r, h_l, adj_r, adj_l = inputs(gen)
    f_rl, _ = gham(h_r, h_l, adj_r, adj_l)

    def pool(h, adj, g1, g2):
        a = adj.float()
        s1 = torch.softmax(gcn_normalize(a) @ (h @ g1.lin.weight.T + g1.lin.bias), -1)
        x2 = s1.transpose(1, 2) @ h
        a2 = s1.transpose(1, 2) @ a @ s1
        s2 = torch.softmax(gcn_normalize(a2) @ (x2 @ g2.lin.weight.T + g2.lin.bias), 1)
        return x2, (s2 * x2).sum(1)

    xr2, xr1 = pool(h_r, adj_r, gham.pool1_r, gham.pool2_r)
    xl2, xl1 = pool(h_l, adj_l, gham.pool1_l, gham.pool2_l)
    if mode == "scalar":
        a = 0.3
        a1 = a2 = a3 = torch.tensor(a)
    else:  # alpha_k = sigmoid(w_k . [X_l1, X_r1] + b_k), per sample
        w, bias = gham.alpha_net.weight, gham.alpha_net.bias
        theta = torch.cat([xl1, xr1], -1) @ w.T + bias  # [B, 3]
        a1, a2, a3 = (torch.sigmoid(theta[:, k]).view(-1, 1, 1) for k in range(3))
        a = a3[:, 0]
    expect = (
        (a1 * h_l + (1 - a1) * h_r).max(1).values
        + (a2 * xl2 + (1 - a2) * xr2).max(1).values
        + (a * xl1 + (1 - a) * xr1)
    )
    torch.testing.assert_close(f_rl, expect, atol=1e-5, rtol=1e-5)


def test_one_cluster_decision_nodes_vs_literal(gen):
    data = inputs(gen)
    # literal row-wise softmax over one cluster: S_2 == 1, X_1 = sum of the two clusters
    literal = seeded_gham(2, single_cluster_softmax="clusters")
    _, ex = literal(*data)
    assert torch.equal(ex["s2_fpv"], torch.ones(3, 2, 1))
    torch.testing.assert_close(ex["x1_fpv"][:, 0], ex["x2_fpv"].sum(1))
    # decision: normalise over nodes -> convex combination, GNN_2 receives a gradient
    nodes = seeded_gham(2)
    f_rl, ex = nodes(*data)
    s2 = ex["s2_fpv"]
    assert ((s2 > 0) & (s2 < 1)).all()
    f_rl.sum().backward()
    assert nodes.pool2_r.lin.weight.grad.abs().sum() > 0
    f_lit, _ = literal(*data)
    f_lit.sum().backward()
    assert (
        literal.pool2_r.lin.weight.grad is None or literal.pool2_r.lin.weight.grad.abs().sum() == 0
    )


def test_alpha_weights_lidar(gen):
    """alpha -> 1 gives LiDAR only: F_rl then no longer depends on the camera branch."""
    gham = seeded_gham(3, alpha_init=0.999999)
    h_r, h_l, adj_r, adj_l = inputs(gen)
    f1, _ = gham(h_r, h_l, adj_r, adj_l)
    f2, _ = gham(h_r * 3.0 + 1.0, h_l, adj_r, adj_l)
    torch.testing.assert_close(f1, f2, atol=1e-3, rtol=1e-4)


def test_old_checkpoints_load_with_scalar_alphas_and_the_shipped_one_is_conditioned(tmp_path):
    import json
    from pathlib import Path

    from drlth.models import build_model
    from drlth.models.checkpoint import load_model, save_model

    # a checkpoint written before ``alpha_mode`` existed (the first shipped policy's format):
    # a scalar-alpha model saved, then the key removed from its config
    torch.manual_seed(0)
    old = build_model({"name": "drlth", "feature_dim": 32, "fusion_hidden": 32,
                       "latent_dim": 16, "alpha_mode": "scalar"})  # fmt: skip
    path = save_model(old, tmp_path / "old")
    raw = json.loads((path / "config.json").read_text())
    del raw["model"]["alpha_mode"]
    (path / "config.json").write_text(json.dumps(raw))
    model = load_model(path)
    assert model.cfg.alpha_mode == "scalar" and model.fusion.alphas.shape == (3,)
    # a new save writes the key, and reloads as written
    again = load_model(save_model(model, tmp_path / "m"))
    assert again.cfg.alpha_mode == "scalar"
    assert json.loads((tmp_path / "m" / "config.json").read_text())["model"]["alpha_mode"]
    # the shipped policy (the one-command recipe) has input-conditioned alphas
    shipped = Path(__file__).resolve().parents[2] / "checkpoints" / "drlth-town02"
    assert load_model(shipped).cfg.alpha_mode == "conditioned"
