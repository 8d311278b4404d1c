"""RGL: action set, kinematics, BEV road-edge points, lookahead choice, checkpoint round trip."""

import math

import numpy as np
import pytest
import torch

from drlth.errors import CheckpointError
from drlth.models.baselines import RGLNetwork
from drlth.rl.rgl import RGLActConfig, action_set, is_rgl_checkpoint, load_rgl_policy, lookahead
from drlth.rl.rgl.lookahead import select_actions
from drlth.rl.rgl.state import GraphState, edge_points, featurize, unicycle_displacement


def test_action_set_is_rgl_81_unicycle_actions_in_bounds():
    a = action_set(RGLActConfig())
    assert a.shape == (81, 2) and np.all(a[0] == 0)
    speeds = np.unique(a[1:, 0])
    expect = [(math.exp(k / 5) - 1) / (math.e - 1) * 2.0 for k in range(1, 6)]
    np.testing.assert_allclose(speeds, expect, rtol=1e-6)
    assert np.isclose(speeds[0], 0.2577, atol=1e-4) and speeds[-1] == pytest.approx(2.0)
    np.testing.assert_allclose(np.unique(a[1:, 1]), np.linspace(-1, 1, 16), atol=1e-6)


def test_unicycle_displacement_closed_form():
    v = torch.tensor([1.0, 1.0, 2.0])
    w = torch.tensor([0.0, math.pi / 2, -1.0])
    dx, dy, th = unicycle_displacement(v, w, 1.0)
    # straight 1 m; quarter circle of radius 2/pi; radius 2 arc of 1 rad to the right
    np.testing.assert_allclose(dx, [1.0, 2 / math.pi, 2 * math.sin(1.0)], atol=1e-6)
    np.testing.assert_allclose(dy, [0.0, 2 / math.pi, -2 * (1 - math.cos(1.0))], atol=1e-6)
    np.testing.assert_allclose(th, [0.0, math.pi / 2, -1.0], atol=1e-6)


def test_edge_points_find_the_first_blocked_cell():
    bev = np.ones((1, 64, 64), np.uint8)
    bev[0, :20, :] = 0  # blocked beyond x = (32 - 20) * c = 5.625 m ahead
    e = edge_points(bev, rays=4)
    c = 30 / 64
    assert e[0, 0, 2] == 1 and 5.625 <= e[0, 0, 0] <= 5.625 + c / 2 + 1e-6
    assert abs(e[0, 0, 1]) < 1e-6
    assert np.all(e[0, 1:, 2] == 0)  # left, behind, right: free up to the range


def test_featurize_robot_frame_features():
    obs = {
        "goal": np.array([[5.0, 0.0, 1.0]], np.float32),  # 5 m to the left
        "velocity": np.array([[1.0, -0.5]], np.float32),
        "agents": np.zeros((1, 32, 7), np.float32),
        "bev": np.ones((1, 1, 64, 64), np.uint8),
    }
    obs["agents"][0, 0] = [3.0, 1.0, -1.0, 0.0, 0.3, 1.0, 1.0]
    st = featurize(obs, edge_rays=8)
    np.testing.assert_allclose(st.goal[0], [0.0, 5.0], atol=1e-6)
    np.testing.assert_allclose(
        st.robot[0, :7], [0.5, -0.5, 0.0, 0.5, math.log1p(5), 0, 1], atol=1e-6
    )
    assert st.nodes.shape == (1, 40, 5) and st.mask[0].sum() == 1
    np.testing.assert_allclose(st.nodes[0, 0], [3.0, 1.0, -1.0, 0.0, 0.3])


class TableValue(torch.nn.Module):
    """Stub value network: V(s') read from a table indexed by the action that led to s'.

    The robot features of s' hold (v / v_max, w / w_max) of that action.
    """

    def __init__(self, actions: torch.Tensor, values: torch.Tensor) -> None:
        super().__init__()
        self.actions, self.values = actions, values

    def value(self, robot, nodes, mask):
        vw = robot[:, :2] * torch.tensor([2.0, 1.0])
        idx = (vw[:, None] - self.actions[None]).abs().sum(-1).argmin(-1)
        return self.values[idx]


def _state(agent=None):
    nodes = torch.zeros(1, 4, 5)
    mask = torch.zeros(1, 4, dtype=torch.bool)
    if agent is not None:
        nodes[0, 0] = torch.tensor(agent)
        mask[0, 0] = True
    goal = torch.tensor([[10.0, 0.0]])
    vel = torch.zeros(1, 2)
    from drlth.rl.rgl.state import robot_features

    return GraphState(robot_features(goal, vel), nodes, mask, goal, vel)


