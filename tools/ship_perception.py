"""Ship a trained perception network: the newest checkpoint of a ``drlth perception train-*``
run, written again without its optimizer state (a third of the size), with the run's
training config and last validation in its ``state.json``.

``python tools/ship_perception.py RUN OUT`` (e.g. ``runs/perception/student
checkpoints/perception/erfnet``); OUT must not exist. ``drlth perception export``,
``drlth perception eval`` and ``drlth eval --erfnet/--bevnet`` take OUT as they take RUN.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path


def _relative(x):
    """Paths of this machine in the config, as the repository-relative ones that
    tools/perception_data.sh and tools/perception_train.sh write by default."""
    if isinstance(x, dict):
        return {k: _relative(v) for k, v in x.items()}
    if isinstance(x, list):
        return [_relative(v) for v in x]
    if isinstance(x, str) and x.startswith("/"):
        for mark in ("data/perception/", "runs/perception/"):
            if mark in x:
                return mark + x.split(mark, 1)[1]
    return x


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("run", type=Path)
    ap.add_argument("out", type=Path)
    args = ap.parse_args()
    if args.out.exists():
        print(f"ship_perception: {args.out} exists", file=sys.stderr)
        return 2
    from drlth.checkpoint import checkpoint_dir, load_checkpoint
    from drlth.perception.checkpoint import load_network, save_network

    src = checkpoint_dir(args.run)
    st = load_checkpoint(src).state
    keep = ("kind", "epoch", "step", "image_size", "labels", "target", "train_config", "val")
    state = {k: st[k] for k in keep if k in st}
    state["shipped_from"] = f"{args.run.name}/{src.name}"
    state = _relative(state)
    d = save_network(load_network(src), args.out, "network", state=state)
    size = sum(p.stat().st_size for p in d.iterdir())
    print(f"wrote {d} ({size / 1e6:.2f} MB)")
    return 0


if __name__ == "__main__":
    sys.exit(main())
