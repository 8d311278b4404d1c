"""The checkpoint format: safetensors for tensors, JSON for the rest; nothing that runs code.

This module knows the files, not what trained them: the trainers (:mod:`drlth.rl.trainer`,
:mod:`drlth.rl.rgl.trainer`) write it, :mod:`drlth.models.checkpoint` reads networks from it
and :mod:`drlth.policies` turns it into a policy, dispatching on :func:`checkpoint_algo`.

A checkpoint is a directory::

    model.safetensors       model state_dict (float tensors)
    optimizer.safetensors   optimizer tensors, keys "state.<param index>.<name>"
    trainer.safetensors     trainer arrays (rollout state, RNG states, env state)
    state.json              format, versions, config, counters, JSON-able state,
                            and the SHA-256 of each file above

Writing is atomic: everything goes into a temporary sibling directory, each file
and the directory are fsync'ed, then the directory is renamed into place and the
``latest`` pointer file is replaced (temp file + fsync + ``os.replace``). A
SIGKILL at any moment leaves the previous checkpoint intact and ``latest``
pointing at a complete one.

Loading never unpickles: JSON is parsed with :mod:`json`, tensors with
safetensors (which refuses anything that is not its own format, such as a
pickle); digests are checked first, and every float tensor must be finite.

The algorithm that wrote a checkpoint is ``state.json``'s ``"algo"`` (``"rgl"``, ...); a
shipped network (``config.json`` + ``model.safetensors``, :func:`drlth.models.checkpoint.
save_model`) may carry one too. Without it the algorithm is :data:`DEFAULT_ALGO`, PPO's.
"""

from __future__ import annotations

import hashlib
import json
import os
import shutil
import uuid
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from drlth.errors import CheckpointError

if TYPE_CHECKING:
    import torch

FORMAT = "drlth-checkpoint"
FORMAT_VERSION = 1
TENSOR_FILES = ("model.safetensors", "optimizer.safetensors", "trainer.safetensors")
LATEST = "latest"
#: Algorithm of a checkpoint whose JSON names none (the PPO trainer and shipped networks).
DEFAULT_ALGO = "ppo"


@dataclass
class Checkpoint:
    """A loaded checkpoint.

    :attr model: model state_dict tensors; :attr optimizer: optimizer tensors
    (flat keys); :attr arrays: trainer arrays (numpy); :attr state: the parsed
    state.json; :attr path: its directory.
    """

    path: Path
    state: dict[str, Any]
    model: dict[str, torch.Tensor]
    optimizer: dict[str, torch.Tensor]
    arrays: dict[str, np.ndarray]


# ----------------------------------------------------------------- helpers
def _fsync_dir(path: Path) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def _write_file(path: Path, data: bytes) -> None:
    with open(path, "wb") as f:
        f.write(data)
        f.flush()
        os.fsync(f.fileno())


def _sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def _is_tensor(x: Any) -> bool:
    """A torch tensor (told without importing torch: this module imports it only to write or
    read tensor files)."""
    return type(x).__module__.startswith("torch") and hasattr(x, "detach")


def _check_finite(name: str, tensors: Mapping[str, Any]) -> None:
    for key, t in tensors.items():
        arr = t.detach().cpu().numpy() if _is_tensor(t) else np.asarray(t)
        if arr.dtype.kind in "fc" and not np.all(np.isfinite(arr)):
            raise CheckpointError(f"{name}: tensor '{key}' holds NaN or Inf values")


def optimizer_to_flat(opt_state: dict[str, Any]) -> tuple[dict[str, torch.Tensor], dict]:
    """Split ``optimizer.state_dict()`` into flat tensors and a JSON-able rest."""
    tensors: dict[str, torch.Tensor] = {}
    scalars: dict[str, dict[str, Any]] = {}
    for idx, st in opt_state["state"].items():
        for name, value in st.items():
            if _is_tensor(value):
                tensors[f"state.{idx}.{name}"] = value.detach().cpu().contiguous()
            else:
                scalars.setdefault(str(idx), {})[name] = value
    return tensors, {"param_groups": opt_state["param_groups"], "scalars": scalars}


def optimizer_from_flat(tensors: dict[str, torch.Tensor], meta: dict[str, Any]) -> dict[str, Any]:
    """Inverse of :func:`optimizer_to_flat`: a dict for ``optimizer.load_state_dict``."""
    state: dict[int, dict[str, Any]] = {}
    for key, value in tensors.items():
        _, idx, name = key.split(".", 2)
        state.setdefault(int(idx), {})[name] = value
    for idx, st in meta.get("scalars", {}).items():
        state.setdefault(int(idx), {}).update(st)
    return {"state": state, "param_groups": meta["param_groups"]}


