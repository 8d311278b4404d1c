"""Record a simulated episode as a ROS 2 bag; replay it through the Navigator."""

import os
import signal
import subprocess
import sys
import time
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from deploy_helpers import ROOT, sim_robot

from drlth.cli.main import main
from drlth.deploy import convert
from drlth.deploy.bag import BagWriter, read_inputs, record_episode, replay_bag
from drlth.deploy.navigator import Navigator
from drlth.deploy.types import Odometry
from drlth.errors import SensorDataError


def _robot(onnx_path):
    r = sim_robot()
    return replace(r, policy=replace(r.policy, onnx=str(onnx_path)))


@pytest.mark.parametrize("storage", ["mcap", "sqlite3"])
def test_replay_reproduces_the_live_commands(tmp_path, onnx_path, storage):
    robot = _robot(onnx_path)
    live = record_episode(
        tmp_path / "rec", robot, Navigator(robot), town="Town02", task=2, seed=1_000_001,
        storage=storage, max_steps=50,
    )  # fmt: skip
    assert live["steps"] == 50 and live["messages"] == 50 * 8
    rep = replay_bag(tmp_path / "rec", robot, tmp_path / "out", storage=storage)
    assert rep["ticks"] == 50 and rep["compared"] == 50
    err = np.abs(rep["commands"] - live["commands"]).max()
    assert err <= 1e-6 and rep["max_abs_diff"] <= 1e-6
    assert live["commands"][:, 0].mean() > 0.5  # the robot did drive
    # the written bag holds the commands and a status per tick
    from rosbags.rosbag2 import Reader

    with Reader(tmp_path / "out") as r:
        counts = {c.topic: c.msgcount for c in r.connections}
    assert counts == {"/cmd_vel": 50, "/drlth/status": 50}
    if storage == "mcap":  # the MCAP file also opens with the mcap library's own reader
        from mcap.reader import make_reader

        (mcap_file,) = (tmp_path / "rec").glob("*.mcap")
        with open(mcap_file, "rb") as f:
            summary = make_reader(f).get_summary()
        topics = {
            c.topic: summary.statistics.channel_message_counts[c.id]
            for c in summary.channels.values()
        }
        schemas = {s.name for s in summary.schemas.values()}
        assert topics["/odom"] == 50 and topics["/drlth/agents"] == 50
        assert {
            "sensor_msgs/msg/Image",
            "sensor_msgs/msg/LaserScan",
            "nav_msgs/msg/Odometry",
        } <= schemas


def test_cli_record_and_replay(tmp_path, onnx_path, capsys):
    import json

    rec, out = tmp_path / "rec", tmp_path / "out"
    args = ["--onnx", str(onnx_path), "--json"]
    assert (
        main(
            [
                "sim",
                "record",
                "--task",
                "1",
                "--seed",
                "3",
                "--out",
                str(rec),
                "--max-steps",
                "12",
                *args,
            ]
        )
        == 0
    )
    assert json.loads(capsys.readouterr().out)["steps"] == 12
    assert main(["deploy", "replay", str(rec), "--out", str(out), *args]) == 0
    summary = json.loads(capsys.readouterr().out)
    assert summary["compared"] == 12 and summary["max_abs_diff"] <= 1e-6
    # a second replay into the same folder is refused with a clear error
    assert main(["deploy", "replay", str(rec), "--out", str(out), *args]) == 2
    assert "already exists" in capsys.readouterr().err


def _odom_bag(path, stamps):
    with BagWriter(path, "sqlite3") as w:
        for s in stamps:
            ns = convert.seconds_to_ns(s)
            w.write(
                "/odom",
                ns,
                convert.odom_msg(w.types, ns, "odom", "base_link", Odometry(s, 0, 0, 0, 0, 0)),
            )


