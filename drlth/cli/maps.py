"""``drlth maps import|list|info``: add OpenDRIVE maps, list and describe towns."""

from __future__ import annotations

import json


def _import(args) -> int:
    from drlth.maps import import_map

    path = import_map(args.file, args.name, args.resolution, args.backend)
    print(f"imported {args.file} as {args.name!r} -> {path}")
    return 0


def _list(args) -> int:
    from drlth.maps import list_towns
    from drlth.maps.registry import PACKAGED_DIR

    for name, path in list_towns().items():
        origin = "packaged" if path.parent == PACKAGED_DIR else "user"
        print(f"{name:<24} {origin:<9} {path}")
    return 0


def town_info(name: str) -> dict:
    """Summary of a town: areas per surface [m^2], lanes, total lane length [m], bounds [m]."""
    import numpy as np

    from drlth.maps import load_town, town_metadata

    town = load_town(name)
    meta = town_metadata(name)
    return {
        "name": name,
        "resolution": town.resolution,
        "bounds": list(town.bounds),
        "grid_shape": list(town.shape),
        "areas_m2": town.surface_areas(),
        "lanes": town.num_lanes,
        "junction_lanes": int(np.sum(town.lane_in_junction)),
        "successor_links": len(town.succ),
        "total_lane_length_m": float(np.sum(town.lane_length, dtype=np.float64)),
        "source": meta.get("source"),
        "source_sha256": meta.get("source_sha256"),
        "converter_version": meta.get("converter_version"),
    }


def _info(args) -> int:
    info = town_info(args.name)
    if args.json:
        print(json.dumps(info))
        return 0
    for k, v in info.items():
        if isinstance(v, dict):
            print(f"{k}:")
            for kk, vv in v.items():
                print(f"  {kk:>20}: {vv:.1f}")
        else:
            print(f"{k:>22}: {v}")
    return 0


def register(sub) -> None:
    """Add the ``maps`` command group to the top-level sub-parsers."""
    p = sub.add_parser("maps", help="import OpenDRIVE maps, list and describe towns")
    msub = p.add_subparsers(dest="maps_command", metavar="ACTION", required=True)

    pi = msub.add_parser("import", help="convert an OpenDRIVE .xodr file into a town")
    pi.add_argument("file", help="path of the .xodr file")
    pi.add_argument("--name", required=True, help="town name to store it under")
    pi.add_argument("--resolution", type=float, default=0.25, help="raster cell size [m]")
    pi.add_argument("--backend", choices=("builtin", "carla"), default="builtin")
    pi.set_defaults(func=_import)

    pl = msub.add_parser("list", help="list packaged and user towns")
    pl.set_defaults(func=_list)

    pn = msub.add_parser("info", help="areas per surface, lanes, bounds of a town")
    pn.add_argument("name")
    pn.add_argument("--json", action="store_true", help="print one JSON object")
    pn.set_defaults(func=_info)
