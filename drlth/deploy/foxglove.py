"""A recorded bag as an MCAP file of Foxglove schemas (``drlth deploy foxglove``).

Foxglove opens the ROS 2 bags of :mod:`.bag` as ROS messages; this file adds the views
Foxglove draws natively, written with ``foxglove-sdk``:

* ``/foxglove/fpv``: ``foxglove.RawImage`` mono8, the FPV mask scaled to 0/255;
* ``/foxglove/bev``: ``foxglove.Grid`` in ``base_link``, one uint8 field ``free`` (1 =
  seen free drivable ground), cell (0, 0) at the rear-right corner, columns along +y
  (left), rows along +x (ahead): the BEV flipped on both axes;
* ``/foxglove/scan``: ``foxglove.LaserScan`` in ``base_link``;
* ``/foxglove/agents``: ``foxglove.SceneUpdate`` in ``base_link``: pedestrians and
  cyclists as spheres, vehicles and static obstacles as cubes of their bounding circle;
* ``/foxglove/tf``: ``foxglove.FrameTransform`` odom -> base_link from the odometry.

Log times are the messages' header stamps.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from drlth.deploy import convert
from drlth.errors import ConfigError, SensorDataError

#: RGBA per agent class (1 pedestrian, 2 cyclist, 3 vehicle, 4 static).
CLASS_COLOR = {
    1: (1.0, 0.55, 0.0, 0.9),
    2: (0.9, 0.1, 0.6, 0.9),
    3: (0.2, 0.4, 1.0, 0.7),
    4: (0.5, 0.5, 0.5, 0.7),
}
CLASS_HEIGHT = {1: 1.75, 2: 1.7, 3: 1.5, 4: 1.0}


def _ts(fm, ns: int):
    return fm.Timestamp(sec=int(ns // 1_000_000_000), nsec=int(ns % 1_000_000_000))


def bag_to_foxglove(bag: str | Path, out: str | Path, robot, bev_cell: float = 30.0 / 64.0) -> dict:
    """Write the Foxglove views of the recorded ``bag`` to the MCAP file ``out``.

    :returns: the message count per Foxglove topic.
    :raises ConfigError: when ``out`` exists; :raises SensorDataError: on a bad bag.
    """
    import foxglove
    from foxglove import channels as fc
    from foxglove import messages as fm
    from rosbags.rosbag2 import Reader

    from drlth.deploy.bag import AGENTS_TOPIC

    out, bag = Path(out), Path(bag)
    if out.exists():
        raise ConfigError(f"output file {out} already exists")
    if not bag.exists():
        raise SensorDataError(f"bag not found: {bag}")
    tp = robot.topics
    base, odom = robot.base_frame, robot.odom_frame
    topics = {tp.fpv_mask.name: "fpv", tp.bev_map.name: "bev", tp.scan.name: "scan",
              tp.odom.name: "tf", AGENTS_TOPIC: "agents"}  # fmt: skip
    _, store = convert.rosbags_types()
    ctx = foxglove.Context()
    chans = {
        "fpv": fc.RawImageChannel("/foxglove/fpv", context=ctx),
        "bev": fc.GridChannel("/foxglove/bev", context=ctx),
        "scan": fc.LaserScanChannel("/foxglove/scan", context=ctx),
        "agents": fc.SceneUpdateChannel("/foxglove/agents", context=ctx),
        "tf": fc.FrameTransformChannel("/foxglove/tf", context=ctx),
    }
    counts = dict.fromkeys(chans, 0)
    half = 32 * bev_cell
    writer = foxglove.open_mcap(out, context=ctx)
    try:
        with Reader(bag) as reader:
            conns = [c for c in reader.connections if c.topic in topics]
            if not conns:
                raise SensorDataError(f"bag {bag} holds none of {', '.join(sorted(topics))}")
            for conn, bag_ns, raw in reader.messages(connections=conns):
                msg = store.deserialize_cdr(raw, conn.msgtype)
                kind = topics[conn.topic]
                hdr = getattr(msg, "header", None)
                ns = convert.stamp_ns(hdr) if hdr is not None else int(bag_ns)
                t = _ts(fm, ns)
                if kind == "fpv":
                    m = convert.fpv_from_image(msg).mask
                    out_msg = fm.RawImage(
                        timestamp=t, frame_id="camera", width=84, height=84, encoding="mono8",
                        step=84, data=(m * 255).astype(np.uint8).tobytes(),
                    )  # fmt: skip
                elif kind == "bev":
                    g = convert.bev_from_msg(msg).grid[::-1, ::-1]
                    out_msg = fm.Grid(
                        timestamp=t, frame_id=base,
                        pose=fm.Pose(position=fm.Vector3(x=-half, y=-half, z=0.0),
                                     orientation=fm.Quaternion(w=1.0)),
                        column_count=64, cell_size=fm.Vector2(x=bev_cell, y=bev_cell),
                        row_stride=64, cell_stride=1,
                        fields=[fm.PackedElementField(
                            name="free", offset=0, type=fm.PackedElementFieldNumericType.Uint8)],
                        data=np.ascontiguousarray(g, np.uint8).tobytes(),
                    )  # fmt: skip
                elif kind == "scan":
                    s = convert.scan_from_msg(msg)
                    end = s.angle_min + s.angle_increment * (s.ranges.size - 1)
                    out_msg = fm.LaserScan(
                        timestamp=t, frame_id=base, pose=fm.Pose(orientation=fm.Quaternion(w=1.0)),
                        start_angle=s.angle_min, end_angle=end,
                        ranges=[float(r) for r in s.ranges],
                    )  # fmt: skip
                elif kind == "tf":
                    o = convert.odom_from_msg(msg)
                    out_msg = fm.FrameTransform(
                        timestamp=t, parent_frame_id=odom, child_frame_id=base,
                        translation=fm.Vector3(x=o.x, y=o.y, z=0.0),
                        rotation=fm.Quaternion(z=math.sin(o.yaw / 2), w=math.cos(o.yaw / 2)),
                    )  # fmt: skip
                else:
                    out_msg = fm.SceneUpdate(entities=[_agents(fm, t, base, msg)])
                chans[kind].log(out_msg, log_time=ns)
                counts[kind] += 1
    finally:
        writer.close()
    return {f"/foxglove/{k}": v for k, v in counts.items()}


def _agents(fm, t, frame: str, msg):
    a = np.asarray(msg.data, np.float32).reshape(-1, 7)
    spheres, cubes = [], []
    for px, py, _vx, _vy, r, cls, valid in a:
        if valid < 0.5:
            continue
        c = int(round(cls))
        h = CLASS_HEIGHT.get(c, 1.0)
        pose = fm.Pose(position=fm.Vector3(x=float(px), y=float(py), z=h / 2),
                       orientation=fm.Quaternion(w=1.0))  # fmt: skip
        color = fm.Color(**dict(zip("rgba", CLASS_COLOR.get(c, (1.0, 1.0, 1.0, 1.0)))))
        d = 2.0 * float(r)
        if c in (1, 2):
            spheres.append(
                fm.SpherePrimitive(pose=pose, size=fm.Vector3(x=d, y=d, z=h), color=color)
            )
        else:
            cubes.append(fm.CubePrimitive(pose=pose, size=fm.Vector3(x=d, y=d, z=h), color=color))
    return fm.SceneEntity(timestamp=t, frame_id=frame, id="agents", spheres=spheres, cubes=cubes)
