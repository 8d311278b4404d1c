"""Record a simulated episode as a ROS 2 bag, and replay a bag through the Navigator.

Both use ``rosbags`` (pure Python; rosbag2 format version 8, sqlite3 or MCAP storage).

* :func:`record_episode` (``drlth sim record``): the Navigator drives one episode of a
  task in the closed loop (:func:`drlth.deploy.simlink.drive`); each control step writes,
  all with the step's stamp, the FPV mask and BEV map (``sensor_msgs/Image`` mono8: the
  simulator renders masks, not camera images), the LiDAR (``sensor_msgs/LaserScan``),
  the current subgoal (``geometry_msgs/PoseStamped``), the ground-truth agents
  (``std_msgs/Float32MultiArray``, ``/drlth/agents``), the odometry (last), then the
  command (``/cmd_vel``) and its status (``std_msgs/String`` JSON). The writer is closed
  on every exit; SIGINT or SIGTERM ends the recording between two steps, never inside
  one, so the bag holds whole steps, its ``metadata.yaml`` agrees with its storage, and
  it is readable.
* :func:`replay_bag` (``drlth deploy replay``): messages are read in order, checked
  (the needed topics exist, header stamps never go back), grouped by header stamp and fed
  to a fresh Navigator; a group holding odometry is a control tick. Its commands and
  status go to a new bag; when the input holds ``/cmd_vel`` they are compared with it.
"""

from __future__ import annotations

import contextlib
import json
import math
import signal
from collections import defaultdict
from pathlib import Path

import numpy as np

from drlth.deploy import convert
from drlth.deploy.config import TOPIC_TYPES, RobotConfig, input_keys
from drlth.errors import ConfigError, SensorDataError

AGENTS_TOPIC = "/drlth/agents"
#: The raw LiDAR cloud of ``drlth sim record --raw-sensors`` (sensor_msgs/PointCloud2).
POINTS_TOPIC = "/drlth/points"


def _storage(name: str):
    from rosbags.rosbag2 import StoragePlugin

    if name not in ("mcap", "sqlite3"):
        raise ConfigError(f"unknown bag storage {name!r}; choose mcap or sqlite3")
    return StoragePlugin.MCAP if name == "mcap" else StoragePlugin.SQLITE3


class _Interrupts:
    """SIGINT and SIGTERM end a recording between two of its steps, never inside one.

    Python raises ``KeyboardInterrupt`` between any two bytecodes; one that lands inside
    ``rosbags``' ``Writer.write`` (after the storage took the message, before the topic's
    count went up) leaves a bag whose ``metadata.yaml`` disagrees with its storage, one
    inside a step leaves the step half written, and one inside ``Writer.close`` leaves no
    ``metadata.yaml``. While recording, both signals are turned into ``KeyboardInterrupt``;
    inside :meth:`step` (a step's messages, and the closing of the bag) the signal is only
    noted, and raised when that is done. SIGINT is left alone when it is not
    Python's default handler (ignored, say, as a shell's background job inherits it).
    """

    def __init__(self) -> None:
        self.in_step = False
        self.pending = False

    def _handler(self, signum, frame) -> None:
        if self.in_step:
            self.pending = True
        else:
            raise KeyboardInterrupt

    @contextlib.contextmanager
    def installed(self):
        olds = {}
        try:
            for sig in (signal.SIGTERM, signal.SIGINT):
                cur = signal.getsignal(sig)
                if sig == signal.SIGINT and cur is not signal.default_int_handler:
                    continue
                olds[sig] = signal.signal(sig, self._handler)
        except ValueError:  # not the main thread: leave signals alone
            pass
        try:
            yield self
        finally:
            for sig, old in olds.items():
                signal.signal(sig, old)

    @contextlib.contextmanager
    def step(self):
        self.in_step = True
        try:
            yield
        finally:
            self.in_step = False
        if self.pending:
            self.pending = False
            raise KeyboardInterrupt


class BagWriter:
    """A rosbags writer with one connection per topic, closed on exit."""

    def __init__(
        self, path: str | Path, storage: str = "mcap", interrupts: _Interrupts | None = None
    ) -> None:
        """``interrupts``: the recording's installed :class:`_Interrupts`; a signal that
        arrives while the bag is being closed then waits until it is closed (without one,
        a fresh instance that no handler reports to, so closing just closes)."""
        from rosbags.rosbag2 import Writer

        path = Path(path)
        if path.exists():
            raise ConfigError(f"output bag {path} already exists; choose a new folder")
        self.types, self.store = convert.rosbags_types()
        self.writer = Writer(path, version=8, storage_plugin=_storage(storage))
        self.conns: dict[str, object] = {}
        self.count = 0
        self.interrupts = interrupts or _Interrupts()

    def __enter__(self) -> BagWriter:
        self.writer.open()
        return self

    def __exit__(self, *exc) -> None:
        with self.interrupts.step():
            self.writer.close()

    def write(self, topic: str, ns: int, msg) -> None:
        """Serialise ``msg`` (a rosbags message) on ``topic`` at ``ns`` nanoseconds."""
        t = msg.__msgtype__
        if topic not in self.conns:
            self.conns[topic] = self.writer.add_connection(topic, t, typestore=self.store)
        self.writer.write(self.conns[topic], ns, self.store.serialize_cdr(msg, t))
        self.count += 1


