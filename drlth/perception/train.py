"""Training loops of the perception networks: the SegFormer teacher, the ERFNet student, the BEV
network (``drlth perception train-teacher | train-student | train-bev``).

A run directory holds::

    RUN/config.yaml          the resolved config
    RUN/progress.csv         one row per epoch (runlog.COLUMNS)
    RUN/tb/                  TensorBoard scalars (<kind>/<column>)
    RUN/labelled.txt         the student's labelled frames (keys), with label_fraction < 1
    RUN/checkpoints/epoch-NNNN/   drlth checkpoints (safetensors + JSON), ``latest`` pointer

Every loop is one :func:`fit`: per epoch a permutation of the frames and the mirror flags are
drawn from ``numpy.random.default_rng([seed, epoch])``; each step sets the learning rate from
the step count alone, computes the task's loss, and takes an AdamW step. A checkpoint holds
the weights, the optimizer and torch's RNG state, and is written at epoch ends, so a resumed
run (:func:`resume`) continues exactly where an uninterrupted one would be (CPU, same thread
count; the tests check it bit for bit).

Losses: the teacher, cross-entropy on labelled pixels; the student,
:func:`drlth.perception.distill.distillation_loss` (CE on the labelled frames + T^2 KL to the
teacher's soft targets on all frames); the BEV network, binary cross-entropy on the cells
whose target is not 255.
"""

from __future__ import annotations

import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn
from tqdm.auto import tqdm

from drlth.checkpoint import find_latest, load_checkpoint, optimizer_from_flat
from drlth.config import dump_yaml, load_dataclass, to_dict
from drlth.errors import CheckpointError, ConfigError
from drlth.perception.checkpoint import load_network, save_network
from drlth.perception.data.cityscapes import scan_cityscapes
from drlth.perception.data.classes import IGNORE
from drlth.perception.datasets import ImageSet, point_set
from drlth.perception.distill import cross_entropy_labelled, distillation_loss
from drlth.perception.evaluate import evaluate_images, evaluate_points, teacher_groups
from drlth.perception.runlog import EpochLogger
from drlth.perception.trainconfig import (
    TRAIN_CONFIGS,
    BevTrainConfig,
    ImageData,
    OptimConfig,
    StudentTrainConfig,
    TeacherTrainConfig,
)

POLY_POWER = 0.9


@dataclass
class Task:
    """What :func:`fit` trains: a model, its frames and its loss.

    :attr step: ``(frame indices, mirror flags, augmentation flags) -> {"loss": tensor with
        grad, ...}``; the other entries (``ce``, ``kd``) are logged as epoch means. The flags
        are None when the task has no such augmentation.
    :attr augment: probability of a frame's augmentation flag (per frame and epoch, drawn
        like the mirror flags); 0: no flags.
    :attr validate: ``() -> metrics dict`` (:mod:`.metrics`' result) or None.
    :attr state: JSON-able facts written into every checkpoint (image size, label space).
    """

    kind: str
    model: nn.Module
    frames: int
    step: Callable[[np.ndarray, np.ndarray | None, np.ndarray | None], dict[str, torch.Tensor]]
    mirror: bool
    validate: Callable[[], dict] | None = None
    state: dict[str, Any] | None = None
    augment: float = 0.0


def learning_rate(optim: OptimConfig, step: int, total: int) -> float:
    """The learning rate of step ``step`` of ``total`` (poly: ``lr (1 - step/total)^0.9``)."""
    if optim.schedule == "constant":
        return optim.lr
    return optim.lr * (1.0 - min(step, total) / total) ** POLY_POWER


