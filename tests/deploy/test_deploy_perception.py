"""Learned perception in the Navigator: camera images through ERFNet and point clouds through
the BEV network, in ONNX Runtime, against the torch networks they were exported from."""

from dataclasses import replace

import numpy as np
import pytest
import torch
from deploy_helpers import ROOT, free_scan, sim_robot
from test_deploy_ros2 import STORE, TY, roundtrip

from drlth.deploy import convert
from drlth.deploy.config import PolicyConfig, RobotConfig, Topic, input_keys, load_robot
from drlth.deploy.navigator import Navigator
from drlth.deploy.perception import OnnxBevnet, OnnxErfnet, resize_nearest
from drlth.deploy.types import BevMap, CameraImage, FpvMask, Goal, Odometry, PointCloud, State
from drlth.errors import ConfigError
from drlth.perception.bevnet import BevNet, BevNetConfig
from drlth.perception.erfnet import ERFNet
from drlth.perception.export import export_bevnet, export_erfnet

assert STORE is not None  # the ros2 tests' rosbags store, imported for roundtrip


@pytest.fixture(scope="module")
def nets():
    torch.manual_seed(0)
    erf = ERFNet().eval()
    bev = BevNet(BevNetConfig(unet_widths=(8, 16, 32))).eval()
    return erf, bev, export_erfnet(erf), export_bevnet(bev)


def scene(seed: int, n: int = 3000):
    rng = np.random.default_rng(seed)
    image = rng.integers(0, 256, (84, 84, 3), dtype=np.uint8)
    pts = np.concatenate(
        [rng.uniform(-16, 16, (n, 2)), rng.uniform(-0.2, 2.0, (n, 1))], axis=1
    ).astype(np.float32)
    return image, pts, rng.uniform(0, 1, n).astype(np.float32)


def test_onnx_networks_equal_the_torch_networks(nets):
    erf, bev, erf_onnx, bev_onnx = nets
    fpv_net, bev_net = OnnxErfnet(erf_onnx), OnnxBevnet(bev_onnx)
    assert (fpv_net.height, fpv_net.width, bev_net.features) == (84, 84, 4)
    for seed in range(3):
        image, pts, inten = scene(seed)
        with torch.no_grad():
            x = torch.from_numpy(image.transpose(2, 0, 1)[None].astype(np.float32) / 255)
            logits = erf(x)[0].numpy()
            feats = torch.from_numpy(np.concatenate([pts, inten[:, None]], axis=1)[None])
            grid = bev(feats)[0, 0].numpy()
        mask = fpv_net(image)
        sure = np.abs(logits[1] - logits[0]) > 1e-3  # away from ties, the classes agree
        assert sure.mean() > 0.99
        assert np.array_equal(mask[sure], (logits[1] > logits[0])[sure].astype(np.uint8))
        out = bev_net(pts, inten)
        sure = np.abs(grid) > 1e-3
        assert np.array_equal(out[sure], (grid > 0)[sure].astype(np.uint8))
        assert out.shape == (64, 64) and mask.shape == (84, 84)


def test_bad_inputs_to_the_networks(nets):
    _, _, erf_onnx, bev_onnx = nets
    fpv_net, bev_net = OnnxErfnet(erf_onnx), OnnxBevnet(bev_onnx)
    with pytest.raises(ValueError, match=r"\[H, W, 3\]"):
        fpv_net(np.zeros((84, 84), np.uint8))
    with pytest.raises(ValueError, match="uint8"):
        fpv_net(np.zeros((84, 84, 3), np.float32))
    with pytest.raises(ValueError, match="NaN"):
        bev_net(np.full((4, 3), np.nan, np.float32))
    with pytest.raises(ValueError, match="one per point"):
        bev_net(np.zeros((4, 3), np.float32), np.zeros(3, np.float32))
    assert bev_net(np.zeros((0, 3), np.float32)).shape == (64, 64)  # no returns at all
    with pytest.raises(ValueError, match="not an exported ERFNet"):
        OnnxErfnet(bev_onnx)
    with pytest.raises(ValueError, match="not an exported BEV network"):
        OnnxBevnet(erf_onnx)


