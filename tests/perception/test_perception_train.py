"""The perception training loops on tiny synthetic folders: seeded and deterministic, exactly
resumable, the few-labels split, distillation from a trained teacher, the BEV targets."""

from __future__ import annotations

import csv
import shutil

import numpy as np
import pytest
import torch
from synthetic import write_cityscapes, write_kitti

from drlth.checkpoint import load_checkpoint
from drlth.config import load_dataclass
from drlth.errors import ConfigError
from drlth.perception.checkpoint import load_network
from drlth.perception.evaluate import evaluate_checkpoint
from drlth.perception.train import (
    build_student_task,
    labelled_frames,
    learning_rate,
    resume,
    train,
)
from drlth.perception.trainconfig import (
    BevTrainConfig,
    OptimConfig,
    StudentTrainConfig,
    TeacherTrainConfig,
)

TINY_SEGFORMER = {
    "hidden_sizes": [8, 16, 16, 16],
    "depths": [1, 1, 1, 1],
    "num_attention_heads": [1, 1, 1, 1],
    "decoder_hidden_size": 16,
}
QUIET = {"progress": False, "tensorboard": False}


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    root = tmp_path_factory.mktemp("data")
    write_cityscapes(root / "cs", 4)
    write_cityscapes(root / "cs", 2, split="val", seed=1)
    write_kitti(root / "kitti", 4)
    return root


def _student(data, **kw):
    d = {
        "data": {"root": str(data / "cs")},
        "network": {"image_height": 32, "image_width": 32},
        "optim": {"epochs": 2, "batch_size": 2},
        "log": QUIET,
    }
    d.update(kw)
    return load_dataclass(StudentTrainConfig, d)


def _weights(path):
    return {k: v.clone() for k, v in load_network(path).state_dict().items()}


def _rows(run):
    with open(run / "progress.csv", newline="") as f:
        return list(csv.DictReader(f))


def test_student_is_deterministic_and_resumes_exactly(data, tmp_path):
    cfg = _student(data)
    a = train("student", cfg, tmp_path / "a")
    b = train("student", cfg, tmp_path / "b")
    wa, wb = _weights(a), _weights(b)
    for k in wa:
        assert torch.equal(wa[k], wb[k]), k
    torch.manual_seed(cfg.seed)
    from drlth.perception.erfnet import ERFNet

    init = ERFNet(cfg.network).state_dict()
    assert not torch.equal(
        init["net.core.encoder.layers.0.conv.weight"], wa["net.core.encoder.layers.0.conv.weight"]
    )
    rows = _rows(tmp_path / "a")
    assert [r["epoch"] for r in rows] == ["1", "2"] and float(rows[1]["loss"]) > 0
    # interrupted after epoch 1: drop epoch 2's checkpoint (and its log row stays: resume cuts it)
    shutil.rmtree(tmp_path / "b" / "checkpoints" / "epoch-0002")
    c = resume(tmp_path / "b")
    assert c.name == "epoch-0002"
    wc = _weights(c)
    for k in wa:
        assert torch.equal(wa[k], wc[k]), k
    assert [r["epoch"] for r in _rows(tmp_path / "b")] == ["1", "2"]
    st = load_checkpoint(c).state
    assert st["kind"] == "student" and st["image_size"] == [32, 32] and st["epoch"] == 2
    assert (tmp_path / "a" / "config.yaml").is_file()
    with pytest.raises(ConfigError, match="already holds a run"):
        train("student", cfg, tmp_path / "a")


def test_labelled_frames_and_the_labels_only_split(data, tmp_path):
    m = labelled_frames(20, 0.1, 0)
    assert m.sum() == 2 and m.tolist() == labelled_frames(20, 0.1, 0).tolist()
    assert labelled_frames(20, 0.1, 1).tolist() != m.tolist()
    assert labelled_frames(3, 0.01, 0).sum() == 1 and labelled_frames(3, 0.0, 0).sum() == 0
    assert labelled_frames(5, 1.0, 0).all()
    task = build_student_task(_student(data, label_fraction=0.5), tmp_path)
    assert task.frames == 2 and task.state["labelled_frames"] == 2
    keys = (tmp_path / "labelled.txt").read_text().split()
    assert len(keys) == 2 and all(k.startswith("train/Town0") for k in keys)
    with pytest.raises(ConfigError, match="needs a teacher"):
        _student(data, label_fraction=0.0)


def test_learning_rate_schedule():
    o = OptimConfig(lr=1.0)
    assert learning_rate(o, 0, 10) == 1.0 and learning_rate(o, 10, 10) == 0.0
    assert learning_rate(o, 5, 10) == pytest.approx(0.5**0.9)
    assert learning_rate(OptimConfig(lr=0.5, schedule="constant"), 7, 10) == 0.5