# ------------------------------------------------------------------ the loop
def fit(task: Task, cfg: Any, run_dir: Path, ckpt=None) -> Path:
    """Train ``task`` with ``cfg.optim`` for ``cfg.optim.epochs`` epochs (from the checkpoint
    ``ckpt`` when resuming); returns the last checkpoint's directory."""
    optim: OptimConfig = cfg.optim
    model = task.model
    opt = torch.optim.AdamW(model.parameters(), lr=optim.lr, weight_decay=optim.weight_decay)
    start = 0
    if ckpt is not None:
        model.load_state_dict(ckpt.model, strict=True)
        opt.load_state_dict(optimizer_from_flat(ckpt.optimizer, ckpt.state["optimizer"]))
        torch.set_rng_state(torch.from_numpy(np.array(ckpt.arrays["rng/torch"], np.uint8)))
        start = int(ckpt.state["epoch"])
    per_epoch = math.ceil(task.frames / optim.batch_size)
    total = optim.epochs * per_epoch
    logger = EpochLogger(run_dir, task.kind, cfg.log.tensorboard)
    logger.truncate_after(start)
    last = ckpt.path if ckpt is not None else None
    try:
        for epoch in range(start, optim.epochs):
            rng = np.random.default_rng([cfg.seed, epoch])
            order = rng.permutation(task.frames)
            flips = rng.random(task.frames) < 0.5 if task.mirror else None
            augs = rng.random(task.frames) < task.augment if task.augment > 0 else None
            model.train()
            sums: dict[str, float] = {}
            t0 = time.perf_counter()
            bar = tqdm(
                range(per_epoch),
                desc=f"{task.kind} {epoch + 1}/{optim.epochs}",
                disable=not cfg.log.progress,
                leave=False,
            )
            for b in bar:
                step = epoch * per_epoch + b
                lr = learning_rate(optim, step, total)
                for g in opt.param_groups:
                    g["lr"] = lr
                idx = order[b * optim.batch_size : (b + 1) * optim.batch_size]
                losses = task.step(
                    idx,
                    None if flips is None else flips[idx],
                    None if augs is None else augs[idx],
                )
                opt.zero_grad(set_to_none=True)
                losses["loss"].backward()
                if optim.grad_clip > 0:
                    nn.utils.clip_grad_norm_(model.parameters(), optim.grad_clip)
                opt.step()
                for k, v in losses.items():
                    sums[k] = sums.get(k, 0.0) + float(v.detach()) * len(idx)
                bar.set_postfix(loss=f"{float(losses['loss'].detach()):.4f}")
            seconds = time.perf_counter() - t0
            row: dict[str, Any] = {k: v / task.frames for k, v in sums.items()}
            row.update(
                epoch=epoch + 1,
                step=(epoch + 1) * per_epoch,
                lr=lr,
                samples=task.frames,
                samples_per_s=task.frames / max(seconds, 1e-9),
                seconds=seconds,
            )
            val = task.validate() if task.validate is not None else None
            if val is not None:
                row["val_miou"] = val["miou"]
                row["val_iou_traversable"] = val["iou"][1]
            logger.log(row)
            if (epoch + 1) % cfg.log.checkpoint_every == 0 or epoch + 1 == optim.epochs:
                state = {
                    **(task.state or {}),
                    "kind": task.kind,
                    "epoch": epoch + 1,
                    "step": (epoch + 1) * per_epoch,
                    "train_config": to_dict(cfg),
                    "val": val,
                }
                last = save_network(
                    model,
                    run_dir / "checkpoints",
                    f"epoch-{epoch + 1:04d}",
                    opt.state_dict(),
                    state,
                    arrays={"rng/torch": torch.get_rng_state().numpy()},
                    keep=cfg.log.keep,
                )
    finally:
        logger.close()
    return last


def start_run(cfg: Any, run_dir: str | Path) -> Path:
    """Make the run directory ``run_dir`` (which must not hold a run) and save the config."""
    run_dir = Path(run_dir)
    if (run_dir / "checkpoints").exists():
        raise ConfigError(f"{run_dir} already holds a run; use --resume {run_dir}")
    run_dir.mkdir(parents=True, exist_ok=True)
    dump_yaml(cfg, run_dir / "config.yaml")
    return run_dir


# ------------------------------------------------------------------ teacher
def _image_samples(data: ImageData):
    return scan_cityscapes(data.root, data.split, data.cities)


