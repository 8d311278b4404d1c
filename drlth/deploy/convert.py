"""ROS 2 messages <-> the Navigator's typed inputs and commands, in pure Python.

The functions read and build messages by field name only, so they work on the message
classes of ``rosbags`` (bag record / replay, the tests) and of ``rclpy`` (the node,
:mod:`drlth.deploy.ros2`) alike. Builders take a :class:`MessageTypes`: the message
classes by ROS name and how a numeric array field is filled (numpy arrays for rosbags,
``array.array`` / lists for rclpy).

Stamps: a header stamp (sec, nanosec) is seconds ``sec + nanosec * 1e-9`` on the
Navigator's clock; :func:`stamp_ns` and :func:`ns_to_stamp` convert exactly in
nanoseconds.
"""

from __future__ import annotations

import json
import math
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from drlth.deploy.types import (
    BevMap,
    CameraImage,
    Command,
    FpvMask,
    Goal,
    Odometry,
    PointCloud,
    Route,
    Scan,
)
from drlth.errors import SensorDataError


@dataclass(frozen=True)
class MessageTypes:
    """Message classes by ROS 2 name, and how array fields are filled."""

    get: Callable[[str], type]
    u8: Callable[[np.ndarray], object] = lambda a: np.ascontiguousarray(a, np.uint8).reshape(-1)
    f32: Callable[[np.ndarray], object] = lambda a: np.ascontiguousarray(a, np.float32).reshape(-1)
    f64: Callable[[np.ndarray], object] = lambda a: np.ascontiguousarray(a, np.float64).reshape(-1)


def rosbags_types(distro: str = "humble") -> tuple[MessageTypes, object]:
    """The :class:`MessageTypes` of rosbags' typestore for ``distro``, and the typestore."""
    from rosbags.typesys import Stores, get_typestore

    store = get_typestore({"humble": Stores.ROS2_HUMBLE, "jazzy": Stores.ROS2_JAZZY}[distro])
    return MessageTypes(get=lambda name: store.types[name]), store


# ---------------------------------------------------------------------------- stamps


def stamp_ns(header) -> int:
    """A header's stamp in nanoseconds."""
    return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)


def stamp_s(header) -> float:
    """A header's stamp in seconds."""
    return stamp_ns(header) * 1e-9


def ns_to_stamp(types: MessageTypes, ns: int):
    """A ``builtin_interfaces/msg/Time`` for ``ns`` nanoseconds."""
    return types.get("builtin_interfaces/msg/Time")(
        sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000)
    )


def header(types: MessageTypes, ns: int, frame_id: str):
    """A ``std_msgs/msg/Header``."""
    return types.get("std_msgs/msg/Header")(stamp=ns_to_stamp(types, ns), frame_id=frame_id)


def seconds_to_ns(t: float) -> int:
    """Seconds to integer nanoseconds (rounded)."""
    return int(round(t * 1e9))


# ---------------------------------------------------------------------------- in


def _mono8(msg, shape: tuple[int, int], what: str) -> np.ndarray:
    if msg.encoding not in ("mono8", "8UC1"):
        raise SensorDataError(f"{what}: expected a mono8 image, got encoding {msg.encoding!r}")
    if (msg.height, msg.width) != shape:
        raise SensorDataError(
            f"{what}: expected {shape[0]} x {shape[1]}, got {msg.height} x {msg.width}"
        )
    data = np.frombuffer(bytes(msg.data), np.uint8)
    if msg.step < msg.width or data.size < msg.step * msg.height:
        raise SensorDataError(f"{what}: data holds {data.size} bytes, step {msg.step}")
    return data[: msg.step * msg.height].reshape(msg.height, msg.step)[:, : msg.width].copy()