def test_teacher_then_distilled_student(data, tmp_path):
    tcfg = load_dataclass(
        TeacherTrainConfig,
        {
            "data": {"root": str(data / "cs")},
            "val": {"root": str(data / "cs"), "split": "val"},
            "image_size": [48, 48],
            "network": TINY_SEGFORMER,
            "optim": {"epochs": 1, "batch_size": 2},
            "log": QUIET,
        },
    )
    t = train("teacher", tcfg, tmp_path / "teacher")
    st = load_checkpoint(t).state
    assert st["network"] == "segformer" and st["image_size"] == [48, 48]
    assert 0.0 <= st["val"]["miou"] <= 1.0 and set(st["val"]["per_weather"]) == {"sunny", "fog"}
    cfg = _student(data, teacher=str(tmp_path / "teacher"), label_fraction=0.5)
    cfg = load_dataclass(
        StudentTrainConfig, {**_as_dict(cfg), "optim": {"epochs": 1, "batch_size": 2}}
    )
    s = train("student", cfg, tmp_path / "student")
    st = load_checkpoint(s).state
    assert st["teacher_image_size"] == [48, 48] and st["labelled_frames"] == 2 and st["frames"] == 4
    row = _rows(tmp_path / "student")[0]
    assert float(row["kd"]) > 0 and float(row["ce"]) > 0  # both terms are trained
    with pytest.raises(ConfigError, match="num_labels = 19"):
        load_dataclass(TeacherTrainConfig, {"data": {"root": "x"}, "labels": "cityscapes"})


def _as_dict(cfg):
    from drlth.config import to_dict

    return to_dict(cfg)


@pytest.mark.parametrize("target", ["points", "maps"])
def test_bev_training_and_eval(data, tmp_path, target):
    cfg = load_dataclass(
        BevTrainConfig,
        {
            "data": {"root": str(data / "kitti"), "target": target, "max_points": 300},
            "val": {"root": str(data / "kitti"), "target": target},
            "network": {"mlp_widths": [8, 16], "unet_widths": [8, 16]},
            "optim": {"epochs": 3, "batch_size": 2, "lr": 1e-2},
            "log": {"progress": False},
        },
    )
    run = tmp_path / "bev"
    ck = train("bev", cfg, run)
    rows = _rows(run)
    assert float(rows[-1]["loss"]) < float(rows[0]["loss"])  # it learns
    assert list((run / "tb").iterdir())  # TensorBoard events
    r = evaluate_checkpoint(run, data / "kitti")
    assert r["network"] == "bevnet" and r["target"] == target and r["frames"] == 4
    assert r["miou"] == pytest.approx(load_checkpoint(ck).state["val"]["miou"])
    assert set(r["per_weather"]) <= {"sunny", "fog"} and r["per_town"].keys() == {"Town02"}
    # the points target ignores empty cells: fewer cells are counted than with the maps
    assert (r["pixels"] < 4 * 64 * 64) == (target == "points")


def test_bev_walls_augmentation(data, tmp_path):
    from drlth.perception.data import PointClass
    from drlth.perception.datasets import point_set

    def cfg(walls, epochs=2):
        return load_dataclass(
            BevTrainConfig,
            {
                "data": {"root": str(data / "kitti"), "target": "maps"},
                "network": {"mlp_widths": [8, 16], "unet_widths": [8, 16]},
                "optim": {"epochs": epochs, "batch_size": 2, "lr": 1e-2},
                "walls": walls,
                "log": QUIET,
            },
        )

    c = cfg(1.0)
    scans = point_set(c.data, c.network, c.seed, classes=True)
    flags = np.array([True, False])
    p_aug, _, t_aug = scans.batch([0, 1], walls=flags)
    p_off, _, t_off = scans.batch([0, 1])
    torch.testing.assert_close(t_aug, t_off)  # the targets do not change
    torch.testing.assert_close(p_aug[1], p_off[1])  # an unflagged scan is untouched
    g = torch.from_numpy(scans.classes_of(0) == PointClass.OTHER_GROUND)
    n = len(g)  # scan 0's points, before the batch's padding
    assert bool(g.any()) and bool((p_aug[0, :n][g, 2] > p_off[0, :n][g, 2]).all())  # raised
    torch.testing.assert_close(p_aug[0, :n][~g], p_off[0, :n][~g])
    # training: deterministic with the augmentation, and different from training without it
    r1, r2, r0 = tmp_path / "a", tmp_path / "b", tmp_path / "off"
    train("bev", c, r1)
    train("bev", c, r2)
    train("bev", cfg(0.0), r0)
    loss = [[row["loss"] for row in _rows(r)] for r in (r1, r2, r0)]
    assert loss[0] == loss[1] and loss[0] != loss[2]
    with pytest.raises(ConfigError, match="walls"):
        cfg(1.5)


def test_student_eval_matches_a_by_hand_count(data, tmp_path):
    cfg = _student(data, optim={"epochs": 1, "batch_size": 4})
    ck = train("student", cfg, tmp_path / "s")
    r = evaluate_checkpoint(ck, data / "cs", split="val")
    model = load_network(ck)
    from drlth.perception.data import load_pair, scan_cityscapes

    inter = np.zeros(2)
    union = np.zeros(2)
    for s in scan_cityscapes(data / "cs", "val"):
        rgb, lab = load_pair(s, (32, 32))
        with torch.no_grad():
            x = torch.from_numpy(rgb.copy()).permute(2, 0, 1)[None].float() / 255
            pred = model(x).argmax(1)[0].numpy()
        keep = lab != 255
        for c in (0, 1):
            inter[c] += ((pred == c) & (lab == c) & keep).sum()
            union[c] += (((pred == c) | (lab == c)) & keep).sum()
    iou = [inter[c] / union[c] for c in (0, 1) if union[c] > 0]
    assert r["miou"] == pytest.approx(sum(iou) / len(iou))
    assert r["frames"] == 2 and r["image_size"] == [32, 32]
