"""``perception: learned`` in the env config: the observation's masks are the exported
networks' outputs on the raw sensors of the same state, checked against the networks run
by hand on the rig's own render (and the geometric masks where a modality has no network)."""

import numpy as np
import pytest
import torch

import drlth.envs
from drlth.envs.perception import BevnetMasks, ErfnetMasks
from drlth.errors import ConfigError
from drlth.perception.bevnet import BevNet, BevNetConfig
from drlth.perception.erfnet import ERFNet
from drlth.perception.export import export_bevnet, export_erfnet
from drlth.sim.sensors.raw import RawSensorRig

ENV = "DRLTH/Town02-Task2-v0"


@pytest.fixture(scope="module")
def onnx_files(tmp_path_factory):
    d = tmp_path_factory.mktemp("nets")
    torch.manual_seed(0)
    erf = ERFNet().eval()
    bev = BevNet(BevNetConfig(unet_widths=(8, 16, 32))).eval()
    (d / "erfnet.onnx").write_bytes(export_erfnet(erf))
    (d / "bevnet.onnx").write_bytes(export_bevnet(bev))
    return str(d / "erfnet.onnx"), str(d / "bevnet.onnx")


def by_hand(world, erf_path, bev_path):
    """The masks of the current state, computed outside the env: a fresh rig, the networks
    one env at a time, the cloud filtered point by point."""
    rig = RawSensorRig.from_world(world)
    f = rig.render_world(world)
    erf, bev = ErfnetMasks(erf_path), BevnetMasks(bev_path)
    mount = rig.config.lidar.mount_height
    half = world.sensor_config.bev_size * world.sensor_config.bev_cell / 2
    fpv, bevs = [], []
    for e in range(world.num_envs):
        fpv.append(erf(f.rgb[e : e + 1])[0])
        pts = []
        for p, lab in zip(f.points[e].reshape(-1, 4), f.point_labels[e].reshape(-1)):
            if lab != 0 and abs(p[0]) < half and abs(p[1]) < half:
                pts.append([p[0], p[1], p[2] - mount, p[3]])
        bevs.append(bev([np.array(pts, np.float32).reshape(-1, 4)])[0])
    return np.stack(fpv), np.stack(bevs)


def test_learned_masks_are_the_networks_outputs(onnx_files):
    erf, bev = onnx_files
    kw = dict(perception="learned", learned={"erfnet": erf, "bevnet": bev}, weather="rain")
    env = drlth.envs.make_vec(ENV, 2, seed=3, **kw)
    geo = drlth.envs.make_vec(ENV, 2, seed=3, weather="rain")
    obs, _ = env.reset(seed=3)
    gobs, _ = geo.reset(seed=3)
    rng = np.random.default_rng(0)
    for step in range(4):
        fpv, bevmap = by_hand(env.core.world, erf, bev)
        assert np.array_equal(obs["fpv"][:, -1], fpv), step
        assert np.array_equal(obs["bev"][:, -1], bevmap), step
        # the same states as the geometric env (the masks do not drive the world) ...
        assert np.array_equal(obs["goal"], gobs["goal"])
        assert np.array_equal(obs["velocity"], gobs["velocity"])
        # ... but other masks: a random network does not reproduce the geometric ones
        assert not np.array_equal(obs["fpv"][:, -1], gobs["fpv"][:, -1])
        a = rng.uniform([0.0, -1.0], [2.0, 1.0], (2, 2)).astype(np.float32)
        obs, *_ = env.step(a)
        gobs, *_ = geo.step(a)
    env.close()
    geo.close()


def test_one_network_keeps_the_other_modality_geometric(onnx_files):
    erf, _ = onnx_files
    env = drlth.envs.make_vec(ENV, 2, seed=5, perception="learned", learned={"erfnet": erf})
    geo = drlth.envs.make_vec(ENV, 2, seed=5)
    obs, _ = env.reset(seed=5)
    gobs, _ = geo.reset(seed=5)
    for _ in range(3):
        assert np.array_equal(obs["bev"], gobs["bev"])
        assert not np.array_equal(obs["fpv"], gobs["fpv"])
        a = np.tile(np.array([[1.0, 0.2]], np.float32), (2, 1))
        obs, *_ = env.step(a)
        gobs, *_ = geo.step(a)
    env.close()
    geo.close()


def test_learned_perception_is_deterministic(onnx_files):
    erf, bev = onnx_files
    kw = dict(perception="learned", learned={"erfnet": erf, "bevnet": bev})
    runs = []
    for _ in range(2):
        env = drlth.envs.make(ENV, **kw)
        obs, _ = env.reset(seed=11)
        frames = [obs["fpv"][-1].copy(), obs["bev"][-1].copy()]
        for _ in range(3):
            obs, *_ = env.step(np.array([1.5, -0.3], np.float32))
            frames += [obs["fpv"][-1].copy(), obs["bev"][-1].copy()]
        runs.append(frames)
        env.close()
    assert all(np.array_equal(a, b) for a, b in zip(*runs))


def test_bad_learned_perception_configs(onnx_files, tmp_path):
    erf, bev = onnx_files
    with pytest.raises(ConfigError, match="needs learned.erfnet and/or learned.bevnet"):
        drlth.envs.make(ENV, perception="learned")
    with pytest.raises(ConfigError, match="not found"):
        drlth.envs.make(ENV, perception="learned", learned={"erfnet": str(tmp_path / "x.onnx")})
    with pytest.raises(ConfigError, match="perception must be one of"):
        drlth.envs.make(ENV, perception="neural")
    with pytest.raises(ConfigError, match="perception is geometric"):
        drlth.envs.make(ENV, learned={"erfnet": erf})
    with pytest.raises(ConfigError, match="not an exported ERFNet"):
        drlth.envs.make(ENV, perception="learned", learned={"erfnet": bev})
    with pytest.raises(ConfigError, match="not an exported BEV network"):
        drlth.envs.make(ENV, perception="learned", learned={"bevnet": erf})
    bad = tmp_path / "bad.onnx"
    bad.write_bytes(b"not onnx")
    with pytest.raises(Exception, match="cannot load"):
        drlth.envs.make(ENV, perception="learned", learned={"erfnet": str(bad)})
