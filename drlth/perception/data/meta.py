"""``drlth_meta.csv``: per-frame town and weather tags beside a Cityscapes- or SemanticKITTI-format
folder.

Neither format has a place for the weather, so drlth's export writes one CSV at the dataset
root, which other tools ignore::

    key,town,weather
    train/Town02/Town02_000003_000120,Town02,fog        (Cityscapes: <split>/<city>/<stem>)
    00/000120,Town02,fog                                (SemanticKITTI: <sequence>/<frame>)

A folder without it (real Cityscapes or SemanticKITTI) has empty tags: the evaluation then
reports one row for all frames.
"""

from __future__ import annotations

import csv
from collections.abc import Iterable
from pathlib import Path

from drlth.errors import SensorDataError

META_FILE = "drlth_meta.csv"
META_COLUMNS = ("key", "town", "weather")


def read_meta(root: str | Path) -> dict[str, tuple[str, str]]:
    """``key -> (town, weather)`` of ``root/drlth_meta.csv``; empty when there is none.

    :raises SensorDataError: the file lacks a column of :data:`META_COLUMNS`.
    """
    path = Path(root) / META_FILE
    if not path.is_file():
        return {}
    with open(path, newline="") as f:
        reader = csv.DictReader(f)
        missing = [c for c in META_COLUMNS if c not in (reader.fieldnames or ())]
        if missing:
            raise SensorDataError(f"{path}: missing column(s) {', '.join(missing)}")
        return {row["key"]: (row["town"] or "", row["weather"] or "") for row in reader}


def write_meta(root: str | Path, rows: Iterable[tuple[str, str, str]]) -> Path:
    """Merge ``(key, town, weather)`` rows into ``root/drlth_meta.csv`` (a key written again
    takes the new tags); rows are kept sorted by key."""
    path = Path(root) / META_FILE
    merged = read_meta(root)
    for key, town, weather in rows:
        merged[key] = (town, weather)
    tmp = path.with_suffix(".csv.tmp")
    with open(tmp, "w", newline="") as f:
        w = csv.writer(f)
        w.writerow(META_COLUMNS)
        for key in sorted(merged):
            w.writerow((key, *merged[key]))
    tmp.replace(path)
    return path