def build_teacher_task(cfg: TeacherTrainConfig) -> Task:
    """The teacher's task: SegFormer at ``cfg.image_size`` on the training frames."""
    from drlth.perception.segformer import SegformerTeacher, load_local_segformer

    train = ImageSet(_image_samples(cfg.data), cfg.image_size, cfg.data, cfg.labels)
    val = ImageSet(_image_samples(cfg.val), cfg.image_size, cfg.val) if cfg.val else None
    torch.manual_seed(cfg.seed)
    model = load_local_segformer(cfg.init).train() if cfg.init else SegformerTeacher(cfg.network)
    want = 19 if cfg.labels == "cityscapes" else 2
    if model.cfg.num_labels != want:
        raise ConfigError(f"init {cfg.init}: {model.cfg.num_labels} classes, labels needs {want}")
    groups = teacher_groups(model.cfg.num_labels)

    def step(idx, flip, _aug=None):
        image, labels = train.batch(idx, flip)
        ce = cross_entropy_labelled(model(image), labels)
        return {"loss": ce, "ce": ce.detach()}

    def validate():
        return evaluate_images(model, val, cfg.optim.batch_size, groups)

    state = {"image_size": list(cfg.image_size), "labels": cfg.labels}
    return Task("teacher", model, len(train), step, cfg.hflip, val and validate, state)


# ------------------------------------------------------------------ student
def load_teacher(path: str | Path) -> tuple[nn.Module, tuple[int, int] | None]:
    """A frozen teacher and the image size it was trained at (None when unknown): a perception
    checkpoint (or run) of a SegFormer, or a local ``save_pretrained`` folder."""
    from drlth.perception.segformer import load_local_segformer

    p = Path(path)
    cfg_json = p / "config.json"
    if cfg_json.is_file() and not (p / "state.json").is_file():
        try:
            is_hf = json.loads(cfg_json.read_text()).get("model_type") == "segformer"
        except (UnicodeDecodeError, json.JSONDecodeError, AttributeError):
            is_hf = False
        if is_hf:
            teacher, size = load_local_segformer(p), None
            return _freeze(teacher), size
    model = load_network(p)
    if type(model).__name__ != "SegformerTeacher":
        raise CheckpointError(f"teacher {path}: a {type(model).__name__}, not a SegFormer teacher")
    from drlth.checkpoint import checkpoint_dir

    state = load_checkpoint(checkpoint_dir(p)).state
    size = state.get("image_size")
    return _freeze(model), (tuple(size) if size else None)


def _freeze(model: nn.Module) -> nn.Module:
    model.eval()
    for q in model.parameters():
        q.requires_grad_(False)
    return model


def labelled_frames(n: int, fraction: float, seed: int) -> np.ndarray:
    """bool ``[n]``: the ``round(fraction n)`` labelled frames (at least one when fraction >
    0), a seeded draw independent of the frame order's."""
    k = n if fraction >= 1.0 else (max(1, round(fraction * n)) if fraction > 0 else 0)
    mask = np.zeros(n, bool)
    mask[np.random.default_rng([seed, 2**20]).permutation(n)[:k]] = True
    return mask


