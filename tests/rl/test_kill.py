"""SIGKILL during training or during a checkpoint write leaves an intact checkpoint."""

import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

from drlth.checkpoint import find_latest, load_checkpoint
from drlth.rl.trainer import Trainer

from .fakes import fake_env_factory, tiny_model_factory

SCRIPT = Path(__file__).with_name("_kill_script.py")


def _run_until(run_dir, mode, marker, timeout=60):
    proc = subprocess.Popen(
        [sys.executable, str(SCRIPT), str(run_dir), mode],
        stdout=subprocess.PIPE,
        text=True,
        env={**os.environ, "PYTHONUNBUFFERED": "1"},
    )
    try:
        for line in proc.stdout:
            if line.startswith(marker):
                break
        else:
            pytest.fail(f"child ended without printing {marker}")
    finally:
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=timeout)
    assert proc.returncode == -signal.SIGKILL


@pytest.mark.parametrize("mode,marker", [("train", "SAVED 3"), ("ckpt", "WRITING")])
def test_sigkill_leaves_a_resumable_checkpoint(tmp_path, mode, marker):
    run = tmp_path / "run"
    _run_until(run, mode, marker)
    latest = find_latest(run / "checkpoints")
    ck = load_checkpoint(latest)
    if mode == "ckpt":
        assert ck.state["updates"] == 1  # the half-written second checkpoint is ignored
        assert any(p.name.startswith(".") for p in (run / "checkpoints").iterdir())
    else:
        assert ck.state["updates"] >= 3
    tr = Trainer.resume(run, env_factory=fake_env_factory, model_factory=tiny_model_factory)
    start = tr.updates
    tr.train_update()
    tr.save()
    tr.close()
    assert load_checkpoint(find_latest(run / "checkpoints")).state["updates"] == start + 1