def split_arrays(obj: Any, arrays: dict[str, np.ndarray], prefix: str) -> Any:
    """Replace numpy arrays inside a nested dict/list by ``{"__array__": key}`` references."""
    if isinstance(obj, np.ndarray):
        arrays[prefix] = np.ascontiguousarray(obj)
        return {"__array__": prefix}
    if isinstance(obj, dict):
        return {str(k): split_arrays(v, arrays, f"{prefix}/{k}") for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [split_arrays(v, arrays, f"{prefix}/{i}") for i, v in enumerate(obj)]
    if isinstance(obj, np.generic):
        return obj.item()
    return obj


def join_arrays(obj: Any, arrays: Mapping[str, np.ndarray]) -> Any:
    """Inverse of :func:`split_arrays`."""
    if isinstance(obj, dict):
        if set(obj) == {"__array__"}:
            key = obj["__array__"]
            if key not in arrays:
                raise CheckpointError(f"checkpoint lacks the array '{key}'")
            return arrays[key]
        return {k: join_arrays(v, arrays) for k, v in obj.items()}
    if isinstance(obj, list):
        return [join_arrays(v, arrays) for v in obj]
    return obj


# ----------------------------------------------------------------- writing
def save_checkpoint(
    root: str | Path,
    name: str,
    model_state: Mapping[str, torch.Tensor],
    optimizer_state: dict[str, Any],
    arrays: Mapping[str, np.ndarray],
    state: dict[str, Any],
    keep: int | None = None,
) -> Path:
    """Write checkpoint ``root/name`` atomically and point ``root/latest`` at it.

    :param model_state: ``model.state_dict()``.
    :param optimizer_state: ``optimizer.state_dict()``.
    :param arrays: numpy arrays of the trainer (rollout state, RNG states...).
    :param state: JSON-able dict (config, counters, ...).
    :param keep: delete older checkpoints so that at most ``keep`` remain.
    :raises CheckpointError: if a tensor is NaN/Inf (nothing is written).
    :returns: the checkpoint's directory.
    """
    from safetensors.numpy import save as np_save
    from safetensors.torch import save as torch_save

    root = Path(root)
    root.mkdir(parents=True, exist_ok=True)
    model_t = {k: v.detach().cpu().contiguous().clone() for k, v in model_state.items()}
    opt_t, opt_meta = optimizer_to_flat(optimizer_state)
    _check_finite("model", model_t)
    _check_finite("optimizer", opt_t)
    _check_finite("trainer", {k: v for k, v in arrays.items() if not k.startswith("env/")})
    blobs = {
        "model.safetensors": torch_save(model_t),
        "optimizer.safetensors": torch_save(opt_t),
        "trainer.safetensors": np_save({k: np.ascontiguousarray(v) for k, v in arrays.items()}),
    }
    final = root / name
    tmp = root / f".{name}.tmp-{uuid.uuid4().hex[:8]}"
    tmp.mkdir()
    try:
        digests = {}
        for fname, data in blobs.items():
            _write_file(tmp / fname, data)
            digests[fname] = hashlib.sha256(data).hexdigest()
        doc = dict(state)
        doc.update(
            format=FORMAT,
            format_version=FORMAT_VERSION,
            files=digests,
            optimizer=opt_meta,
        )
        _write_file(tmp / "state.json", json.dumps(doc, indent=1, allow_nan=False).encode())
        _fsync_dir(tmp)
        if final.exists():  # same name written again: move the old one aside first
            trash = root / f".{name}.old-{uuid.uuid4().hex[:8]}"
            os.rename(final, trash)
            shutil.rmtree(trash, ignore_errors=True)
        os.rename(tmp, final)
        _fsync_dir(root)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise
    ptr_tmp = root / f".{LATEST}.tmp-{uuid.uuid4().hex[:8]}"
    _write_file(ptr_tmp, (name + "\n").encode())
    os.replace(ptr_tmp, root / LATEST)
    _fsync_dir(root)
    if keep is not None:
        _prune(root, keep, protect=name)
    return final


def _prune(root: Path, keep: int, protect: str) -> None:
    done = sorted(p for p in root.iterdir() if p.is_dir() and not p.name.startswith("."))
    for p in done[: max(0, len(done) - keep)]:
        if p.name != protect:
            shutil.rmtree(p, ignore_errors=True)


# ----------------------------------------------------------------- reading
def load_checkpoint(path: str | Path) -> Checkpoint:
    """Load and validate a checkpoint directory; never unpickles.

    :raises CheckpointError: if a file is missing, altered, not safetensors/JSON,
        of another format, or holds NaN/Inf.
    """
    from safetensors.numpy import load as np_load
    from safetensors.torch import load as torch_load

    path = Path(path)
    if not path.is_dir():
        raise CheckpointError(f"checkpoint {path} is not a directory")
    sj = path / "state.json"
    if not sj.is_file():
        raise CheckpointError(f"checkpoint {path} has no state.json")
    try:
        state = json.loads(sj.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CheckpointError(f"checkpoint {path}: state.json is not valid JSON ({exc})") from None
    if not isinstance(state, dict) or state.get("format") != FORMAT:
        raise CheckpointError(f"checkpoint {path}: state.json is not a {FORMAT} file")
    if state.get("format_version") != FORMAT_VERSION:
        raise CheckpointError(
            f"checkpoint {path}: format version {state.get('format_version')} is not supported "
            f"(this drlth reads version {FORMAT_VERSION})"
        )
    files = state.get("files")
    if not isinstance(files, dict):
        raise CheckpointError(f"checkpoint {path}: state.json lists no files")
    loaded: dict[str, Any] = {}
    for fname in TENSOR_FILES:
        fp = path / fname
        if not fp.is_file():
            raise CheckpointError(f"checkpoint {path} lacks {fname}")
        data = fp.read_bytes()
        if hashlib.sha256(data).hexdigest() != files.get(fname):
            raise CheckpointError(f"checkpoint {path}: {fname} does not match its recorded digest")
        try:
            loaded[fname] = np_load(data) if fname == "trainer.safetensors" else torch_load(data)
        except Exception as exc:  # safetensors raises its own error types
            raise CheckpointError(
                f"checkpoint {path}: {fname} is not a valid safetensors file ({exc})"
            ) from None
    ckpt = Checkpoint(
        path=path,
        state=state,
        model=loaded["model.safetensors"],
        optimizer=loaded["optimizer.safetensors"],
        arrays=loaded["trainer.safetensors"],
    )
    _check_finite(f"checkpoint {path} model", ckpt.model)
    _check_finite(f"checkpoint {path} optimizer", ckpt.optimizer)
    return ckpt


def find_latest(root: str | Path) -> Path:
    """The newest loadable checkpoint under ``root`` (a run's ``checkpoints/`` dir).

    Follows the ``latest`` pointer; if it is missing or broken, falls back to the
    newest directory that loads.

    :raises CheckpointError: if none is usable.
    """
    root = Path(root)
    if (root / "checkpoints").is_dir():
        root = root / "checkpoints"
    candidates: list[Path] = []
    ptr = root / LATEST
    if ptr.is_file():
        candidates.append(root / ptr.read_text().strip())
    if root.is_dir():
        candidates += sorted(
            (p for p in root.iterdir() if p.is_dir() and not p.name.startswith(".")),
            reverse=True,
        )
    errors = []
    for c in candidates:
        try:
            load_checkpoint(c)
            return c
        except CheckpointError as exc:
            errors.append(str(exc))
    detail = "; ".join(errors) if errors else "none found"
    raise CheckpointError(f"no usable checkpoint under {root}: {detail}")


def checkpoint_dir(path: str | Path) -> Path:
    """The checkpoint directory ``path`` names: itself when it holds ``state.json`` or
    ``config.json``, else the newest usable checkpoint of the run (:func:`find_latest`).

    :raises CheckpointError: when ``path`` is not a directory or holds no usable checkpoint.
    """
    path = Path(path)
    if not path.is_dir():
        raise CheckpointError(f"checkpoint directory not found: {path}")
    if (path / "state.json").is_file() or (path / "config.json").is_file():
        return path
    return find_latest(path)


def checkpoint_algo(path: str | Path) -> str:
    """The algorithm that wrote the checkpoint (or run) ``path``: the ``"algo"`` of its
    ``config.json`` or ``state.json``, :data:`DEFAULT_ALGO` when it names none.

    Only the JSON is read (no tensors, no digests).

    :raises CheckpointError: no checkpoint there, or JSON that is not a mapping.
    """
    d = checkpoint_dir(path)
    f = d / "config.json" if (d / "config.json").is_file() else d / "state.json"
    try:
        doc = json.loads(f.read_text())
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise CheckpointError(f"checkpoint {f}: invalid JSON ({exc})") from None
    if not isinstance(doc, dict):
        raise CheckpointError(f"checkpoint {f}: not a JSON mapping")
    algo = doc.get("algo", DEFAULT_ALGO)
    if not isinstance(algo, str):
        raise CheckpointError(f"checkpoint {f}: 'algo' must be a string, got {algo!r}")
    return algo