def record_episode(
    out: str | Path,
    robot: RobotConfig,
    nav,
    town: str = "Town02",
    task: int = 1,
    seed: int = 0,
    storage: str = "mcap",
    max_steps: int | None = None,
    raw_sensors: bool = False,
) -> dict:
    """Drive one episode with the Navigator ``nav`` and write it to the bag ``out``.

    :param raw_sensors: also render the raw sensors (:mod:`drlth.sim.sensors.raw`) at every
        step and write the RGB image (``sensor_msgs/Image`` rgb8 on ``topics.camera``, frame
        ``camera``) and the LiDAR cloud (``sensor_msgs/PointCloud2`` x, y, z, intensity on
        :data:`POINTS_TOPIC`, frame ``lidar``: the sensor frame, z from the LiDAR, as
        ``drlth data export`` writes it). The Navigator still drives on the masks.
    :returns: the episode summary (``outcome``, ``steps``, ``messages``, ``path``).
    """
    import gymnasium

    import drlth.envs  # noqa: F401  (registers the ids)
    from drlth.deploy.simlink import drive
    from drlth.sim.scenario import task_scenario

    task_scenario(town, task)  # a clear error for an unknown task
    env = gymnasium.make(f"DRLTH/{town}-Task{task}-v0").unwrapped
    tp = robot.topics
    base, odom_frame = robot.base_frame, robot.odom_frame
    stamped = tp.cmd_vel.type.endswith("TwistStamped")
    rig = frames = None
    if raw_sensors:
        from drlth.sim.sensors.raw import RawSensorRig, cloud

        rig = RawSensorRig.from_world(env.core.world)
        frames = rig.allocate(env.core.world.num_envs)
        mount = np.float32(rig.config.lidar.mount_height)
    with _Interrupts().installed() as interrupts, BagWriter(out, storage, interrupts) as bag:
        ty = bag.types

        def on_step(t, inputs, cmd):
            with interrupts.step():
                write_step(t, inputs, cmd)

        def write_step(t, inputs, cmd):
            ns = convert.seconds_to_ns(t)
            fpv, bev, scan, goal, odom = inputs
            if rig is not None:
                rig.render_world(env.core.world, frames)
                pts, _ = cloud(frames, 0)
                xyz = pts[:, :3].copy()
                xyz[:, 2] -= mount  # the sensor frame
                bag.write(
                    tp.camera.name, ns, convert.rgb_image_msg(ty, ns, "camera", frames.rgb[0])
                )
                bag.write(POINTS_TOPIC, ns, convert.cloud_msg(ty, ns, "lidar", xyz, pts[:, 3]))
            bag.write(tp.fpv_mask.name, ns, convert.image_msg(ty, ns, base, fpv.mask))
            bag.write(tp.bev_map.name, ns, convert.image_msg(ty, ns, base, bev.grid))
            bag.write(tp.scan.name, ns, convert.scan_msg(ty, ns, base, scan))
            bag.write(tp.goal.name, ns, convert.pose_msg(ty, ns, odom_frame, goal.x, goal.y))
            bag.write(
                AGENTS_TOPIC, ns, convert.agents_msg(ty, env.core.world.agents_robot_frame()[0])
            )
            bag.write(tp.odom.name, ns, convert.odom_msg(ty, ns, odom_frame, base, odom))
            bag.write(tp.cmd_vel.name, ns, convert.twist_msg(ty, cmd, stamped, base))
            bag.write(tp.status.name, ns, convert.status_msg(ty, cmd))

        result = drive(env, nav, seed, max_steps=max_steps, on_step=on_step)
    return {
        "path": str(out),
        "town": town,
        "task": task,
        "seed": seed,
        "outcome": result["outcome"],
        "collision": result["collision"],
        "steps": result["steps"],
        "time_s": round(result["time_s"], 3),
        "messages": bag.count,
        "commands": result["commands"],
    }