def camera_from_image(msg) -> CameraImage:
    """``sensor_msgs/Image`` rgb8 or bgr8 (any size) -> :class:`CameraImage` (RGB)."""
    if msg.encoding not in ("rgb8", "bgr8"):
        raise SensorDataError(f"camera: expected an rgb8 or bgr8 image, got {msg.encoding!r}")
    h, w = int(msg.height), int(msg.width)
    data = np.frombuffer(bytes(msg.data), np.uint8)
    if h < 1 or w < 1 or msg.step < 3 * w or data.size < msg.step * h:
        raise SensorDataError(
            f"camera: data holds {data.size} bytes for {h} x {w}, step {msg.step}"
        )
    rgb = data[: msg.step * h].reshape(h, msg.step)[:, : 3 * w].reshape(h, w, 3)
    return CameraImage(
        stamp_s(msg.header), (rgb[..., ::-1] if msg.encoding == "bgr8" else rgb).copy()
    )


def fpv_from_image(msg) -> FpvMask:
    """``sensor_msgs/Image`` mono8 84 x 84 (0/1) -> :class:`FpvMask`."""
    return FpvMask(stamp_s(msg.header), _mono8(msg, (84, 84), "fpv mask"))


def bev_from_msg(msg) -> BevMap:
    """``sensor_msgs/Image`` mono8 64 x 64, or ``nav_msgs/OccupancyGrid`` 64 x 64 (0 = free
    -> 1, anything else -> 0; its row 0 is the row nearest the origin, so it is flipped to
    the BEV's row 0 = farthest ahead) -> :class:`BevMap`."""
    if hasattr(msg, "encoding"):
        return BevMap(stamp_s(msg.header), _mono8(msg, (64, 64), "bev map"))
    info = msg.info
    if (info.height, info.width) != (64, 64):
        raise SensorDataError(f"bev grid: expected 64 x 64, got {info.height} x {info.width}")
    occ = np.asarray(msg.data, np.int8).reshape(64, 64)
    return BevMap(stamp_s(msg.header), (occ[::-1] == 0).astype(np.uint8))


def scan_from_msg(msg) -> Scan:
    """``sensor_msgs/LaserScan`` -> :class:`Scan`."""
    return Scan(
        stamp_s(msg.header),
        np.asarray(msg.ranges, np.float32).copy(),
        float(msg.angle_min),
        float(msg.angle_increment),
        float(msg.range_min),
        float(msg.range_max),
    )


_PF_FLOAT32 = 7


def cloud_from_msg(msg) -> PointCloud:
    """``sensor_msgs/PointCloud2`` with float32 x, y, z fields -> :class:`PointCloud`."""
    fields = {f.name: f for f in msg.fields}
    for k in ("x", "y", "z"):
        if k not in fields or fields[k].datatype != _PF_FLOAT32:
            raise SensorDataError(
                f"point cloud: needs float32 fields x, y, z; got {sorted(fields)}"
            )
    if msg.is_bigendian:
        raise SensorDataError("point cloud: big-endian data is not supported")
    n = int(msg.width) * int(msg.height)
    raw = np.frombuffer(bytes(msg.data), np.uint8)
    if raw.size < n * msg.point_step:
        raise SensorDataError(f"point cloud: {raw.size} bytes for {n} points of {msg.point_step}")
    rows = raw[: n * msg.point_step].reshape(n, msg.point_step)
    xyz = np.stack(
        [
            rows[:, fields[k].offset : fields[k].offset + 4].copy().view(np.float32)[:, 0]
            for k in "xyz"
        ],
        axis=1,
    )
    inten = None
    f = fields.get("intensity")
    if f is not None and f.datatype == _PF_FLOAT32:
        inten = rows[:, f.offset : f.offset + 4].copy().view(np.float32)[:, 0]
    return PointCloud(stamp_s(msg.header), xyz, inten)


def yaw_of(q) -> float:
    """Yaw of a quaternion (rotation about z of the z-y-x convention) [rad]."""
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def odom_from_msg(msg) -> Odometry:
    """``nav_msgs/Odometry`` -> :class:`Odometry` (planar pose, body v and w)."""
    p = msg.pose.pose
    tw = msg.twist.twist
    return Odometry(
        stamp_s(msg.header), float(p.position.x), float(p.position.y), yaw_of(p.orientation),
        float(tw.linear.x), float(tw.angular.z),
    )  # fmt: skip


