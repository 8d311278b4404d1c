"""The baselines are reachable through the plain entry points: ``drlth.models.build_model``
(without importing ``drlth.models.baselines``) and ``drlth.policies.load_policy``."""

import subprocess
import sys

import numpy as np

from drlth.policies import load_policy
from drlth.rl.rgl import RGLPolicy


def test_build_model_knows_the_baselines_in_a_fresh_interpreter():
    # A fresh interpreter: other tests of this session import drlth.models.baselines themselves.
    code = (
        "import sys\n"
        "from drlth.models import ModelConfig, build_model\n"
        "from drlth.errors import ConfigError\n"
        "names = [type(build_model(ModelConfig(name=n, history=h))).__name__\n"
        "         for n, h in (('mmrl', 1), ('alvo', 6), ('rgl', 1))]\n"
        "try:\n"
        "    build_model('no-such-model')\n"
        "except ConfigError:\n"
        "    names.append('ConfigError')\n"
        "print(' '.join(names))\n"
    )
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, timeout=120, check=False
    )
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["MMRL", "ALVO", "RGLNetwork", "ConfigError"]


def test_load_policy_dispatches_rgl_checkpoints(tmp_path):
    from drlth.rl.rgl.config import RGLConfig
    from drlth.rl.rgl.trainer import RGLTrainer

    tr = RGLTrainer(RGLConfig(), tmp_path / "run")
    ckpt = tr.save()
    for path in (tmp_path / "run", ckpt):  # run directory (newest checkpoint) and checkpoint
        pol = load_policy(path)
        assert isinstance(pol, RGLPolicy)
        assert set(pol.obs_keys) == {"goal", "velocity", "agents", "bev"}
        for a, b in zip(pol.net.state_dict().values(), tr.net.state_dict().values(), strict=True):
            assert np.array_equal(a.numpy(), b.numpy())