def read_inputs(path: str | Path, robot: RobotConfig):
    """The bag's Navigator inputs, grouped by header stamp, checked.

    :returns: (groups, recorded): groups a list of (ns, [input, ...], has_odom) in stamp
        order; recorded a dict ns -> (v, w) of the bag's own ``cmd_vel`` (may be empty).
    :raises SensorDataError: on a missing bag, missing topics, a wrong message type or
        header stamps that go back in time on a topic.
    """
    from rosbags.rosbag2 import Reader

    path = Path(path)
    if not path.exists():
        raise SensorDataError(f"bag not found: {path}")
    tp = robot.topics
    wanted = {getattr(tp, k).name: k for k in input_keys(robot)}
    _, store = convert.rosbags_types()
    try:
        reader = Reader(path)
        reader.open()
    except Exception as exc:  # rosbags raises its own error types for a broken bag
        raise SensorDataError(f"cannot open bag {path}: {exc}") from None
    try:
        present = {c.topic: c.msgtype for c in reader.connections}
        missing = [f"{n} ({k})" for n, k in wanted.items() if n not in present]
        if missing:
            raise SensorDataError(
                f"bag {path} lacks the topics {', '.join(missing)}; it has "
                f"{', '.join(sorted(present)) or 'none'}"
            )
        conv = {}
        for name, key in wanted.items():
            allowed = TOPIC_TYPES[key]
            if present[name] not in allowed:
                raise SensorDataError(
                    f"topic {name} holds {present[name]}, expected {' or '.join(allowed)}"
                )
            conv[name] = convert.converter(key, present[name])
        cmd_name = tp.cmd_vel.name
        conns = [c for c in reader.connections if c.topic in wanted or c.topic == cmd_name]
        groups: dict[int, list] = defaultdict(list)
        odom_at: set[int] = set()
        recorded: dict[int, tuple[float, float]] = {}
        last: dict[str, int] = {}
        for conn, bag_ns, raw in reader.messages(connections=conns):
            msg = store.deserialize_cdr(raw, conn.msgtype)
            hdr = getattr(msg, "header", None)
            ns = convert.stamp_ns(hdr) if hdr is not None else int(bag_ns)
            if conn.topic in last and ns < last[conn.topic]:
                raise SensorDataError(
                    f"out-of-order timestamps on {conn.topic}: {ns * 1e-9:.9f} s after "
                    f"{last[conn.topic] * 1e-9:.9f} s"
                )
            last[conn.topic] = ns
            if conn.topic == cmd_name:
                recorded[ns] = convert.twist_values(msg)
                continue
            groups[ns].append(conv[conn.topic](msg))
            if wanted[conn.topic] == "odom":
                odom_at.add(ns)
    finally:
        reader.close()
    out = [(ns, groups[ns], ns in odom_at) for ns in sorted(groups)]
    return out, recorded


def replay_bag(
    bag: str | Path, robot: RobotConfig, out: str | Path, storage: str = "mcap", nav=None
) -> dict:
    """Run a fresh Navigator over ``bag`` and write its commands and status to ``out``.

    :returns: ``ticks``, ``states`` (counts), ``commands`` [N, 2] (not JSON; popped by the
        CLI), and with a recorded ``cmd_vel``: ``compared`` and ``max_abs_diff``.
    """
    from drlth.deploy.navigator import Navigator

    groups, recorded = read_inputs(bag, robot)
    nav = nav or Navigator(robot)
    nav.reset()
    tp = robot.topics
    stamped = tp.cmd_vel.type.endswith("TwistStamped")
    states: dict[str, int] = defaultdict(int)
    cmds, diffs = [], []
    with _Interrupts().installed() as interrupts, BagWriter(out, storage, interrupts) as w:
        for ns, inputs, tick in groups:
            for m in inputs:
                nav.update(m)
            if not tick:
                continue
            cmd = nav.step(ns * 1e-9)
            with interrupts.step():
                w.write(
                    tp.cmd_vel.name, ns, convert.twist_msg(w.types, cmd, stamped, robot.base_frame)
                )
                w.write(tp.status.name, ns, convert.status_msg(w.types, cmd))
            states[cmd.state.value] += 1
            cmds.append((cmd.v, cmd.w))
            if ns in recorded:
                diffs.append(max(abs(cmd.v - recorded[ns][0]), abs(cmd.w - recorded[ns][1])))
    summary = {
        "bag": str(bag),
        "out": str(out),
        "ticks": len(cmds),
        "states": dict(states),
        "compared": len(diffs),
        "max_abs_diff": float(max(diffs)) if diffs else math.nan,
    }
    if not diffs:
        summary.pop("max_abs_diff")
    summary["commands"] = np.asarray(cmds, np.float64).reshape(-1, 2)
    return summary


def summary_json(summary: dict) -> str:
    """The summary as one JSON line (arrays left out)."""
    return json.dumps({k: v for k, v in summary.items() if not isinstance(v, np.ndarray)})
