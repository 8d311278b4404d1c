"""``drlth data export``: rendered episodes read back by the loaders equal the rig's frames,
the same seed writes the same bytes, and a bad ``--out`` is a one-line error before any work."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml

import drlth.envs
from drlth.cli.main import main
from drlth.envs import make_vec
from drlth.perception.data import (
    PointClass,
    load_pair,
    load_scan,
    point_classes,
    read_bev,
    scan_cityscapes,
    scan_semantic_kitti,
)
from drlth.perception.data.export import export_dataset, yaw_jitter
from drlth.rl.teacher import make_teacher
from drlth.sim.sensors import WEATHER_NAMES
from drlth.sim.sensors.raw import RawSensorRig, SceneClass

ENV = "DRLTH/Town02-Task2-v0"
#: 2 episodes side by side, a frame every 3 steps: steps 0, 3, 6 of each (no episode ends).
ARGS = dict(envs=2, every=3, seed=0, weather="random")
FRAMES = 6


def _teacher(env):
    return make_teacher(env).act


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    root = tmp_path_factory.mktemp("export")
    s = export_dataset(ENV, root / "a", FRAMES, _teacher, **ARGS)
    assert (s.frames, s.episodes, s.steps) == (FRAMES, 2, 6)
    return root


@pytest.fixture(scope="module")
def reference():
    """The rig's frames of the same episodes, by a plain loop: {(episode, step): frame}."""
    env = make_vec(ENV, 2, seed=ARGS["seed"], history=1, weather="random")
    world, act = env.core.world, _teacher(env)
    rig = RawSensorRig.from_world(world)
    ref = {}
    for t in range(7):
        if t % 3 == 0:
            f = rig.render_world(world)
            fpv, bev, _ = world.sensors.observe(
                world.robot_pose, world.discs, world.boxes, np.zeros(2, np.int64),
                world.seed, world.steps,
            )  # fmt: skip
            for e in range(2):
                w = WEATHER_NAMES[int(world.weather[e])]
                ref[(e, t)] = (*(a[e].copy() for a in f), fpv[e].copy(), bev[e].copy(), w)
        _, _, term, trunc, _ = env.step(act())
        assert not (term | trunc).any()
    return ref


def test_camera_frames_read_back_equal_the_rigs(exported, reference):
    samples = scan_cityscapes(exported / "a" / "camera")
    assert [s.key for s in samples] == [
        f"train/Town02/Town02_{e:06d}_{t:06d}" for e in range(2) for t in (0, 3, 6)
    ]
    weathers = set()
    for s in samples:
        e, t = int(s.key[-13:-7]), int(s.key[-6:])
        rgb, label, semantic, _, _, fpv, _, weather = reference[(e, t)]
        got_rgb, traversable = load_pair(s)
        np.testing.assert_array_equal(got_rgb, rgb)
        np.testing.assert_array_equal(traversable, label)  # the rig's label image ...
        np.testing.assert_array_equal(traversable, fpv)  # ... which is the clean FPV mask
        assert 500 < traversable.sum() < label.size and 255 not in traversable
        _, train_ids = load_pair(s, space="cityscapes")
        assert (train_ids[semantic == SceneClass.NONE] == 10).all()  # sky
        assert (train_ids[semantic == SceneClass.BUILDING] == 2).all()
        assert (train_ids[(semantic == SceneClass.GROUND) & (label == 0)] == 1).all()  # sidewalk
        far = (semantic == SceneClass.DRIVABLE) & (label == 0)  # "ground": no trainId
        assert (train_ids[far] == 255).all() and (train_ids[label == 1] == 0).all()
        assert (s.town, s.weather, s.size) == ("Town02", weather, (84, 84))
        weathers.add(s.weather)
    assert len(weathers) == 2  # drawn per episode by each env's generator: two here