def test_bag_without_the_needed_topics(tmp_path, capsys):
    _odom_bag(tmp_path / "b", [0.0, 0.1])
    with pytest.raises(SensorDataError) as err:
        read_inputs(tmp_path / "b", sim_robot())
    msg = str(err.value)
    assert "/drlth/fpv_mask (fpv_mask)" in msg and "/scan (scan)" in msg and "/odom" in msg
    assert "/goal_pose" in msg and "\n" not in msg
    assert (
        main(["deploy", "replay", str(tmp_path / "b"), "--out", str(tmp_path / "o"), "--onnx", "x"])
        == 2
    )
    assert "lacks the topics" in capsys.readouterr().err
    with pytest.raises(SensorDataError, match="not found"):
        read_inputs(tmp_path / "nope", sim_robot())


def test_out_of_order_timestamps(tmp_path):
    robot = sim_robot(enabled=False)
    path = tmp_path / "b"
    with BagWriter(path, "mcap") as w:
        # bag times in order, header stamps going back on /odom
        for k, s in enumerate([0.0, 0.1, 0.05]):
            ns = convert.seconds_to_ns(s)
            bag_ns = k * 100_000_000
            w.write(
                "/odom",
                bag_ns,
                convert.odom_msg(w.types, ns, "odom", "base_link", Odometry(s, 0, 0, 0, 0, 0)),
            )
            w.write(
                "/drlth/fpv_mask",
                bag_ns,
                convert.image_msg(w.types, ns, "b", np.zeros((84, 84), np.uint8)),
            )
            w.write(
                "/drlth/bev_map",
                bag_ns,
                convert.image_msg(w.types, ns, "b", np.zeros((64, 64), np.uint8)),
            )
            w.write("/goal_pose", bag_ns, convert.pose_msg(w.types, ns, "odom", 5.0, 0.0))
    with pytest.raises(
        SensorDataError, match=r"out-of-order timestamps on /\w+: 0.050000000 s after 0.100000000 s"
    ):
        read_inputs(path, robot)


def test_wrong_message_type_on_a_topic(tmp_path):
    robot = sim_robot(enabled=False)
    path = tmp_path / "b"
    with BagWriter(path, "mcap") as w:
        for topic in ("/drlth/fpv_mask", "/drlth/bev_map"):
            w.write(topic, 0, convert.image_msg(w.types, 0, "b", np.zeros((84, 84), np.uint8)))
        w.write("/goal_pose", 0, convert.pose_msg(w.types, 0, "odom", 1.0, 2.0))
        w.write("/odom", 0, convert.pose_msg(w.types, 0, "odom", 1.0, 2.0))
    with pytest.raises(SensorDataError, match="topic /odom holds geometry_msgs/msg/PoseStamped"):
        read_inputs(path, robot)


def _cpu_seconds(pid: int) -> float:
    """User + system CPU time of a running process [s] (Linux ``/proc``; wall time elsewhere)."""
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return time.time()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


@pytest.mark.parametrize(("sig", "storage"), [(signal.SIGINT, "mcap"), (signal.SIGTERM, "sqlite3")])
def test_interrupted_recording_leaves_a_closed_readable_bag(tmp_path, onnx_path, sig, storage):
    out = tmp_path / "rec"
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    cmd = [sys.executable, "-m", "drlth.cli.main", "sim", "record", "--task", "2", "--seed", "9",
           "--out", str(out), "--onnx", str(onnx_path), "--storage", storage]  # fmt: skip
    # a shell's background job (nohup ... &) inherits SIGINT ignored, and Python keeps it
    # ignored: restore the default so the child turns SIGINT into KeyboardInterrupt
    proc = subprocess.Popen(
        cmd, env=env, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.PIPE,
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )  # fmt: skip

    def started() -> bool:  # the writer has opened its storage file
        return out.exists() and any(f.suffix in (".mcap", ".db3") for f in out.iterdir())

    deadline = time.time() + 120
    while not started() and time.time() < deadline and proc.poll() is None:
        time.sleep(0.05)
    # the episode (724 steps on this seed) takes seconds; MCAP buffers whole chunks, so
    # the file size says nothing about progress: interrupt half a second of the child's
    # CPU time in (not wall time: on a loaded machine half a second of wall time may be
    # too little for the first step)
    cpu0 = _cpu_seconds(proc.pid)
    while _cpu_seconds(proc.pid) - cpu0 < 0.5 and time.time() < deadline + 60:
        if proc.poll() is not None:
            break
        time.sleep(0.05)
    assert proc.poll() is None, "the recording ended before it could be interrupted"
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert proc.returncode == 130, err.decode()[-500:]
    assert (out / "metadata.yaml").is_file()
    from rosbags.rosbag2 import Reader

    with Reader(out) as r:
        counts = {c.topic: c.msgcount for c in r.connections}
        n = sum(1 for _ in r.messages())
    assert counts["/odom"] >= 1 and n == sum(counts.values())
    assert len(set(counts.values())) == 1, counts  # whole steps: every topic as often
    robot = sim_robot()
    groups, recorded = read_inputs(out, robot)
    assert len(groups) >= counts["/cmd_vel"] and len(recorded) == counts["/cmd_vel"]


