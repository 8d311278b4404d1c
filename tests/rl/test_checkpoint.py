import json
import pickle

import numpy as np
import pytest
import torch

from drlth.checkpoint import find_latest, load_checkpoint, optimizer_from_flat, save_checkpoint
from drlth.errors import CheckpointError

from .fakes import TinyNet


def _model_opt():
    torch.manual_seed(0)
    m = TinyNet()
    opt = torch.optim.Adam(m.parameters(), lr=1e-3)
    m(
        {
            "fpv": torch.ones(2, 6, 84, 84),
            "bev": torch.ones(2, 6, 64, 64),
            "velocity": torch.zeros(2, 2),
            "goal": torch.ones(2, 3),
        }
    ).value.sum().backward()
    opt.step()
    return m, opt


def _save(root, name="c1", arrays=None, model=None):
    m, opt = _model_opt()
    if model is not None:
        m = model
    return (
        save_checkpoint(
            root, name, m.state_dict(), opt.state_dict(), arrays or {"a": np.arange(3.0)}, {"x": 1}
        ),
        m,
        opt,
    )


def test_round_trip_restores_weights_and_adam_state(tmp_path):
    path, m, opt = _save(tmp_path)
    ck = load_checkpoint(path)
    assert ck.state["x"] == 1 and ck.arrays["a"].tolist() == [0.0, 1.0, 2.0]
    m2 = TinyNet()
    m2.load_state_dict(ck.model)
    for (n, p), (_, q) in zip(m.state_dict().items(), m2.state_dict().items()):
        assert torch.equal(p, q), n
    opt2 = torch.optim.Adam(m2.parameters(), lr=1e-3)
    opt2.load_state_dict(optimizer_from_flat(ck.optimizer, ck.state["optimizer"]))
    s1, s2 = opt.state_dict()["state"], opt2.state_dict()["state"]
    assert set(s1) == set(s2)
    for k in s1:
        assert torch.equal(s1[k]["exp_avg_sq"], s2[k]["exp_avg_sq"])
        assert torch.equal(s1[k]["step"], s2[k]["step"])
    assert find_latest(tmp_path) == path


def test_non_finite_values_are_never_written(tmp_path):
    m, _ = _model_opt()
    with torch.no_grad():
        m.log_std[0] = float("nan")
    with pytest.raises(CheckpointError, match="log_std"):
        _save(tmp_path, model=m)
    assert not any(p.name.startswith("c1") for p in tmp_path.iterdir())
    with pytest.raises(CheckpointError, match="NaN or Inf"):
        _save(tmp_path, "c2", arrays={"b": np.array([np.inf])})


def test_nan_in_a_stored_file_is_refused_on_load(tmp_path):
    from safetensors.torch import save

    path, m, _ = _save(tmp_path)
    sd = {k: v.clone() for k, v in m.state_dict().items()}
    sd["log_std"][1] = float("inf")
    data = save(sd)
    (path / "model.safetensors").write_bytes(data)
    st = json.loads((path / "state.json").read_text())
    import hashlib

    st["files"]["model.safetensors"] = hashlib.sha256(data).hexdigest()
    (path / "state.json").write_text(json.dumps(st))
    with pytest.raises(CheckpointError, match="NaN or Inf"):
        load_checkpoint(path)


class _Payload:
    def __init__(self, marker):
        self.marker = marker

    def __reduce__(self):
        return (open, (self.marker, "w"))  # creating the marker file proves execution


@pytest.mark.parametrize("kind", ["pickle", "torch_save"])
def test_pickle_disguised_as_checkpoint_is_refused_without_executing(tmp_path, kind):
    import hashlib

    path, _, _ = _save(tmp_path)
    marker = tmp_path / "executed"
    if kind == "pickle":
        data = pickle.dumps({"w": _Payload(str(marker))})
    else:
        f = tmp_path / "t.pt"
        torch.save({"w": _Payload(str(marker))}, f)
        data = f.read_bytes()
    assert not marker.exists()
    (path / "model.safetensors").write_bytes(data)
    st = json.loads((path / "state.json").read_text())
    st["files"]["model.safetensors"] = hashlib.sha256(data).hexdigest()  # digest made to match
    (path / "state.json").write_text(json.dumps(st))
    with pytest.raises(CheckpointError, match="not a valid safetensors"):
        load_checkpoint(path)
    assert not marker.exists()


def test_tampered_or_foreign_files_are_refused(tmp_path):
    path, _, _ = _save(tmp_path)
    (path / "optimizer.safetensors").write_bytes(b"\x00" * 16)
    with pytest.raises(CheckpointError, match="digest"):
        load_checkpoint(path)
    (path / "state.json").write_text("{not json")
    with pytest.raises(CheckpointError, match="not valid JSON"):
        load_checkpoint(path)
    (path / "state.json").write_text(json.dumps({"format": "other"}))
    with pytest.raises(CheckpointError, match="not a drlth-checkpoint"):
        load_checkpoint(path)


def test_latest_falls_back_to_an_intact_checkpoint(tmp_path):
    p1, _, _ = _save(tmp_path, "u1")
    p2, _, _ = _save(tmp_path, "u2")
    assert (tmp_path / "latest").read_text().strip() == "u2"
    (p2 / "model.safetensors").write_bytes(b"garbage")
    assert find_latest(tmp_path) == p1
    (p1 / "state.json").unlink()
    with pytest.raises(CheckpointError, match="no usable checkpoint"):
        find_latest(tmp_path)


def test_keep_prunes_old_checkpoints(tmp_path):
    for i in range(4):
        m, opt = _model_opt()
        save_checkpoint(tmp_path, f"u{i}", m.state_dict(), opt.state_dict(), {}, {}, keep=2)
    assert sorted(p.name for p in tmp_path.iterdir() if p.is_dir()) == ["u2", "u3"]
