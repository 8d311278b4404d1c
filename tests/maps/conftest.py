"""Fixtures of the maps tests (data in maps_testdata.py)."""

from __future__ import annotations

from pathlib import Path

import pytest
from maps_testdata import synth_text


@pytest.fixture()
def synth_xodr(tmp_path) -> Path:
    """Path of the synthetic map written into a temporary directory."""
    p = tmp_path / "synth.xodr"
    p.write_text(synth_text())
    return p
