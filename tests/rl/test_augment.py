"""Mirror augmentation: the transform, its symmetry against the simulator's own sensors,
and its use by the behaviour-cloning fit and the recipe's config."""

from __future__ import annotations

import numpy as np
import pytest

from drlth.rl.augment import mirror_batch
from tests.sim.sensors.sensor_scenes import make_rig, observe_one, random_agents, random_map


def _batch(rng, C=3, L=4, P=5):
    F, S = L + P, C * L
    return {
        "fpv": rng.integers(0, 2, (C * F, 84, 84), dtype=np.uint8),
        "bev": rng.integers(0, 2, (C * F, 64, 64), dtype=np.uint8),
        "window": np.zeros((S, 6), np.int64),
        "velocity": rng.normal(size=(S, 2)).astype(np.float32),
        "goal": rng.normal(size=(S, 3)).astype(np.float32),
        "actions": rng.normal(size=(S, 2)).astype(np.float32),
        "teacher_actions": rng.normal(size=(S, 2)).astype(np.float32),
        "returns": rng.normal(size=S).astype(np.float32),
    }


def test_mirror_batch_flips_only_the_chosen_chunks():
    rng = np.random.default_rng(0)
    b = _batch(rng)
    ref = {k: v.copy() for k, v in b.items()}
    out = mirror_batch(b, np.array([False, True, False]))
    assert out is b
    F, L = 9, 4
    fr = slice(F, 2 * F)  # chunk 1's frames
    sm = slice(L, 2 * L)  # chunk 1's samples
    for key in ("fpv", "bev"):
        np.testing.assert_array_equal(b[key][fr], ref[key][fr][:, :, ::-1])
        np.testing.assert_array_equal(b[key][:F], ref[key][:F])
        np.testing.assert_array_equal(b[key][2 * F :], ref[key][2 * F :])
    np.testing.assert_array_equal(b["goal"][sm, :2], ref["goal"][sm, :2])
    np.testing.assert_array_equal(b["goal"][sm, 2], -ref["goal"][sm, 2])
    for key in ("velocity", "actions", "teacher_actions"):
        np.testing.assert_array_equal(b[key][sm, 0], ref[key][sm, 0])
        np.testing.assert_array_equal(b[key][sm, 1], -ref[key][sm, 1])
    keep = np.r_[0:L, 2 * L : 3 * L]
    for key in ("velocity", "goal", "actions", "teacher_actions", "returns"):
        np.testing.assert_array_equal(b[key][keep], ref[key][keep])
    np.testing.assert_array_equal(b["returns"], ref["returns"])
    # twice is the identity
    mirror_batch(b, np.array([False, True, False]))
    for key in ref:
        np.testing.assert_array_equal(b[key], ref[key])


def test_mirror_batch_rejects_a_flip_mask_that_does_not_divide_the_batch():
    b = _batch(np.random.default_rng(1), C=3)
    with pytest.raises(ValueError, match="do not divide"):
        mirror_batch(b, np.array([True, False]))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_mirrored_scene_gives_the_mirrored_images(seed):
    """The premise of the augmentation: reflect a scene in the robot's heading line and
    the simulator's FPV and BEV are the originals reflected left to right."""
    rng = np.random.default_rng(seed)
    drivable, occ = random_map(rng)
    # the scene symmetric about the world's x axis (rows are y: the grid's origin is at
    # y = -20 m and there are 160 rows of 0.25 m, so row i <-> 159 - i is y <-> -y) ...
    drivable = drivable | drivable[::-1]
    occ = occ & occ[::-1]
    rig = make_rig(drivable, occ)
    discs, boxes = random_agents(rng, spread=12.0)
    m_discs, m_boxes = discs.copy(), boxes.copy()
    m_discs[:, 1] *= -1.0
    m_boxes[:, 1] *= -1.0
    m_boxes[:, 2] *= -1.0
    # ... and the robot on that axis, heading along it, so the mirror is its heading line
    x = float(rng.uniform(-5.0, 5.0))
    yaw = float(rng.choice([0.0, np.pi]))
    f, b, _ = observe_one(rig, (x, 0.0, yaw), discs, boxes)
    mf, mb, _ = observe_one(rig, (x, 0.0, yaw), m_discs, m_boxes)
    assert f.any() and b.any() and not b.all()  # something to mirror
    # rasterisation ties on the mirror line may split differently: allow a few pixels
    assert np.mean(mf != f[:, ::-1]) < 0.001
    assert np.mean(mb != b[:, ::-1]) < 0.001
    # and the images are not symmetric by themselves (the check above would then be empty)
    assert np.mean(f != f[:, ::-1]) > 0.01 or np.mean(b != b[:, ::-1]) > 0.01


def test_bc_fit_with_mirror_learns_the_unseen_hand():
    """Every label turns left (w = +0.8) towards a goal on the left: without mirroring the
    fitted policy turns left whatever the goal; with it, it turns right towards a goal on
    the right, which it never saw."""
    import torch

    from drlth.models import build_model
    from drlth.rl.bc import fit_bc
    from drlth.rl.ppo import evaluate_batch
    from drlth.rl.storage import FrameRolloutStorage

    rng = np.random.default_rng(0)
    E, S = 4, 64
    st = FrameRolloutStorage(E, S, 6)
    ang = rng.uniform(0.3, 1.2, (S, E))  # goals on the left only
    st.goal[:] = np.stack([np.full((S, E), 5.0), np.cos(ang), np.sin(ang)], -1)
    st.actions[:] = (0.5, 0.8)
    st.age[:] = np.arange(S)[:, None]

    def fitted(mirror):
        torch.manual_seed(0)
        model = build_model({"name": "drlth", "encoder_channels": [4, 4, 4]})
        fit_bc(model, st, epochs=20, lr=3e-3, chunk_len=16, minibatch_size=64, seed=0,
               log=lambda _: None, mirror=mirror)  # fmt: skip
        b = st.chunk_batch(np.array([[0, 0], [1, 16]]), 16)
        b["goal"][:, 2] *= -1.0  # the same goals, on the right
        with torch.no_grad():
            return evaluate_batch(model, b).mean[:, 1].numpy()

    w_plain, w_mirror = fitted(0.0), fitted(0.5)
    assert np.all(w_plain > 0.3), w_plain
    assert np.all(w_mirror < -0.1), w_mirror


def test_recipe_config_validates_mirror():
    from drlth.errors import ConfigError
    from drlth.rl.recipe_config import BCPhase, DaggerPhase

    assert BCPhase(mirror=0.5).mirror == 0.5 and DaggerPhase(mirror=1).mirror == 1
    for bad in (-0.1, 1.5, True, float("nan"), "0.5"):
        with pytest.raises(ConfigError, match="mirror"):
            BCPhase(mirror=bad)
        with pytest.raises(ConfigError, match="mirror"):
            DaggerPhase(mirror=bad)
