"""Paired comparison of two evaluation runs on the same seeds (``drlth compare A B``).

Episodes pair by cell (town, task, density, weather) and seed. Per cell: the number of
pairs, each run's SR, the discordant counts (``a_only``: A succeeded and B failed;
``b_only``: the reverse) and the exact McNemar p-value (:func:`drlth.eval.stats.mcnemar_exact`).
Unpaired episodes are counted, never silently dropped.
"""

from __future__ import annotations

from pathlib import Path

from drlth.errors import DrlthError
from drlth.eval.records import CELL_KEYS, read_episodes_csv
from drlth.eval.stats import mcnemar_exact

__all__ = ["compare_runs", "paired_cells"]

#: What pairs two episodes besides the seed: the cell without the method.
PAIR_KEYS = tuple(k for k in CELL_KEYS if k != "method")


def _episodes(run: str | Path) -> list[dict]:
    p = Path(run)
    return read_episodes_csv(p / "episodes.csv" if p.is_dir() else p)


def paired_cells(rows_a: list[dict], rows_b: list[dict]) -> list[dict]:
    """One record per cell present in both runs (module docstring), in A's cell order."""

    def index(rows):
        out: dict[tuple, dict[int, bool]] = {}
        for r in rows:
            cell = out.setdefault(tuple(r.get(k) for k in PAIR_KEYS), {})
            cell[int(r["seed"])] = r["outcome"] == "success"
        return out

    ia, ib = index(rows_a), index(rows_b)
    records = []
    for key, sa in ia.items():
        sb = ib.get(key)
        if sb is None:
            continue
        seeds = sorted(set(sa) & set(sb))
        a_only = sum(sa[s] and not sb[s] for s in seeds)
        b_only = sum(sb[s] and not sa[s] for s in seeds)
        n = len(seeds)
        records.append(
            {
                "method_a": rows_a[0]["method"],
                "method_b": rows_b[0]["method"],
                **dict(zip(PAIR_KEYS, key)),
                "pairs": n,
                "unpaired_a": len(sa) - n,
                "unpaired_b": len(sb) - n,
                "sr_a": sum(sa[s] for s in seeds) / n if n else float("nan"),
                "sr_b": sum(sb[s] for s in seeds) / n if n else float("nan"),
                "a_only": a_only,
                "b_only": b_only,
                "p_mcnemar": mcnemar_exact(a_only, b_only),
            }
        )
    return records


def compare_runs(run_a: str | Path, run_b: str | Path) -> list[dict]:
    """:func:`paired_cells` of two eval folders (or ``episodes.csv`` files)."""
    recs = paired_cells(_episodes(run_a), _episodes(run_b))
    if not recs:
        raise DrlthError(f"{run_a} and {run_b} share no cell (town, task, density, weather)")
    return recs