def goal_from_msg(msg) -> Goal:
    """``geometry_msgs/PoseStamped`` -> :class:`Goal`."""
    return Goal(stamp_s(msg.header), float(msg.pose.position.x), float(msg.pose.position.y))


def route_from_msg(msg) -> Route:
    """``nav_msgs/Path`` -> :class:`Route`."""
    pts = np.array([(p.pose.position.x, p.pose.position.y) for p in msg.poses], np.float64)
    return Route(stamp_s(msg.header), pts.reshape(-1, 2))


#: Message type -> its converter to a Navigator input.
FROM_MSG: dict[str, Callable] = {
    "sensor_msgs/msg/LaserScan": scan_from_msg,
    "sensor_msgs/msg/PointCloud2": cloud_from_msg,
    "nav_msgs/msg/Odometry": odom_from_msg,
    "geometry_msgs/msg/PoseStamped": goal_from_msg,
    "nav_msgs/msg/Path": route_from_msg,
    "nav_msgs/msg/OccupancyGrid": bev_from_msg,
}


def converter(key: str, msgtype: str) -> Callable:
    """The converter of topic ``key`` (a :class:`~drlth.deploy.config.Topics` field)."""
    if key == "camera":
        if msgtype != "sensor_msgs/msg/Image":
            raise SensorDataError(f"no converter for camera messages of type {msgtype}")
        return camera_from_image
    if key == "fpv_mask":
        return fpv_from_image
    if key == "bev_map":
        return bev_from_msg
    if msgtype not in FROM_MSG:
        raise SensorDataError(f"no converter for {key} messages of type {msgtype}")
    return FROM_MSG[msgtype]


# ---------------------------------------------------------------------------- out


def image_msg(types: MessageTypes, ns: int, frame_id: str, mask: np.ndarray):
    """A mono8 ``sensor_msgs/Image`` of a 0/1 mask [H, W]."""
    h, w = mask.shape
    return types.get("sensor_msgs/msg/Image")(
        header=header(types, ns, frame_id), height=h, width=w, encoding="mono8",
        is_bigendian=0, step=w, data=types.u8(mask),
    )  # fmt: skip


def rgb_image_msg(types: MessageTypes, ns: int, frame_id: str, rgb: np.ndarray):
    """An rgb8 ``sensor_msgs/Image`` of an RGB image [H, W, 3] uint8."""
    h, w, _ = rgb.shape
    return types.get("sensor_msgs/msg/Image")(
        header=header(types, ns, frame_id), height=h, width=w, encoding="rgb8",
        is_bigendian=0, step=3 * w, data=types.u8(np.ascontiguousarray(rgb).reshape(-1)),
    )  # fmt: skip


def cloud_msg(types: MessageTypes, ns: int, frame_id: str, points: np.ndarray, intensity=None):
    """A ``sensor_msgs/PointCloud2`` of points [N, 3] (float32 x, y, z, and ``intensity``
    when given), unorganised (height 1)."""
    pts = np.asarray(points, np.float32).reshape(-1, 3)
    names = ("x", "y", "z") if intensity is None else ("x", "y", "z", "intensity")
    cols = [pts] if intensity is None else [pts, np.asarray(intensity, np.float32)[:, None]]
    data = np.ascontiguousarray(np.concatenate(cols, axis=1), np.float32)
    pf = types.get("sensor_msgs/msg/PointField")
    step = 4 * len(names)
    return types.get("sensor_msgs/msg/PointCloud2")(
        header=header(types, ns, frame_id), height=1, width=len(pts),
        fields=[pf(name=n, offset=4 * i, datatype=_PF_FLOAT32, count=1)
                for i, n in enumerate(names)],
        is_bigendian=False, point_step=step, row_step=step * len(pts),
        data=types.u8(data.view(np.uint8).reshape(-1)), is_dense=False,
    )  # fmt: skip


