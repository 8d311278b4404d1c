"""Evaluation records on disk: ``episodes.csv``, ``trajectories/*.csv``, ``summary.json``.

Layout of an evaluation folder (DESIGN.md section 6)::

    OUT/episodes.csv                one row per episode (EPISODE_COLUMNS)
    OUT/trajectories/<name>.csv     t, x, y, yaw, v, w [, min_ped_dist, alpha_1..3]
    OUT/summary.json                list of summary records, one per cell

The first six trajectory columns are fixed; the optional ones follow. Readers
are tolerant: extra columns are kept, missing optional columns are absent.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np

from drlth.errors import DrlthError

#: Identity of a cell: (method, town, task, density, weather).
CELL_KEYS = ("method", "town", "task", "density", "weather")
#: Columns of ``episodes.csv``, in order.
EPISODE_COLUMNS = (
    "method",
    "town",
    "task",
    "density",
    "weather",
    "seed",
    "outcome",
    "collision",
    "steps",
    "time_s",
    "path_length_m",
    "alv",
    "aav",
    "ps",
    "ps_per_m",
    "min_ped_dist_m",
    "discomfort_freq",
    "return",
    "trajectory",
)
#: Columns written after :data:`EPISODE_COLUMNS` (absent from older files; readers
#: do not require them).
EPISODE_EXTRA_COLUMNS = ("route_length_m", "s_per_m", "v_end")
#: Fixed trajectory columns (control rate).
TRAJ_COLUMNS = ("t", "x", "y", "yaw", "v", "w")
_INT_COLS = ("seed", "steps")
_STR_COLS = ("method", "town", "outcome", "collision", "weather", "trajectory")


def _fmt(v) -> str:
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(round(v, 6))
    return "" if v is None else str(v)


def write_episodes_csv(path: str | Path, rows: list[dict]) -> None:
    """Write episode rows (dicts with at least :data:`EPISODE_COLUMNS`) as CSV."""
    with open(path, "w", newline="") as f:
        wr = csv.writer(f)
        cols = EPISODE_COLUMNS + EPISODE_EXTRA_COLUMNS
        wr.writerow(cols)
        for r in rows:
            wr.writerow([_fmt(r.get(c, "")) for c in cols])


def _parse(col: str, s: str):
    if col in _STR_COLS:
        return s
    if s == "":
        return None
    if col in _INT_COLS:
        return int(s)
    if col == "task":
        return int(s)
    return float(s)


def read_episodes_csv(path: str | Path) -> list[dict]:
    """Read ``episodes.csv`` back into rows (numbers parsed; empty task/density -> None)."""
    p = Path(path)
    if not p.is_file():
        raise DrlthError(f"episodes file not found: {p}")
    with open(p, newline="") as f:
        rd = csv.DictReader(f)
        missing = {"method", "outcome", "time_s"} - set(rd.fieldnames or ())
        if missing:
            raise DrlthError(f"{p} is not an episodes.csv: missing columns {sorted(missing)}")
        rows = []
        for r in rd:
            rows.append({k: _parse(k, v if v is not None else "") for k, v in r.items()})
    return rows


def write_trajectory_csv(path: str | Path, columns: dict[str, np.ndarray]) -> None:
    """Write one trajectory: ``columns`` maps names to arrays [K+1]; t..w come first."""
    missing = [c for c in TRAJ_COLUMNS if c not in columns]
    if missing:
        raise ValueError(f"trajectory lacks columns {missing}")
    names = list(TRAJ_COLUMNS) + [c for c in columns if c not in TRAJ_COLUMNS]
    data = np.column_stack([np.asarray(columns[c], dtype=np.float64) for c in names])
    header = ",".join(names)
    np.savetxt(path, data, delimiter=",", header=header, comments="", fmt="%.6g")


def read_trajectory_csv(path: str | Path) -> dict[str, np.ndarray]:
    """Read a trajectory CSV into ``{column: array [K+1]}``."""
    p = Path(path)
    with open(p) as f:
        header = f.readline().strip().split(",")
    if any(c not in header for c in TRAJ_COLUMNS):
        raise DrlthError(f"{p} is not a trajectory CSV (needs columns {', '.join(TRAJ_COLUMNS)})")
    data = np.loadtxt(p, delimiter=",", skiprows=1, ndmin=2)
    return {c: data[:, i] for i, c in enumerate(header)}


def cell_key(row: dict) -> tuple:
    """The cell identity of an episode or summary row (see :data:`CELL_KEYS`)."""
    return tuple(row.get(k) for k in CELL_KEYS)


def _json_safe(v):
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, (np.floating, np.integer)):
        return _json_safe(v.item())
    return v


def json_record(summary: dict) -> dict:
    """A summary with non-finite numbers replaced by ``null`` (strict JSON)."""
    return {k: _json_safe(v) for k, v in summary.items()}


def write_summary_json(path: str | Path, summaries: list[dict]) -> None:
    """Write the summary records as a JSON list."""
    Path(path).write_text(json.dumps([json_record(s) for s in summaries], indent=1))