def test_resize_nearest_samples_pixel_centres():
    img = np.arange(16, dtype=np.uint8).reshape(4, 4)
    assert np.array_equal(resize_nearest(img, 2, 2), [[5, 7], [13, 15]])
    assert resize_nearest(img, 4, 4) is img
    big = resize_nearest(img, 8, 8)
    assert np.array_equal(big[::2, ::2], img) and np.array_equal(big[1::2, 1::2], img)


class Recorder:
    """A policy backend that keeps the masks it is given."""

    def __init__(self):
        self.seen = []

    def reset(self):
        pass

    def step(self, fpv, bev, velocity, goal, first):
        self.seen.append((fpv.copy(), bev.copy()))
        return 1.0, 0.0


def learned_robot(**policy):
    r = sim_robot()
    topics = replace(r.topics, scan=Topic("/points", "sensor_msgs/msg/PointCloud2"))
    nets = {"erfnet": "e.onnx", "bevnet": "b.onnx", **policy}
    pol = replace(r.policy, perception="learned", **nets)
    return replace(r, topics=topics, policy=pol)


def test_navigator_runs_perception_then_the_policy_on_its_masks(nets):
    _, _, erf_onnx, bev_onnx = nets
    fpv_net, bev_net = OnnxErfnet(erf_onnx), OnnxBevnet(bev_onnx)
    pol = Recorder()
    # a LiDAR 0.5 m up on this robot, 1.1 m up in the BEV network's training data: the
    # network sees the points 0.6 m lower than this LiDAR measures them
    robot = learned_robot(bevnet_lidar_height_m=1.1)
    lidar = replace(robot.extrinsics.lidar, z=0.5)
    robot = replace(robot, extrinsics=replace(robot.extrinsics, lidar=lidar))
    nav = Navigator(robot, pol, erfnet=fpv_net, bevnet=bev_net)
    expected = []
    t = 0.0
    for k in range(4):
        image, pts, inten = scene(10 + k)
        pts[:, 2] -= 0.5  # in this LiDAR's frame
        # the safety layer sees these points too: keep them out of its zones
        pts[:, 0] = np.where(np.abs(pts[:, 0]) < 6, pts[:, 0] + 12, pts[:, 0])
        assert nav.update(CameraImage(t, image))
        assert nav.update(PointCloud(t, pts, inten))
        nav.update(Odometry(t, 0.0, 0.0, 0.0, 0.5, 0.0))
        nav.update(Goal(t, 20.0, 0.0))
        cmd = nav.step(t)
        assert cmd.state is not State.ERROR, cmd.reasons
        base = pts.copy()
        base[:, 2] += 0.5 - 1.1
        expected.append((fpv_net(image), bev_net(base, inten)))
        t = round(t + 0.1, 9)
    assert len(pol.seen) == 4
    for (fpv, bev), (e_fpv, e_bev) in zip(pol.seen, expected, strict=True):
        assert np.array_equal(fpv, e_fpv) and np.array_equal(bev, e_bev)
    assert len({pol.seen[k][0].tobytes() for k in range(4)}) == 4  # a new mask every tick
    # without the height, the sensor frame's z goes in unchanged
    nav = Navigator(replace(robot, policy=replace(robot.policy, bevnet_lidar_height_m=None)),
                    pol, erfnet=fpv_net, bevnet=bev_net)  # fmt: skip
    image, pts, inten = scene(99)
    nav.update(CameraImage(0.0, image))
    nav.update(PointCloud(0.0, pts, inten))
    nav.update(Odometry(0.0, 0.0, 0.0, 0.0, 0.5, 0.0))
    nav.update(Goal(0.0, 20.0, 0.0))
    nav.step(0.0)
    assert np.array_equal(pol.seen[-1][1], bev_net(pts, inten))