def build_student_task(cfg: StudentTrainConfig, run_dir: Path | None = None) -> Task:
    """The student's task: ERFNet at its config's size, CE on the labelled frames and, with a
    teacher, the distillation term on every frame."""
    from drlth.perception.erfnet import ERFNet

    samples = _image_samples(cfg.data)
    size = (cfg.network.image_height, cfg.network.image_width)
    labelled = labelled_frames(len(samples), cfg.label_fraction, cfg.seed)
    teacher, t_size, groups = None, None, None
    if cfg.teacher is not None:
        teacher, t_size = load_teacher(cfg.teacher)
        t_size = cfg.teacher_image_size or t_size
        if t_size is None:
            raise ConfigError(
                f"teacher {cfg.teacher} does not record its image size: set teacher_image_size"
            )
        groups = teacher_groups(teacher.cfg.num_labels, cfg.teacher_groups)
    else:  # labels only: the labelled frames are the training set
        samples = [s for s, m in zip(samples, labelled) if m]
        labelled = np.ones(len(samples), bool)
    if run_dir is not None and cfg.label_fraction < 1.0:
        keys = [s.key for s, m in zip(samples, labelled) if m]
        (run_dir / "labelled.txt").write_text("".join(k + "\n" for k in keys))
    train = ImageSet(samples, size, cfg.data)
    t_train = ImageSet(samples, t_size, cfg.data) if teacher is not None else None
    val = ImageSet(_image_samples(cfg.val), size, cfg.val) if cfg.val else None
    torch.manual_seed(cfg.seed)
    model = ERFNet(cfg.network)
    labelled_t = torch.from_numpy(labelled)

    def step(idx, flip, _aug=None):
        image, labels = train.batch(idx, flip)
        t_logits = None
        if teacher is not None:
            with torch.no_grad():
                t_logits = teacher(t_train.batch(idx, flip)[0])
        out = distillation_loss(
            model(image), labels, t_logits, cfg.distill, labelled_t[idx], groups
        )
        return {"loss": out.total, "ce": out.ce, "kd": out.kd}

    def validate():
        return evaluate_images(model, val, cfg.optim.batch_size)

    state = {
        "image_size": list(size),
        "labelled_frames": int(labelled.sum()),
        "frames": len(samples),
        "teacher_image_size": list(t_size) if t_size else None,
    }
    return Task("student", model, len(train), step, cfg.hflip, val and validate, state)


# ------------------------------------------------------------------ BEV
def build_bev_task(cfg: BevTrainConfig) -> Task:
    """The BEV network's task: masked binary cross-entropy against the 64x64 targets."""
    from drlth.perception.bevnet import BevNet

    train = point_set(cfg.data, cfg.network, cfg.seed, classes=cfg.walls > 0)
    val = point_set(cfg.val, cfg.network, cfg.seed) if cfg.val else None
    torch.manual_seed(cfg.seed)
    model = BevNet(cfg.network)
    pos_weight = torch.tensor(cfg.pos_weight)

    def step(idx, flip, walls=None):
        points, mask, target = train.batch(idx, flip, walls)
        logits = model(points, mask)[:, 0]  # [B, S, S]
        keep = target != IGNORE
        if not bool(keep.any()):
            loss = logits.sum() * 0.0
        else:
            loss = F.binary_cross_entropy_with_logits(
                logits[keep], target[keep].float(), pos_weight=pos_weight
            )
        return {"loss": loss, "ce": loss.detach()}

    def validate():
        return evaluate_points(model, val, cfg.optim.batch_size)

    state = {"target": cfg.data.target, "empty_cells": cfg.data.empty_cells}
    return Task("bev", model, len(train), step, cfg.mirror, val and validate, state, cfg.walls)


# ------------------------------------------------------------------ entry points
BUILDERS: dict[str, Callable[..., Task]] = {
    "teacher": lambda cfg, run_dir: build_teacher_task(cfg),
    "student": build_student_task,
    "bev": lambda cfg, run_dir: build_bev_task(cfg),
}


def train(kind: str, cfg: Any, run_dir: str | Path) -> Path:
    """Start a new run of ``kind`` (teacher, student, bev) in ``run_dir``; returns its last
    checkpoint."""
    if not isinstance(cfg, TRAIN_CONFIGS[kind]):
        raise ConfigError(f"train {kind}: expected a {TRAIN_CONFIGS[kind].__name__}")
    run = start_run(cfg, run_dir)
    return fit(BUILDERS[kind](cfg, run), cfg, run)


def resume(run_dir: str | Path) -> Path:
    """Continue the run in ``run_dir`` from its newest intact checkpoint (same config, same
    frames) to its last epoch; returns its last checkpoint.

    :raises CheckpointError: no usable checkpoint (a run stopped in its first epoch).
    """
    run = Path(run_dir)
    ckpt = load_checkpoint(find_latest(run / "checkpoints"))
    kind = ckpt.state.get("kind")
    if kind not in TRAIN_CONFIGS:
        raise CheckpointError(f"{run}: not a perception training run (kind {kind!r})")
    cfg = load_dataclass(TRAIN_CONFIGS[kind], ckpt.state["train_config"], "run config")
    return fit(BUILDERS[kind](cfg, run), cfg, run, ckpt)
