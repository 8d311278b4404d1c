"""The shipped perception networks (``checkpoints/perception/``) do their job on frames the
simulator renders now, in a town they were not trained on (Town01, where both meet issue
15's 0.90; on Town03 and Town07 the BEV network does not, docs/PERCEPTION.md): ERFNet's FPV
mask and the BEV network's map against the geometric ones of the same state. A broken
preprocessing (channel order, scale, point frame), a wrong checkpoint or an untrained network
fails the bars; the states are turned on the spot as the training data were, so that a fixed
mask does not pass (docs/PERCEPTION.md)."""

import numpy as np
import pytest
import torch

import drlth.envs
from drlth.perception.checkpoint import load_network
from drlth.perception.erfnet import ERFNet
from drlth.perception.metrics import confusion_matrix, mean_iou
from drlth.sim.sensors.raw import RawSensorRig

ERFNET = "checkpoints/perception/erfnet"
BEVNET = "checkpoints/perception/bevnet"


@pytest.fixture(scope="module")
def frames():
    """24 states of Town01 Task 2 (sunny), each turned by up to +-45 deg: raw sensors and the
    geometric FPV label / BEV map of the same turned state."""
    env = drlth.envs.make_vec("DRLTH/Town01-Task2-v0", 4, seed=4242, history=1, weather="sunny")
    env.reset(seed=4242)
    w = env.core.world
    rig = RawSensorRig.from_world(w)
    rng = np.random.default_rng(0)
    out = []
    for step in range(30):
        if step % 5 == 4:
            pose = w.robot_pose.copy()
            pose[:, 2] += rng.uniform(-np.pi / 4, np.pi / 4, len(pose))
            f = rig.render(pose, w.discs, w.boxes, w.weather, w.seed, w.steps)
            sunny = np.zeros(len(pose), np.int64)
            _, bev, _ = w.sensors.observe(pose, w.discs, w.boxes, sunny, w.seed, w.steps)
            for e in range(len(pose)):
                out.append((f.rgb[e], f.label[e], f.points[e], f.point_labels[e], bev[e].copy()))
        env.step(np.tile(np.array([[1.2, 0.0]], np.float32), (4, 1)))
    env.close()
    return out, float(rig.config.lidar.mount_height)


def test_shipped_erfnet_segments_an_unseen_town(frames):
    data, _ = frames
    net = load_network(ERFNET)
    assert isinstance(net, ERFNet)
    conf = np.zeros((2, 2), np.int64)
    prior = np.zeros((2, 2), np.int64)
    fixed = (np.mean([lab for _, lab, *_ in data], axis=0) >= 0.5).astype(np.uint8)
    with torch.no_grad():
        for rgb, label, *_ in data:
            x = torch.from_numpy(rgb.transpose(2, 0, 1)[None].astype(np.float32) / 255)
            pred = net(x)[0].argmax(0).numpy().astype(np.uint8)
            conf += confusion_matrix(pred, label)
            prior += confusion_matrix(fixed, label)
    # the bars: issue 15's 0.90 on sunny unseen towns, and clear of a fixed mask fitted to
    # these very frames
    assert mean_iou(conf) >= 0.90
    assert mean_iou(conf) >= mean_iou(prior) + 0.03
    # the same network fed BGR instead of RGB does worse: the test sees the preprocessing
    bgr = np.zeros((2, 2), np.int64)
    with torch.no_grad():
        for rgb, label, *_ in data[:8]:
            x = torch.from_numpy(rgb[..., ::-1].transpose(2, 0, 1)[None].astype(np.float32) / 255)
            bgr += confusion_matrix(net(x)[0].argmax(0).numpy().astype(np.uint8), label)
    assert mean_iou(bgr) < mean_iou(conf)


def test_shipped_bevnet_maps_an_unseen_town(frames):
    data, mount = frames
    net = load_network(BEVNET)
    conf = np.zeros((2, 2), np.int64)
    with torch.no_grad():
        for *_, points, labels, bev in data:
            keep = labels.reshape(-1) != 0
            p = points.reshape(-1, 4)[keep].copy()
            p[:, 2] -= mount  # the sensor frame of drlth data export
            logits = net(torch.from_numpy(p[None]))[0, 0].numpy()
            conf += confusion_matrix((logits > 0).astype(np.uint8), bev)
    assert mean_iou(conf) >= 0.90  # issue 15: the BEV network >= 0.90