def test_lookahead_picks_the_action_of_highest_estimated_value():
    cfg = RGLActConfig()
    acts = torch.from_numpy(action_set(cfg))
    values = torch.zeros(81)
    values[37] = 100.0  # a value no reward difference can beat
    idx = select_actions(TableValue(acts, values), _state(), acts, cfg)
    assert idx.tolist() == [37]
    values = torch.arange(81, dtype=torch.float32) * 0.0
    values[80] = 3.0  # fastest, sharpest left
    values[5] = 2.0
    q = lookahead(TableValue(acts, values), _state(), acts, cfg)["q"]
    assert int(q.argmax()) == int(torch.argmax(q)) and q.shape == (1, 81)
    assert select_actions(TableValue(acts, values), _state(), acts, cfg).tolist() == [80]


def test_reward_estimate_by_hand_and_collision_veto():
    cfg = RGLActConfig()
    acts = torch.from_numpy(action_set(cfg))
    fast = int(((acts - torch.tensor([2.0, 1.0 / 15])).abs().sum(-1)).argmin())  # (2, +0.067)
    out = lookahead(TableValue(acts, torch.zeros(81)), _state(), acts, cfg)
    # stop: no progress, time -0.2, no speed bonus, no turn or acceleration penalty
    assert float(out["r_hat"][0, 0]) == pytest.approx(-0.2, abs=1e-6)
    # (2, w): progress ~0.4 m x 3, time -0.2, speed +0.3, turn -2 * 0.5 w^2, accel. -0.3 (cap)
    w = float(acts[fast, 1])
    dx, dy, _ = unicycle_displacement(torch.tensor([2.0]), torch.tensor([w]), 0.2)
    prog = 10.0 - math.hypot(10.0 - float(dx), float(dy))
    expect = 3 * prog - 0.2 + 0.3 - 2 * 0.5 * w * w - 0.3
    assert float(out["r_hat"][0, fast]) == pytest.approx(expect, abs=1e-5)
    # a pedestrian 0.3 m (surface to bumper) ahead: driving fast is a predicted collision,
    # stopping is not (footprint half-length 1.1 m, radius 0.3 m, margin 0.1 m)
    values = torch.zeros(81)
    values[fast], values[0] = 5.0, 3.0
    net = TableValue(acts, values)
    ped = [1.1 + 0.3 + 0.1 + 0.3, 0.0, 0.0, 0.0, 0.3]
    out = lookahead(net, _state(ped), acts, cfg)
    assert bool(out["collision"][0, fast]) and not bool(out["collision"][0, 0])
    assert int(out["q"][0].argmax()) != fast
    assert select_actions(net, _state(), acts, cfg).tolist() == [fast]  # without the pedestrian


def test_constant_velocity_agents_move_into_the_new_frame():
    cfg = RGLActConfig()
    acts = torch.from_numpy(action_set(cfg))[:1]  # stop
    seen = {}

    class Spy(torch.nn.Module):
        def value(self, robot, nodes, mask):
            seen["nodes"] = nodes.clone()
            return torch.zeros(robot.shape[0])

    lookahead(Spy(), _state([5.0, 1.0, -1.0, 0.5, 0.3]), acts, cfg)
    np.testing.assert_allclose(seen["nodes"][0, 0].numpy(), [4.8, 1.1, -1.0, 0.5, 0.3], atol=1e-6)


def test_checkpoint_round_trip(tmp_path):
    from drlth.rl.rgl.config import RGLConfig
    from drlth.rl.rgl.trainer import RGLTrainer

    tr = RGLTrainer(RGLConfig(), tmp_path / "run")
    path = tr.save()
    assert is_rgl_checkpoint(path) and is_rgl_checkpoint(tmp_path / "run")
    pol = load_rgl_policy(tmp_path / "run")
    for a, b in zip(pol.net.state_dict().values(), tr.net.state_dict().values()):
        assert torch.equal(a, b)
    obs = {
        "goal": np.array([8.0, 1.0, 0.0], np.float32),
        "velocity": np.zeros(2, np.float32),
        "agents": np.zeros((32, 7), np.float32),
        "bev": np.ones((6, 64, 64), np.uint8),
    }
    pol.reset(0)
    a1 = pol.act(obs)
    assert a1.shape == (2,) and a1.dtype == np.float32
    assert 0.0 <= a1[0] <= 2.0 and -1.0 <= a1[1] <= 1.0
    assert np.array_equal(pol.act(obs), a1)  # held for action_repeat = 2 steps
    (tmp_path / "bad").mkdir()
    with pytest.raises(CheckpointError):
        load_rgl_policy(tmp_path / "bad")
    assert not is_rgl_checkpoint(tmp_path / "bad")


def test_network_value_feeds_the_lookahead():
    torch.manual_seed(0)
    cfg = RGLActConfig()
    acts = torch.from_numpy(action_set(cfg))
    out = lookahead(RGLNetwork(), _state([4.0, 0.0, 0.0, 0.0, 0.3]), acts, cfg)
    assert out["q"].shape == (1, 81) and torch.isfinite(out["q"]).all()