def test_lidar_frames_read_back_equal_the_rigs(exported, reference):
    samples = scan_semantic_kitti(exported / "a" / "lidar", bev=True)
    assert [s.key for s in samples] == [f"{e:02d}/{t:06d}" for e in range(2) for t in (0, 3, 6)]
    to_class = np.full(len(SceneClass), PointClass.OBSTACLE, np.uint8)
    to_class[[SceneClass.DRIVABLE, SceneClass.GROUND, SceneClass.NOISE]] = [
        PointClass.DRIVABLE, PointClass.OTHER_GROUND, PointClass.IGNORE,
    ]  # fmt: skip
    for s in samples:
        e, t = int(s.key[:2]), int(s.key[-6:])
        _, _, _, points, point_labels, _, bev, weather = reference[(e, t)]
        lab = point_labels.reshape(-1)
        keep = lab != SceneClass.NONE
        want = points.reshape(-1, 4)[keep].copy()
        want[:, 2] -= np.float32(1.1)  # the sensor frame: z from the LiDAR at 1.1 m
        pts, ids = load_scan(s)
        np.testing.assert_array_equal(pts, want)
        np.testing.assert_array_equal(point_classes(ids), to_class[lab[keep]])
        ground = lab[keep] == SceneClass.DRIVABLE
        assert ground.sum() > 100 and (ids[ground] == 40).all()  # SemanticKITTI road
        assert np.abs(pts[ground, 2] + 1.1).max() < 0.03  # on the ground, within range noise
        np.testing.assert_array_equal(read_bev(s.bev, 64), bev)
        assert bev.sum() > 50 and s.weather == weather


def test_same_seed_same_bytes_new_seed_new_frames(exported, tmp_path):
    export_dataset(ENV, tmp_path / "b", 3, _teacher, **ARGS)  # the first 3 frames of "a"
    export_dataset(ENV, tmp_path / "c", 3, _teacher, **{**ARGS, "seed": 1})
    a, b, c = (sorted(p for p in d.rglob("*") if p.is_file()) for d in
               (exported / "a", tmp_path / "b", tmp_path / "c"))  # fmt: skip
    rel = [p.relative_to(tmp_path / "b") for p in b]
    assert len(rel) == 3 * 5 + 2  # image, label, scan, labels, bev per frame; two meta files
    for r in rel:
        if r.name != "drlth_meta.csv":
            assert (exported / "a" / r).read_bytes() == (tmp_path / "b" / r).read_bytes(), r
    assert [p.relative_to(tmp_path / "c") for p in c] == rel
    scan = rel[[r.suffix for r in rel].index(".bin")]
    assert (tmp_path / "b" / scan).read_bytes() != (tmp_path / "c" / scan).read_bytes()
    assert len(a) == 6 * 5 + 2


@pytest.mark.parametrize(
    "out,message",
    [
        ("{t}/missing/out", "does not exist"),
        ("{t}/full", "is not empty"),
        ("{t}/full/afile", "is a file"),
    ],
)
def test_bad_out_is_one_line_before_any_work(out, message, tmp_path, capsys, monkeypatch):
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "afile").write_text("x")

    def no_env(*a, **k):
        raise AssertionError("simulated before checking --out")

    monkeypatch.setattr(drlth.envs, "make_vec", no_env)
    argv = ["data", "export", "--out", out.format(t=tmp_path), "--frames", "2", "--no-progress"]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err and err.count("\n") == 1
    assert not (tmp_path / "missing").exists()
    assert (tmp_path / "full" / "afile").read_text() == "x"
    assert (
        main(["data", "export", "--out", str(tmp_path / "new"), "--env-id", "DRLTH/Nowhere-v0"])
        == 2
    )
    assert "DRLTH/Nowhere-v0" in capsys.readouterr().err and not (tmp_path / "new").exists()


