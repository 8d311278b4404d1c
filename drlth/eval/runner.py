"""The evaluation protocol: N episodes of one policy in one cell, in parallel.

A *cell* is (method, town, task) for Table II or (method, density) for Tables
III/IV. Every policy goes through the same loop (ARCHITECTURE.md "Policies"):
``policy.reset(seed)``, then ``policy.act(obs)`` until the episode ends.

Seeds (:mod:`drlth.seeds`): evaluation episode i of a cell uses
``EVAL_SEED_BASE + seed_offset + i``. Training, validation and evaluation seed ranges are
disjoint:

* training: ``[0, EVAL_SEED_BASE - VALIDATION_SEEDS)``;
* validation: ``[EVAL_SEED_BASE - VALIDATION_SEEDS, EVAL_SEED_BASE)``;
* evaluation: ``[EVAL_SEED_BASE, ...)``.

Planner tuning uses the first seeds of the validation range
(:func:`tuning_seeds`, ``split="tuning"``), never evaluation seeds.

Every method meets the same scenes (paired comparison). Episodes are split
into chunks run by worker processes (``spawn``); rows are sorted by seed, so
the records do not depend on the number of workers.
"""

from __future__ import annotations

import math
import multiprocessing as mp
import os
import re
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from drlth.errors import CheckpointError, ConfigError, DrlthError, SensorDataError
from drlth.eval.metrics import episode_metrics, summarize
from drlth.eval.records import (
    write_episodes_csv,
    write_summary_json,
    write_trajectory_csv,
)
from drlth.seeds import (  # noqa: F401  (the protocol's seed ranges, re-exported)
    EVAL_SEED_BASE,
    SPLITS,
    VALIDATION_SEEDS,
    eval_seeds,
    tuning_seeds,
)

#: Optional observation keys the env adds on request.
OPTIONAL_OBS_KEYS = ("ranges", "agents")
#: Safety cap on control steps of one episode (the env's time limit ends it first).
MAX_STEPS = 100_000


@dataclass(frozen=True)
class PolicySpec:
    """How to build a policy in a worker: a classical planner or a checkpoint."""

    kind: str  #: "planner" or "checkpoint"
    name: str  #: planner name or checkpoint directory
    config: dict[str, Any] = field(default_factory=dict)  #: planner config overrides


@dataclass(frozen=True)
class EnvSpec:
    """Which scenario to evaluate in."""

    env_id: str  #: e.g. "DRLTH/Town02-Task1-v0", "DRLTH/Density-0.3-v0", "DRLTH/Toy-v0"
    town: str = ""  #: town label of the records
    task: int | None = None  #: task of the records (Table II)
    density: float | None = None  #: normalised density of the records (Tables III/IV)
    weather: str = ""  #: weather passed to the env ("" = env default)
    kwargs: dict[str, Any] = field(default_factory=dict)  #: extra env kwargs


def task_env_id(town: str, task: int) -> str:
    """Env id of a Table II cell."""
    return f"DRLTH/{town}-Task{task}-v0"


def density_env_id(density: float) -> str:
    """Env id of a density level (0.0 .. 0.5)."""
    return f"DRLTH/Density-{density:.1f}-v0"


def build_policy(spec: PolicySpec):
    """Build the policy named by ``spec`` through :mod:`drlth.policies` (a planner by name, or
    a checkpoint by the algorithm that wrote it)."""
    if spec.kind == "planner":
        from drlth.policies import make_policy

        return make_policy(spec.name, **spec.config)
    if spec.kind == "checkpoint":
        path = Path(spec.name)
        if not path.is_dir():
            raise CheckpointError(f"checkpoint directory not found: {path}")
        from drlth.policies import load_policy

        return load_policy(path)
    raise ConfigError(f"unknown policy kind {spec.kind!r}; expected 'planner' or 'checkpoint'")


