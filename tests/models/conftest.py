"""Fixtures of the model tests."""

from __future__ import annotations

import pytest
import torch


@pytest.fixture
def gen() -> torch.Generator:
    """A fresh seeded generator per test."""
    return torch.Generator().manual_seed(1234)