def test_learned_mode_refuses_masks_and_faults_on_bad_or_failing_perception(nets):
    _, _, erf_onnx, bev_onnx = nets
    fpv_net, bev_net = OnnxErfnet(erf_onnx), OnnxBevnet(bev_onnx)
    calls = {"n": 0}

    def flaky(image):
        calls["n"] += 1
        if calls["n"] == 2:
            raise RuntimeError("gpu lost")
        return fpv_net(image)

    nav = Navigator(learned_robot(), Recorder(), erfnet=flaky, bevnet=bev_net)
    far = np.array([[14.0, 14.0, 1.0]], np.float32)

    def tick(t, image=None):
        nav.update(CameraImage(t, np.zeros((84, 84, 3), np.uint8) if image is None else image))
        nav.update(PointCloud(t, far))
        nav.update(Odometry(t, 0.0, 0.0, 0.0, 0.5, 0.0))
        nav.update(Goal(t, 20.0, 0.0))
        return nav.step(t)

    assert tick(0.0).state is State.OK
    assert nav.update(FpvMask(0.05, np.ones((84, 84), np.uint8))) is False
    assert nav.update(BevMap(0.05, np.ones((64, 64), np.uint8))) is False
    cmd = tick(0.1)  # ERFNet raises: zero, an error, never an exception
    assert cmd.is_zero and cmd.state is State.ERROR
    assert any("gpu lost" in r for r in cmd.reasons)
    assert tick(0.2).state is State.OK  # recovers on the next tick
    nav.update(CameraImage(0.3, np.zeros((84, 84), np.uint8)))  # not RGB: a fault
    feed_rest = [PointCloud(0.3, far), Odometry(0.3, 0, 0, 0, 0.5, 0), Goal(0.3, 20.0, 0.0)]
    for m in feed_rest:
        nav.update(m)
    cmd = nav.step(0.3)
    assert cmd.is_zero and any("camera image" in r for r in cmd.reasons)
    # a cloud with a NaN return and a big image: the NaN point is dropped, the image resized
    nan_cloud = np.array([[np.nan, 0.0, 0.0], [14.0, 14.0, 1.0]], np.float32)
    nav.update(CameraImage(0.4, np.zeros((480, 640, 3), np.uint8)))
    nav.update(PointCloud(0.4, nan_cloud))
    nav.update(Odometry(0.4, 0, 0, 0, 0.5, 0))
    nav.update(Goal(0.4, 20.0, 0.0))
    cmd = nav.step(0.4)
    assert cmd.state is State.OK and np.isfinite([cmd.v, cmd.w]).all()


def test_the_cloud_is_the_bev_source_for_the_watchdog(nets):
    _, _, erf_onnx, bev_onnx = nets
    nav = Navigator(
        learned_robot(), Recorder(), erfnet=OnnxErfnet(erf_onnx), bevnet=OnnxBevnet(bev_onnx)
    )
    for t in (0.0, 0.1):
        nav.update(CameraImage(t, np.zeros((84, 84, 3), np.uint8)))
        nav.update(Odometry(t, 0, 0, 0, 0.5, 0))
        nav.update(Goal(t, 20.0, 0.0))
    nav.update(free_scan(0.0))  # a planar scan feeds the safety layer, not the BEV
    cmd = nav.step(0.1)
    assert cmd.is_zero and any("bev" in r for r in cmd.reasons)


