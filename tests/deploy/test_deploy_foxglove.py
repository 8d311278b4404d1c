"""``drlth deploy foxglove``: a recorded bag as Foxglove-schema MCAP, decoded back."""

from dataclasses import replace

import numpy as np
import pytest
from deploy_helpers import sim_robot
from google.protobuf import descriptor_pb2, descriptor_pool, message_factory
from mcap.reader import make_reader

from drlth.cli.main import main
from drlth.deploy import convert
from drlth.deploy.bag import record_episode
from drlth.deploy.foxglove import bag_to_foxglove
from drlth.deploy.navigator import Navigator


def _decoded(path):
    """{topic: [decoded protobuf messages]} of an MCAP file, with its own schemas."""
    out, classes = {}, {}
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            if schema.id not in classes:
                fds = descriptor_pb2.FileDescriptorSet.FromString(schema.data)
                pool = descriptor_pool.DescriptorPool()
                for fd in fds.file:
                    pool.Add(fd)
                desc = pool.FindMessageTypeByName(schema.name)
                classes[schema.id] = message_factory.GetMessageClass(desc)
            out.setdefault(channel.topic, []).append(classes[schema.id].FromString(message.data))
    return out


@pytest.fixture(scope="module")
def recorded(tmp_path_factory, onnx_path):
    robot = sim_robot()
    robot = replace(robot, policy=replace(robot.policy, onnx=str(onnx_path)))
    path = tmp_path_factory.mktemp("fg") / "rec"
    record_episode(path, robot, Navigator(robot), task=2, seed=1_000_004, max_steps=40)
    return path


def test_foxglove_views_decode_to_the_recorded_data(tmp_path, recorded):
    from rosbags.rosbag2 import Reader

    counts = bag_to_foxglove(recorded, tmp_path / "fg.mcap", sim_robot())
    assert counts == {f"/foxglove/{k}": 40 for k in ("fpv", "bev", "scan", "agents", "tf")}
    msgs = _decoded(tmp_path / "fg.mcap")
    _, store = convert.rosbags_types()
    with Reader(recorded) as r:
        conns = [c for c in r.connections if c.topic in ("/drlth/bev_map", "/drlth/agents")]
        first, agents_all = {}, []
        for c, _, raw in r.messages(connections=conns):
            m = store.deserialize_cdr(raw, c.msgtype)
            first.setdefault(c.topic, m)
            if c.topic == "/drlth/agents":
                agents_all.append(np.asarray(m.data).reshape(-1, 7))
    grid = msgs["/foxglove/bev"][0]
    bev = convert.bev_from_msg(first["/drlth/bev_map"]).grid
    data = np.frombuffer(grid.data, np.uint8).reshape(64, 64)
    assert np.array_equal(data, bev[::-1, ::-1]) and grid.column_count == 64
    assert grid.cell_size.x == pytest.approx(30.0 / 64.0)
    # the last step (agents come into range as the robot drives)
    agents = agents_all[-1]
    valid = agents[agents[:, 6] > 0.5]
    entity = msgs["/foxglove/agents"][-1].entities[0]
    assert len(entity.spheres) == int(np.isin(valid[:, 5], (1, 2)).sum())
    assert len(entity.spheres) + len(entity.cubes) == len(valid) > 0
    fpv = msgs["/foxglove/fpv"][0]
    assert set(np.unique(np.frombuffer(fpv.data, np.uint8))) <= {0, 255}
    assert len(msgs["/foxglove/scan"][0].ranges) == 360


def test_foxglove_cli_errors(tmp_path, recorded, capsys):
    out = tmp_path / "a.mcap"
    assert main(["deploy", "foxglove", str(recorded), "--out", str(out)]) == 0
    assert main(["deploy", "foxglove", str(recorded), "--out", str(out)]) == 2
    assert "already exists" in capsys.readouterr().err
    assert main(["deploy", "foxglove", str(tmp_path / "none"), "--out", str(tmp_path / "b")]) == 2
    assert "bag not found" in capsys.readouterr().err