def make_env(spec: EnvSpec, obs_keys: tuple[str, ...]):
    """Create the single env of ``spec`` with the optional observation keys ``obs_keys`` need:
    ``gymnasium.make(env_id, extra_obs=..., weather=..., **kwargs)`` of any registered id
    (``DRLTH/Toy-v0``, :class:`drlth.envs.toy.ToyScene`, included).
    """
    try:
        import gymnasium

        import drlth.envs  # noqa: F401  (registers the DRLTH/* ids)
    except ImportError as exc:
        raise DrlthError(f"the drlth environment is not available: {exc}") from None
    kwargs = dict(spec.kwargs)
    extra = tuple(k for k in obs_keys if k in OPTIONAL_OBS_KEYS)
    if extra:
        kwargs["extra_obs"] = extra
    if spec.weather:
        kwargs["weather"] = spec.weather
    from drlth.envs.registration import TOY_ENV_ID, base_config

    if spec.env_id.startswith("DRLTH/") and spec.env_id != TOY_ENV_ID:
        base_config(spec.env_id)  # registers the id of an imported town with gymnasium
    try:
        return gymnasium.make(spec.env_id, **kwargs).unwrapped
    except gymnasium.error.Error as exc:
        raise ConfigError(f"cannot create env {spec.env_id!r}: {exc}") from None


def _scalar(x) -> float:
    return float(np.asarray(x, dtype=np.float64).reshape(-1)[0])


def run_episode(env, policy, seed: int, record_alphas: bool = False):
    """Run one episode; returns (metrics dict, trajectory columns dict, return).

    The trajectory has one row after reset and one per control step; its
    ``v, w`` are the commands the env applied (``info['v']``, ``info['w']``).
    """
    obs, info = env.reset(seed=seed)
    missing = [k for k in getattr(policy, "obs_keys", ()) if k not in obs]
    if missing:
        raise SensorDataError(
            f"policy {policy.name!r} needs observation keys {missing} that the env does not give"
        )
    policy.reset(seed)
    route_length = _scalar(info.get("route_length_m", math.nan))
    rows = []
    mpd = []
    alphas = []
    vel = np.asarray(obs.get("velocity", (0.0, 0.0)), dtype=np.float64)

    def add_row(info, v, w):
        pose = np.asarray(info["pose"], dtype=np.float64)
        rows.append((_scalar(info["t"]), pose[0], pose[1], pose[2], v, w))
        mpd.append(_scalar(info.get("min_ped_dist", math.inf)))

    add_row(info, float(vel[0]), float(vel[1]))
    if record_alphas:
        alphas.append([math.nan] * 3)
    ret = 0.0
    outcome = ""
    collision = ""
    for _ in range(MAX_STEPS):
        action = np.asarray(policy.act(obs), dtype=np.float32)
        if record_alphas:
            a = getattr(policy, "last_alphas", None)
            nan3 = [math.nan] * 3
            alphas.append(nan3 if a is None else list(np.asarray(a, dtype=np.float64).reshape(3)))
        obs, reward, terminated, truncated, info = env.step(action)
        ret += float(reward)
        add_row(info, _scalar(info["v"]), _scalar(info["w"]))
        if terminated or truncated:
            outcome = str(info.get("outcome", "")) or ("timeout" if truncated else "collision")
            collision = str(info.get("collision", ""))
            break
    else:
        outcome = "timeout"
    arr = np.asarray(rows, dtype=np.float64)  # [K+1, 6]
    traj = {c: arr[:, i] for i, c in enumerate(("t", "x", "y", "yaw", "v", "w"))}
    traj["min_ped_dist"] = np.asarray(mpd)
    if record_alphas:
        al = np.asarray(alphas, dtype=np.float64)
        for i in range(3):
            traj[f"alpha_{i + 1}"] = al[:, i]
    m = episode_metrics(
        traj["t"],
        traj["x"],
        traj["y"],
        traj["yaw"],
        traj["v"],
        traj["w"],
        outcome,
        collision,
        min_ped_dist=traj["min_ped_dist"],
        route_length_m=route_length,
    )
    return m, traj, ret


def _numba_threads(n: int | None) -> int | None:
    """Set Numba's thread count of this thread to ``n``; returns the previous one (None: no-op)."""
    if n is None:
        return None
    from drlth.sim import set_numba_threads

    return set_numba_threads(n)


def _run_chunk(policy_spec: PolicySpec, env_spec: EnvSpec, seeds: list[int], record_alphas: bool):
    # One env per process: the sensors' parallel kernel gains nothing from threads
    # there, and on a loaded machine its thread launches cost 5-10x the step itself.
    prev = _numba_threads(1)
    policy = build_policy(policy_spec)
    env = make_env(env_spec, tuple(getattr(policy, "obs_keys", ())))
    out = []
    try:
        for s in seeds:
            m, traj, ret = run_episode(env, policy, s, record_alphas)
            out.append((s, m, traj, ret))
    finally:
        close = getattr(env, "close", None)
        if close:
            close()
        _numba_threads(prev)
    return out