@pytest.fixture
def python_sigint():
    """Python's own SIGINT handler, as in a foreground shell: a background job (``nohup
    ... &``) inherits SIGINT ignored, and a recording leaves an ignored SIGINT alone."""
    old = signal.signal(signal.SIGINT, signal.default_int_handler)
    yield
    signal.signal(signal.SIGINT, old)


@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT])
def test_a_signal_inside_a_step_ends_the_recording_after_the_step(tmp_path, sig, python_sigint):
    from rosbags.rosbag2 import Reader

    from drlth.deploy.bag import _Interrupts

    old_term = signal.getsignal(signal.SIGTERM)
    path, written = tmp_path / "b", []
    with pytest.raises(KeyboardInterrupt), BagWriter(path, "sqlite3") as w:
        msg = convert.pose_msg(w.types, 0, "odom", 1.0, 2.0)
        with _Interrupts().installed() as interrupts:
            for step in range(3):
                with interrupts.step():
                    w.write("/goal_pose", step, msg)
                    if step == 1:
                        os.kill(os.getpid(), sig)  # delivered at the next bytecode
                    w.write("/odom", step, msg)
                written.append(step)
    assert written == [0]
    # the handlers are the ones from before the recording again
    assert signal.getsignal(signal.SIGTERM) is old_term
    assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    with Reader(path) as r:
        counts = {c.topic: c.msgcount for c in r.connections}
        assert counts == {"/goal_pose": 2, "/odom": 2}
        assert sum(1 for _ in r.messages()) == 4


def test_a_signal_while_the_bag_closes_waits_until_it_is_closed(tmp_path):
    from rosbags.rosbag2 import Reader

    from drlth.deploy.bag import _Interrupts

    path = tmp_path / "b"
    with pytest.raises(KeyboardInterrupt):
        with _Interrupts().installed() as interrupts, BagWriter(path, "mcap", interrupts) as w:
            w.write("/odom", 0, convert.pose_msg(w.types, 0, "odom", 1.0, 2.0))
            close = w.writer.close

            def close_after_a_signal():
                os.kill(os.getpid(), signal.SIGTERM)  # delivered at the next bytecode
                close()

            w.writer.close = close_after_a_signal
    assert (path / "metadata.yaml").is_file()
    with Reader(path) as r:
        assert [c.msgcount for c in r.connections] == [1]


def test_cli_bad_arguments_are_one_line_errors(tmp_path, capsys):
    out = str(tmp_path / "r")
    assert main(["sim", "record", "--task", "3", "--out", out, "--onnx", "x.onnx"]) == 2
    assert "unknown task 3" in capsys.readouterr().err
    assert main(["sim", "record", "--out", out, "--onnx", str(tmp_path / "no.onnx")]) == 2
    assert "ONNX model not found" in capsys.readouterr().err
    bad = tmp_path / "robot.yaml"
    bad.write_text(
        "safety: {zones: [{name: s, type: stop, polygon: [[0, 0], [1, 0], [1, 1]]}], x: 1}\n"
    )
    assert main(["deploy", "replay", out, "--robot", str(bad), "--onnx", "x", "--out", out]) == 2
    err = capsys.readouterr().err
    assert "safety.x" in err and err.count("\n") == 1
