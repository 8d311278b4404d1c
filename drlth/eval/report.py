"""``drlth report``: the paper's tables and figures from whatever records exist.

Inputs (each ``--runs`` folder is searched recursively):

* evaluation folders: ``episodes.csv`` (+ ``trajectories/*.csv``), from ``drlth eval --out``;
* training logs: any other CSV whose header has a step column (``global_step``,
  ``step``, ``env_steps``) and a return column (``return_mean``,
  ``episode_return_mean``, ``ep_return_mean``, ``reward_mean``, ``mean_return``).

Outputs in ``--out``: ``table2|table3|table4.{md,tex,csv}``, ``summary.csv`` and
``summary.md`` (every cell with its intervals) and the figures ``reward_curves.png``,
``density_sr_at.png``, ``alphas_weather.png``, ``trajectories_<town>_task<k>.png``.
Each missing input is skipped with a message; nothing here raises on absent data.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np

from drlth.errors import DrlthError
from drlth.eval.metrics import COLLISION_CLASSES, summarize
from drlth.eval.records import CELL_KEYS, read_episodes_csv, read_trajectory_csv
from drlth.eval.tables import TOWN_ORDER, table2, table3, table4

STEP_COLUMNS = ("global_step", "step", "env_steps", "timesteps")
RETURN_COLUMNS = (
    "return_mean",
    "episode_return_mean",
    "ep_return_mean",
    "reward_mean",
    "mean_return",
)
WEATHERS = ("sunny", "night", "fog", "rain")


def find_inputs(run_dirs) -> tuple[list[dict], list[Path], list[str]]:
    """Episode rows (each with ``_base``: its folder), training-log paths, and messages."""
    rows: list[dict] = []
    logs: list[Path] = []
    msgs: list[str] = []
    for d in map(Path, run_dirs):
        if not d.exists():
            msgs.append(f"skipped {d}: no such folder")
            continue
        files = [d] if d.is_file() else sorted(d.rglob("*.csv"))
        for f in files:
            if "trajectories" in f.parts:
                continue
            if f.name == "episodes.csv":
                try:
                    for r in read_episodes_csv(f):
                        r["_base"] = f.parent
                        rows.append(r)
                except DrlthError as exc:
                    msgs.append(f"skipped {f}: {exc}")
            elif _log_columns(f) is not None:
                logs.append(f)
    return rows, logs, msgs


def _log_columns(path: Path) -> tuple[str, str] | None:
    try:
        with open(path, newline="") as f:
            header = next(csv.reader(f), [])
    except (OSError, UnicodeDecodeError):
        return None
    step = next((c for c in STEP_COLUMNS if c in header), None)
    ret = next((c for c in RETURN_COLUMNS if c in header), None)
    return (step, ret) if step and ret else None


def read_training_log(path: Path) -> dict[str, np.ndarray]:
    """Step, return (and stage if logged) arrays of one training CSV log; bad rows dropped."""
    cols = _log_columns(path)
    if cols is None:
        raise DrlthError(f"{path} has no step/return columns")
    step_c, ret_c = cols
    steps, rets, stages = [], [], []
    with open(path, newline="") as f:
        for r in csv.DictReader(f):
            try:
                s, v = float(r[step_c]), float(r[ret_c])
            except (TypeError, ValueError):
                continue
            if math.isfinite(s) and math.isfinite(v):
                steps.append(s)
                rets.append(v)
                stages.append(str(r.get("stage", "") or ""))
    return {"step": np.asarray(steps), "return": np.asarray(rets), "stage": np.asarray(stages)}


def summary_rows(rows: list[dict]) -> list[dict]:
    """Summary records (with intervals) of every cell found in ``rows``."""
    cells: dict = {}
    for r in rows:
        cells.setdefault(tuple(r.get(k) for k in CELL_KEYS), []).append(r)
    out = []
    for key, rs in cells.items():
        out.append({**dict(zip(CELL_KEYS, key)), **summarize(rs)})
    return out


def _ci(x: float, lo: float, hi: float, nd: int) -> str:
    if x is None or not math.isfinite(x):
        return "-"
    return f"{x:.{nd}f} [{lo:.{nd}f}, {hi:.{nd}f}]"


def summary_markdown(sums: list[dict]) -> str:
    """Every cell with its 95 % intervals (Wilson for SR, bootstrap for AT) and failure counts.

    Rows are sorted by method, then Table II cells (town, task) before density levels.
    """
    town_rank = {t: i for i, t in enumerate(TOWN_ORDER)}

    def key(s):
        dens = s.get("density")
        return (
            s["method"],
            dens is not None,
            town_rank.get(s.get("town") or "", len(TOWN_ORDER)),
            s.get("town") or "",
            s.get("task") or 0,
            dens if dens is not None else 0.0,
            s.get("weather") or "",
        )

    head = (
        "| Method | Town | Task | Density | Weather | SR | SR 95 % (Wilson)"
        " | AT [s] (95 % bootstrap) | ALV [m/s] | AAV [rad/s] | PS [rad/step]"
        " | collisions p/c/v/s/o | timeouts |"
    )
    lines = [
        "**Every evaluated cell with 95 % intervals** (AT, ALV, AAV, PS over successful episodes)",
        "",
        head,
        "|:---|:---|---:|---:|:---|---:|---:|---:|---:|---:|---:|:---|---:|",
    ]
    for s in sorted(sums, key=key):
        dens = s.get("density")
        coll = "/".join(str(s[f"collision_{c}"]) for c in COLLISION_CLASSES)
        cells = [
            s["method"],
            s.get("town") or "-",
            "-" if s.get("task") is None else str(s["task"]),
            "-" if dens is None else f"{dens:.1f}",
            s.get("weather") or "-",
            f"{s['success']}/{s['episodes']}",
            f"[{s['sr_lo']:.2f}, {s['sr_hi']:.2f}]",
            _ci(s["at_s"], s["at_s_lo"], s["at_s_hi"], 1),
            _ci(s["alv"], s["alv_lo"], s["alv_hi"], 2),
            _ci(s["aav"], s["aav_lo"], s["aav_hi"], 2),
            _ci(s["ps"], s["ps_lo"], s["ps_hi"], 3),
            coll,
            str(s["timeout"]),
        ]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def _plt():
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def fig_reward_curves(logs: list[Path], out: Path) -> str:
    """Reward curves of the training logs; one panel per curriculum stage when logged."""
    if not logs:
        return "skipped reward curves: no training log (CSV with global_step and return_mean)"
    plt = _plt()
    data = [(p, read_training_log(p)) for p in logs]
    data = [(p, d) for p, d in data if d["step"].size]
    if not data:
        return "skipped reward curves: training logs hold no numeric rows"
    stages = sorted({s for _, d in data for s in d["stage"]}) or [""]
    fig, axes = plt.subplots(1, len(stages), figsize=(5 * len(stages), 3.5), squeeze=False)
    for ax, st in zip(axes[0], stages):
        for p, d in data:
            m = d["stage"] == st
            if m.any():
                ax.plot(d["step"][m], d["return"][m], label=p.parent.name or p.stem)
        ax.set_xlabel("environment steps")
        ax.set_ylabel("average return")
        ax.set_title(f"stage {st}" if st else "training")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "reward_curves.png", dpi=120)
    plt.close(fig)
    return f"wrote {out / 'reward_curves.png'}"


def fig_density(summaries: list[dict], out: Path) -> str:
    """SR and AT against normalised density, one line per method."""
    ds = [s for s in summaries if s.get("density") is not None]
    if not ds:
        return "skipped SR/AT vs density: no density records (drlth eval --density ...)"
    plt = _plt()
    fig, (a1, a2) = plt.subplots(1, 2, figsize=(9, 3.5))
    for m in dict.fromkeys(s["method"] for s in ds):
        ms = sorted((s for s in ds if s["method"] == m), key=lambda s: s["density"])
        d = [s["density"] for s in ms]
        sr = np.array([s["sr"] for s in ms])
        err = np.array([[s["sr"] - s["sr_lo"], s["sr_hi"] - s["sr"]] for s in ms]).T
        a1.errorbar(d, sr, yerr=err, marker="o", capsize=3, label=m)
        a2.plot(d, [s["at_s"] for s in ms], marker="o", label=m)
    a1.set_xlabel("normalised pedestrian density")
    a1.set_ylabel("success rate (Wilson 95 %)")
    a2.set_xlabel("normalised pedestrian density")
    a2.set_ylabel("average time of successes [s]")
    a1.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "density_sr_at.png", dpi=120)
    plt.close(fig)
    return f"wrote {out / 'density_sr_at.png'}"


def fig_alphas(rows: list[dict], out: Path) -> str:
    """alpha_1..3 over an episode under each weather (first recorded episode per weather)."""
    found = {}
    for r in rows:
        w = r.get("weather") or ""
        if w in found or not w or not r.get("trajectory"):
            continue
        p = Path(r["_base"]) / r["trajectory"]
        if not p.is_file():
            continue
        tr = read_trajectory_csv(p)
        if "alpha_1" in tr and np.isfinite(tr["alpha_1"]).any():
            found[w] = (r["method"], tr)
    if not found:
        return (
            "skipped alpha figure: no trajectory with alpha_1..3 "
            "(run drlth eval --checkpoint DIR --weather W --record-alphas)"
        )
    plt = _plt()
    order = [w for w in WEATHERS if w in found] + sorted(set(found) - set(WEATHERS))
    fig, axes = plt.subplots(1, len(order), figsize=(4 * len(order), 3), squeeze=False)
    for ax, w in zip(axes[0], order):
        m, tr = found[w]
        for i in (1, 2, 3):
            ax.plot(tr["t"], tr[f"alpha_{i}"], label=f"alpha_{i}")
        ax.set_title(f"{w} ({m})")
        ax.set_xlabel("t [s]")
        ax.set_ylim(0, 1)
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "alphas_weather.png", dpi=120)
    plt.close(fig)
    return f"wrote {out / 'alphas_weather.png'}"


def fig_trajectories(rows: list[dict], out: Path, per_method: int = 3) -> list[str]:
    """Trajectories over the town's surface raster, one figure per (town, task)."""
    msgs = []
    groups: dict = {}
    for r in rows:
        if r.get("town") and r.get("trajectory"):
            groups.setdefault((r["town"], r.get("task")), []).append(r)
    if not groups:
        return ["skipped trajectory plots: no trajectories recorded"]
    plt = _plt()
    for (town, task), rs in groups.items():
        fig, ax = plt.subplots(figsize=(6, 6))
        try:
            from drlth.maps import load_town

            tm = load_town(town)
            ny, nx = tm.surface.shape
            ext = [
                tm.origin[0],
                tm.origin[0] + nx * tm.resolution,
                tm.origin[1],
                tm.origin[1] + ny * tm.resolution,
            ]
            ax.imshow(tm.surface, origin="lower", extent=ext, cmap="Greys", alpha=0.6)
        except Exception as exc:  # noqa: BLE001 (any map failure only loses the background)
            msgs.append(f"trajectories {town}: drawn without the map ({exc})")
        xs, ys = [], []
        for m in dict.fromkeys(r["method"] for r in rs):
            for r in [r for r in rs if r["method"] == m][:per_method]:
                p = Path(r["_base"]) / r["trajectory"]
                if not p.is_file():
                    msgs.append(f"missing trajectory {p}")
                    continue
                tr = read_trajectory_csv(p)
                ax.plot(tr["x"], tr["y"], lw=1, label=f"{m} {r['seed']} {r['outcome']}")
                xs += [tr["x"].min(), tr["x"].max()]
                ys += [tr["y"].min(), tr["y"].max()]
        if xs:
            pad = 10.0
            ax.set_xlim(min(xs) - pad, max(xs) + pad)
            ax.set_ylim(min(ys) - pad, max(ys) + pad)
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.legend(fontsize=6)
        name = f"trajectories_{town}" + (f"_task{task}" if task is not None else "") + ".png"
        fig.tight_layout()
        fig.savefig(out / name, dpi=120)
        plt.close(fig)
        msgs.append(f"wrote {out / name}")
    return msgs