def test_robot_yaml_for_learned_perception(tmp_path):
    with pytest.raises(ConfigError, match="needs policy.erfnet or policy.bevnet"):
        PolicyConfig(perception="learned")
    with pytest.raises(ConfigError, match="set perception: learned"):
        PolicyConfig(erfnet="e.onnx")
    with pytest.raises(ConfigError, match="bevnet_lidar_height_m"):
        PolicyConfig(perception="learned", bevnet="b.onnx", bevnet_lidar_height_m=float("nan"))
    r = sim_robot()
    with pytest.raises(ConfigError, match="PointCloud2"):
        RobotConfig(policy=PolicyConfig(perception="learned", bevnet="b.onnx"), topics=r.topics)
    assert input_keys(r) == ("fpv_mask", "bev_map", "scan", "odom", "goal")
    assert input_keys(learned_robot()) == ("camera", "scan", "odom", "goal")
    fpv_only = replace(learned_robot(), policy=replace(learned_robot().policy, bevnet=None))
    assert input_keys(fpv_only) == ("camera", "bev_map", "scan", "odom", "goal")
    text = (ROOT / "configs" / "robot" / "sim.yaml").read_text()
    text = text.replace("  providers: [cpu]\n", "  providers: [cpu]\n  perception: learned\n"
                        "  erfnet: nets/erfnet.onnx\n")  # fmt: skip
    (tmp_path / "robot.yaml").write_text(text)
    loaded = load_robot(tmp_path / "robot.yaml")
    assert loaded.policy.erfnet == str((tmp_path / "nets" / "erfnet.onnx").resolve())


def test_rgb8_and_bgr8_images_and_cloud_intensity_from_messages():
    rgb = np.random.default_rng(0).integers(0, 256, (5, 7, 3), dtype=np.uint8)
    img = TY.get("sensor_msgs/msg/Image")(
        header=convert.header(TY, 2_000_000_000, "camera"), height=5, width=7,
        encoding="rgb8", is_bigendian=0, step=7 * 3 + 3,
        data=np.concatenate([rgb.reshape(5, 21), np.zeros((5, 3), np.uint8)], 1).reshape(-1),
    )  # fmt: skip
    cam = convert.camera_from_image(roundtrip(img))
    assert cam.stamp == 2.0 and np.array_equal(cam.image, rgb)
    img.encoding = "bgr8"
    assert np.array_equal(convert.camera_from_image(img).image, rgb[..., ::-1])
    img.encoding = "mono8"
    with pytest.raises(Exception, match="rgb8 or bgr8"):
        convert.camera_from_image(img)
    pf = TY.get("sensor_msgs/msg/PointField")
    data = np.array([[1, 2, 3, 0.25], [4, 5, 6, 0.75]], np.float32)
    msg = TY.get("sensor_msgs/msg/PointCloud2")(
        header=convert.header(TY, 10, "velodyne"), height=1, width=2,
        fields=[pf(name=n, offset=4 * i, datatype=7, count=1)
                for i, n in enumerate(("x", "y", "z", "intensity"))],
        is_bigendian=False, point_step=16, row_step=32, data=data.view(np.uint8).reshape(-1),
        is_dense=True,
    )  # fmt: skip
    cloud = convert.cloud_from_msg(roundtrip(msg))
    assert np.array_equal(cloud.points, data[:, :3]) and np.array_equal(cloud.intensity, data[:, 3])