def test_the_command_writes_what_train_and_eval_read(tmp_path, capsys):
    out = tmp_path / "d"
    argv = ["data", "export", "--out", str(out), "--frames", "3", "--every", "2", "--envs", "1"]
    assert main([*argv, "--weather", "fog", "--seed", "2", "--no-progress"]) == 0
    assert "wrote 3 frames of 1 episodes" in capsys.readouterr().out
    quiet = {"progress": False, "tensorboard": False}
    student = {
        "data": {"root": str(out / "camera")},
        "network": {"image_height": 32, "image_width": 32},
        "teacher": None,
        "optim": {"epochs": 1, "batch_size": 3},
        "log": quiet,
    }
    bev = {
        "data": {"root": str(out / "lidar"), "target": "maps"},
        "network": {"mlp_widths": [8, 16], "unet_widths": [8, 16]},
        "optim": {"epochs": 1, "batch_size": 3},
        "log": quiet,
    }
    for kind, cfg, data in (("student", student, "camera"), ("bev", bev, "lidar")):
        path = tmp_path / f"{kind}.yaml"
        path.write_text(yaml.safe_dump(cfg))
        assert main(["perception", f"train-{kind}", str(path), "--out", str(tmp_path / kind)]) == 0
        ev = ["perception", "eval", "--checkpoint", str(tmp_path / kind), "--data", str(out / data)]
        capsys.readouterr()
        assert (
            main([*ev, "--split", "train", "--json"] if kind == "student" else [*ev, "--json"]) == 0
        )
        r = json.loads(capsys.readouterr().out)
        assert r["frames"] == 3 and list(r["per_weather"]) == ["fog"]
        assert r["pixels"] == 3 * (32 * 32 if kind == "student" else 64 * 64)


def test_an_ended_episode_continues_as_the_next_sequence(tmp_path, monkeypatch):
    short = []

    def make_vec_short(*a, **k):  # episodes truncated after about 0.5 s (5 control steps)
        env = make_vec(*a, **k, world={"time_limit_speed": 1e4, "time_limit_slack_s": 0.45})
        short.append(env)
        return env

    monkeypatch.setattr(drlth.envs, "make_vec", make_vec_short)
    s = export_dataset(ENV, tmp_path / "d", 20, _teacher, envs=2, every=2, seed=0, episodes=3)
    assert len(short) == 1 and (s.frames, s.episodes) == (9, 3)  # stopped by the episode cap
    samples = scan_semantic_kitti(tmp_path / "d" / "lidar")
    # each episode records steps 0, 2, 4 and is truncated at step 5; env 0 then runs episode 2
    assert [p.key for p in samples] == [f"{e:02d}/{t:06d}" for e in range(3) for t in (0, 2, 4)]
    first = {p.key: load_scan(p)[0] for p in samples if p.key.endswith("/000000")}
    assert not np.array_equal(first["00/000000"], first["02/000000"])  # a new route and look


def test_yaw_jitter_renders_the_turned_pose(tmp_path):
    export_dataset(ENV, tmp_path / "j", 2, _teacher, envs=2, seed=3, yaw_jitter_deg=40.0)
    env = make_vec(ENV, 2, seed=3, history=1, weather="random")
    world = env.core.world
    pose = world.robot_pose.copy()
    turns = [yaw_jitter(3, e, 0, 40.0) for e in range(2)]
    assert 0 < abs(turns[0]) <= np.deg2rad(40) and turns[0] != turns[1]
    pose[:, 2] += turns
    f = RawSensorRig.from_world(world).render(
        pose, world.discs, world.boxes, world.weather, world.seed, world.steps
    )
    straight = RawSensorRig.from_world(world).render_world(world)
    for e, s in enumerate(scan_cityscapes(tmp_path / "j" / "camera")):
        rgb, traversable = load_pair(s)
        np.testing.assert_array_equal(rgb, f.rgb[e])
        np.testing.assert_array_equal(traversable, f.label[e])
        assert (traversable != straight.label[e]).sum() > 200  # it did turn