def scan_msg(types: MessageTypes, ns: int, frame_id: str, scan: Scan):
    """A ``sensor_msgs/LaserScan``."""
    n = scan.ranges.size
    return types.get("sensor_msgs/msg/LaserScan")(
        header=header(types, ns, frame_id), angle_min=scan.angle_min,
        angle_max=scan.angle_min + scan.angle_increment * (n - 1),
        angle_increment=scan.angle_increment, time_increment=0.0, scan_time=0.0,
        range_min=scan.range_min, range_max=scan.range_max, ranges=types.f32(scan.ranges),
        intensities=types.f32(np.zeros(0, np.float32)),
    )  # fmt: skip


def _quat(types, yaw: float):
    return types.get("geometry_msgs/msg/Quaternion")(
        x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2)
    )


def _pose(types, x: float, y: float, yaw: float):
    pt = types.get("geometry_msgs/msg/Point")(x=float(x), y=float(y), z=0.0)
    return types.get("geometry_msgs/msg/Pose")(position=pt, orientation=_quat(types, yaw))


def _twist(types, v: float, w: float):
    vec = types.get("geometry_msgs/msg/Vector3")
    return types.get("geometry_msgs/msg/Twist")(
        linear=vec(x=float(v), y=0.0, z=0.0), angular=vec(x=0.0, y=0.0, z=float(w))
    )


def odom_msg(types: MessageTypes, ns: int, frame_id: str, child: str, o: Odometry):
    """A ``nav_msgs/Odometry`` of a planar pose and body velocities."""
    return types.get("nav_msgs/msg/Odometry")(
        header=header(types, ns, frame_id), child_frame_id=child,
        pose=types.get("geometry_msgs/msg/PoseWithCovariance")(
            pose=_pose(types, o.x, o.y, o.yaw), covariance=types.f64(np.zeros(36))
        ),
        twist=types.get("geometry_msgs/msg/TwistWithCovariance")(
            twist=_twist(types, o.v, o.w), covariance=types.f64(np.zeros(36))
        ),
    )  # fmt: skip


def pose_msg(types: MessageTypes, ns: int, frame_id: str, x: float, y: float, yaw: float = 0.0):
    """A ``geometry_msgs/PoseStamped``."""
    return types.get("geometry_msgs/msg/PoseStamped")(
        header=header(types, ns, frame_id), pose=_pose(types, x, y, yaw)
    )


def twist_msg(types: MessageTypes, cmd: Command, stamped: bool, frame_id: str = "base_link"):
    """``geometry_msgs/Twist`` or ``TwistStamped`` of a command."""
    tw = _twist(types, cmd.v, cmd.w)
    if not stamped:
        return tw
    return types.get("geometry_msgs/msg/TwistStamped")(
        header=header(types, seconds_to_ns(cmd.stamp), frame_id), twist=tw
    )


def twist_values(msg) -> tuple[float, float]:
    """(v, w) of a ``Twist`` or ``TwistStamped``."""
    tw = msg.twist if hasattr(msg, "twist") else msg
    return float(tw.linear.x), float(tw.angular.z)


def status_msg(types: MessageTypes, cmd: Command):
    """A ``std_msgs/String`` holding the command's status as one JSON object."""
    data = {
        "stamp": cmd.stamp, "state": cmd.state.value, "v": cmd.v, "w": cmd.w,
        "reasons": list(cmd.reasons), "policy": None if cmd.policy is None else list(cmd.policy),
    }  # fmt: skip
    return types.get("std_msgs/msg/String")(data=json.dumps(data, allow_nan=False))


def agents_msg(types: MessageTypes, agents: np.ndarray):
    """Ground-truth agents [M, 7] (px, py, vx, vy, radius, class, valid; robot frame) as a
    ``std_msgs/Float32MultiArray`` with dimensions ("agents", M) x ("fields", 7)."""
    dim = types.get("std_msgs/msg/MultiArrayDimension")
    m, k = agents.shape
    layout = types.get("std_msgs/msg/MultiArrayLayout")(
        dim=[dim(label="agents", size=m, stride=m * k), dim(label="fields", size=k, stride=k)],
        data_offset=0,
    )
    return types.get("std_msgs/msg/Float32MultiArray")(layout=layout, data=types.f32(agents))
