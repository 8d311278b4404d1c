"""Regenerate the packaged towns: ``python tools/convert_maps.py [--src DIR] [--backend B]``.

Reads ``<src>/<Town>.xodr`` for the paper's towns and writes
``drlth/maps/data/<Town>.npz`` + ``.json``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

from drlth.maps.registry import PACKAGED_DIR, PACKAGED_TOWNS, import_map


def main() -> None:
    """Convert every packaged town."""
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--src", default=str(Path(__file__).resolve().parents[1] / "../shared/maps"))
    ap.add_argument("--backend", default="builtin", choices=("builtin", "carla"))
    ap.add_argument("--resolution", type=float, default=0.25)
    args = ap.parse_args()
    for town in PACKAGED_TOWNS:
        t0 = time.perf_counter()
        path = import_map(
            Path(args.src) / f"{town}.xodr", town, args.resolution, args.backend, PACKAGED_DIR
        )
        size = path.stat().st_size / 1e6
        print(f"{town}: {path} {size:.2f} MB in {time.perf_counter() - t0:.1f} s")


if __name__ == "__main__":
    main()