def test_replay_of_a_camera_and_cloud_bag_equals_the_navigator_fed_directly(
    nets, tmp_path, onnx_path
):
    from drlth.deploy.bag import BagWriter, replay_bag

    _, _, erf_onnx, bev_onnx = nets
    (tmp_path / "e.onnx").write_bytes(erf_onnx)
    (tmp_path / "b.onnx").write_bytes(bev_onnx)
    robot = learned_robot(
        onnx=str(onnx_path), erfnet=str(tmp_path / "e.onnx"), bevnet=str(tmp_path / "b.onnx")
    )
    tp = robot.topics
    msgs = []
    for k in range(6):
        t = 0.1 * k
        image, pts, inten = scene(40 + k, n=500)
        pts[:, 0] += np.where(pts[:, 0] > 0, 8.0, -8.0)  # nothing in the safety zones
        odom = Odometry(t, 0.2 * k, 0.0, 0.0, 1.0, 0.0)
        msgs.append((t, CameraImage(t, image), PointCloud(t, pts, inten), odom, Goal(t, 30, 2)))
    bag = tmp_path / "in"
    with BagWriter(bag, "mcap") as w:
        for t, cam, cloud, odom, goal in msgs:
            ns = convert.seconds_to_ns(t)
            w.write(tp.camera.name, ns, convert.rgb_image_msg(w.types, ns, "camera", cam.image))
            msg = convert.cloud_msg(w.types, ns, "lidar", cloud.points, cloud.intensity)
            w.write(tp.scan.name, ns, msg)
            w.write(tp.odom.name, ns, convert.odom_msg(w.types, ns, "odom", "base_link", odom))
            w.write(tp.goal.name, ns, convert.pose_msg(w.types, ns, "odom", goal.x, goal.y))
    summary = replay_bag(bag, robot, tmp_path / "out")
    assert summary["ticks"] == 6 and "error" not in summary["states"], summary["states"]
    direct = Navigator(robot)  # the ONNX files, by path
    expected = []
    for t, *inputs in msgs:
        for m in inputs:
            assert direct.update(m)
        c = direct.step(t)
        expected.append((c.v, c.w))
    np.testing.assert_allclose(summary["commands"], expected, atol=1e-6, rtol=0)


def test_a_raw_sensor_recording_replays_through_learned_perception(nets, tmp_path, onnx_path):
    from rosbags.rosbag2 import Reader

    from drlth.deploy.bag import POINTS_TOPIC, record_episode, replay_bag
    from drlth.sim.sensors.raw.config import RawSensorConfig

    robot = replace(sim_robot(), policy=replace(sim_robot().policy, onnx=str(onnx_path)))
    live = record_episode(
        tmp_path / "rec", robot, Navigator(robot), town="Town02", task=2, seed=1_000_001,
        max_steps=12, raw_sensors=True,
    )  # fmt: skip
    assert live["steps"] == 12 and live["messages"] == 12 * 10  # 8 topics + image + cloud
    images, clouds = [], []
    with Reader(tmp_path / "rec") as r:
        conns = [c for c in r.connections if c.topic in (robot.topics.camera.name, POINTS_TOPIC)]
        for conn, _, raw in r.messages(connections=conns):
            msg = STORE.deserialize_cdr(raw, conn.msgtype)
            if conn.topic == POINTS_TOPIC:
                clouds.append(convert.cloud_from_msg(msg))
            else:
                images.append(convert.camera_from_image(msg))
    assert len(images) == len(clouds) == 12
    assert images[0].image.shape[2] == 3 and images[0].image.std() > 0  # a rendered scene
    z = clouds[0].points[:, 2]
    mount = RawSensorConfig().lidar.mount_height
    assert len(z) > 1000 and abs(np.percentile(z, 5) + mount) < 0.2  # ground at -mount
    assert clouds[0].intensity is not None and np.isfinite(clouds[0].intensity).all()
    # the same bag through learned perception: the networks' masks instead of the recorded
    _, _, erf_onnx, bev_onnx = nets
    (tmp_path / "e.onnx").write_bytes(erf_onnx)
    (tmp_path / "b.onnx").write_bytes(bev_onnx)
    learned = learned_robot(
        onnx=str(onnx_path), erfnet=str(tmp_path / "e.onnx"), bevnet=str(tmp_path / "b.onnx"),
        bevnet_lidar_height_m=mount,
    )  # fmt: skip
    learned = replace(learned, topics=replace(learned.topics, scan=Topic(POINTS_TOPIC, CLOUD)))
    rep = replay_bag(tmp_path / "rec", learned, tmp_path / "out")
    assert rep["ticks"] == 12 and "error" not in rep["states"], rep["states"]
    assert np.isfinite(rep["commands"]).all()


CLOUD = "sensor_msgs/msg/PointCloud2"