def method_label(spec: PolicySpec) -> str:
    """Default method name of the records: the planner name or checkpoint folder name."""
    return spec.name if spec.kind == "planner" else Path(spec.name).resolve().name


def _traj_name(row: dict) -> str:
    parts = [row["method"], row["town"] or "scene"]
    if row["task"] is not None:
        parts.append(f"task{row['task']}")
    if row["density"] is not None:
        parts.append(f"d{row['density']:.1f}")
    if row["weather"]:
        parts.append(row["weather"])
    parts.append(f"seed{row['seed']}")
    return re.sub(r"[^A-Za-z0-9_.-]+", "-", "_".join(parts)) + ".csv"


def evaluate(
    policy_spec: PolicySpec,
    env_spec: EnvSpec,
    episodes: int = 20,
    seed_offset: int = 0,
    workers: int | None = None,
    out_dir: str | Path | None = None,
    method: str | None = None,
    record_alphas: bool = False,
    progress: bool = True,
    split: str = "eval",
) -> tuple[list[dict], dict]:
    """Evaluate one cell. Returns (episode rows sorted by seed, summary record).

    ``split`` picks the seed range: ``"eval"`` (:func:`eval_seeds`) or
    ``"tuning"`` (:func:`tuning_seeds`, for tuning planners honestly).

    With ``out_dir`` the trajectories go to ``out_dir/trajectories/`` (the
    caller writes ``episodes.csv`` and ``summary.json`` once all cells ran,
    see :func:`write_outputs`).
    """
    if split not in SPLITS:
        raise ConfigError(f"unknown seed split {split!r}; expected one of {', '.join(SPLITS)}")
    seeds = SPLITS[split](episodes, seed_offset)
    workers = max(1, min(workers or os.cpu_count() or 1, len(seeds)))
    label = method or method_label(policy_spec)
    n_chunks = min(len(seeds), workers * 2)
    chunks = [c.tolist() for c in np.array_split(np.asarray(seeds), n_chunks) if c.size]
    desc = f"{label} {env_spec.town or env_spec.env_id}"
    from drlth.envs.registration import TOY_ENV_ID

    if env_spec.env_id.startswith("DRLTH/") and env_spec.env_id != TOY_ENV_ID:
        # on its own line before the bar, which sits at 0 while the kernels compile
        from drlth.sim.kernel_cache import announce_compile

        announce_compile()
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=len(seeds), desc=desc, unit="ep", leave=False)
    results = []
    try:
        if workers == 1:
            for c in chunks:
                results.extend(_run_chunk(policy_spec, env_spec, c, record_alphas))
                if bar:
                    bar.update(len(c))
        else:
            ctx = mp.get_context("spawn")
            with ProcessPoolExecutor(max_workers=workers, mp_context=ctx) as pool:
                futs = [
                    pool.submit(_run_chunk, policy_spec, env_spec, c, record_alphas) for c in chunks
                ]
                for fut in as_completed(futs):
                    part = fut.result()
                    results.extend(part)
                    if bar:
                        bar.update(len(part))
    finally:
        if bar:
            bar.close()
    results.sort(key=lambda r: r[0])
    rows = []
    for s, m, traj, ret in results:
        row = {
            "method": label,
            "town": env_spec.town,
            "task": env_spec.task,
            "density": env_spec.density,
            "weather": env_spec.weather,
            "seed": s,
            **m.__dict__,
            "return": ret,
        }
        row["trajectory"] = f"trajectories/{_traj_name(row)}"
        if out_dir is not None:
            tdir = Path(out_dir) / "trajectories"
            tdir.mkdir(parents=True, exist_ok=True)
            write_trajectory_csv(Path(out_dir) / row["trajectory"], traj)
        rows.append(row)
    summary = {
        "method": label,
        "town": env_spec.town,
        "task": env_spec.task,
        "density": env_spec.density,
        "weather": env_spec.weather,
        **summarize(rows, seed=seed_offset),
    }
    return rows, summary


def write_outputs(out_dir: str | Path, rows: list[dict], summaries: list[dict]) -> None:
    """Write ``episodes.csv`` and ``summary.json`` of all evaluated cells into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    write_episodes_csv(out / "episodes.csv", rows)
    write_summary_json(out / "summary.json", summaries)