def build_report(run_dirs, out_dir) -> list[str]:
    """Write every table and figure that the inputs allow; returns the messages."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    rows, logs, msgs = find_inputs(run_dirs)
    if not rows:
        msgs.append("no episodes.csv found: tables skipped (run drlth eval --out DIR first)")
    for name, fn in (("table2", table2), ("table3", table3), ("table4", table4)):
        t = fn(rows) if rows else None
        if t is None:
            if rows:
                msgs.append(f"skipped {name}: no matching records")
            continue
        (out / f"{name}.md").write_text(t.to_markdown())
        (out / f"{name}.tex").write_text(t.to_latex())
        (out / f"{name}.csv").write_text(t.to_csv())
        msgs.append(f"wrote {name}.md/.tex/.csv")
    sums = summary_rows(rows)
    if sums:
        keys = list(sums[0])
        with open(out / "summary.csv", "w", newline="") as f:
            wr = csv.DictWriter(f, fieldnames=keys)
            wr.writeheader()
            wr.writerows(sums)
        (out / "summary.md").write_text(summary_markdown(sums))
        msgs.append("wrote summary.csv/.md")
    msgs.append(fig_reward_curves(logs, out))
    msgs.append(fig_density(sums, out))
    msgs.append(fig_alphas(rows, out))
    msgs.extend(fig_trajectories(rows, out))
    return msgs
