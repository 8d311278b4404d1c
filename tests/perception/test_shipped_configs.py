"""Every perception config in configs/perception loads strictly as its command's config."""

from __future__ import annotations

from pathlib import Path

import pytest

from drlth.config import load_dataclass, read_yaml
from drlth.perception.trainconfig import TRAIN_CONFIGS

CONFIGS = sorted((Path(__file__).resolve().parents[2] / "configs" / "perception").glob("*.yaml"))


def _kind(path: Path) -> str:
    return next(k for k in ("teacher", "student", "bev") if path.stem.startswith(k))


@pytest.mark.parametrize("path", CONFIGS, ids=lambda p: p.stem)
def test_config_loads(path):
    cfg = load_dataclass(TRAIN_CONFIGS[_kind(path)], read_yaml(path))
    assert cfg.seed == 0


def test_walls_config_is_the_shipped_one_plus_the_augmentation():
    root = CONFIGS[0].parent
    bev = load_dataclass(TRAIN_CONFIGS["bev"], read_yaml(root / "bev.yaml"))
    walls = load_dataclass(TRAIN_CONFIGS["bev"], read_yaml(root / "bev_walls.yaml"))
    assert bev.walls == 0.0 and walls.walls == 0.5
    assert walls.__class__(**{**walls.__dict__, "walls": 0.0}) == bev
